"""The installed layout: generic folder names stay inside the package, data files are found."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import hurex_mj
from hurex_mj import resources


def test_no_generic_top_level_modules() -> None:
    """`controllers` and `scenarios` are reachable only as hurex_mj.controllers / hurex_mj/scenarios."""
    code = ("import importlib.util as u, sys; "
            "print(u.find_spec('controllers') is None and u.find_spec('scenarios') is None and "
            "u.find_spec('assets') is None)")
    # Run from a neutral folder so the checkout itself is not on sys.path.
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
    assert importlib.util.find_spec("hurex_mj.controllers") is not None


def test_assets_and_scenarios_resolve() -> None:
    scene = resources.asset_path("hurex_knee", "scene.xml")
    assert scene.read_text().count("<include file=\"hurex_knee.xml\"/>") == 1
    assert (scene.parent / "hurex_knee.xml").is_file()
    assert any(resources.scenario_dir().glob("*.toml")), "no scenario files shipped"


def test_missing_asset_names_the_file() -> None:
    with pytest.raises(FileNotFoundError, match="no_such.xml"):
        resources.asset_path("hurex_knee", "no_such.xml")


@pytest.mark.skipif("site-packages" not in hurex_mj.__file__,
                    reason="package imported from a source checkout (editable install); "
                           "`make test` installs it non-editable")
def test_installed_package_carries_its_data() -> None:
    """Installed non-editable, the data lives inside the package, not in the checkout."""
    package_dir = Path(hurex_mj.__file__).parent
    assert resources.asset_path("hurex_knee", "scene.xml").is_relative_to(package_dir)
    assert resources.scenario_dir().is_relative_to(package_dir)
    from hurex_mj import controllers
    assert Path(controllers.__file__).is_relative_to(package_dir)


def test_source_checkout_runs_as_a_package(tmp_path) -> None:
    """`python -m hurex_mj` from a checkout's root (which shadows the installed package)
    still finds hurex_mj.controllers: the top-level controllers/ folder is mapped in."""
    root = Path(__file__).resolve().parent.parent
    code = "import hurex_mj.controllers as c; print(c.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    assert Path(out.stdout.strip()).resolve().parent.name in ("controllers",)


def test_import_is_side_effect_free() -> None:
    """Importing hurex_mj and hurex_mj.pma loads neither MuJoCo nor dm_control."""
    code = ("import sys, hurex_mj, hurex_mj.pma; "
            "print('mujoco' in sys.modules, 'dm_control' in sys.modules)")
    env = {k: v for k, v in os.environ.items()}
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split() == ["False", "False"]
