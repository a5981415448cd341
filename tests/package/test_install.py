"""The installed layout: generic folder names stay inside the package, data files are found."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

import hurex_mj
from hurex_mj.core import resources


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


@pytest.mark.slow
def test_editable_install_maps_the_checkout_folders(tmp_path) -> None:
    """An editable install (pip install -e .) finds controllers, assets and scenarios in the
    checkout's top-level folders, through the same package-dir mapping as a wheel."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    # The test environment's packages (pip, setuptools, numpy ...) serve the new venv too,
    # all but its own installed hurex_mj, which would shadow the editable one.
    here = Path(next(p for p in sys.path if p.endswith("site-packages") and Path(p, "pip").is_dir()))
    borrowed = tmp_path / "borrowed"
    borrowed.mkdir()
    for entry in here.iterdir():
        if not entry.name.startswith(("hurex_mj", "__editable__", "_hurex_mj")):
            (borrowed / entry.name).symlink_to(entry)
    Path(site, "borrowed.pth").write_text(f"{borrowed}\n")
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "-e",
                    str(root)], check=True, capture_output=True, cwd=tmp_path)
    code = ("import hurex_mj.controllers as c; from hurex_mj.core import resources as r; "
            "print(c.__file__); print(r.asset_path('hurex_knee', 'scene.xml')); print(r.scenario_dir())")
    out = subprocess.run([str(python), "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    controllers, scene, scenarios = (Path(line).resolve() for line in out.stdout.split())
    assert controllers == (root / "controllers" / "__init__.py").resolve()
    assert scene == (root / "assets" / "hurex_knee" / "scene.xml").resolve()
    assert scenarios == (root / "scenarios").resolve()


def test_every_package_folder_is_installed() -> None:
    """pyproject.toml lists every folder of hurex_mj/ that holds an __init__.py (else a wheel
    would silently lack it)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import tomllib

    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "hurex_mj").rglob("__init__.py")}
    assert found <= listed, f"not listed in pyproject.toml packages: {sorted(found - listed)}"


def test_every_data_folder_is_a_listed_package() -> None:
    """Each folder that ships data is a package of its own in pyproject.toml, with patterns
    of its own files only: a pattern reaching into a subfolder makes setuptools print its
    "Package would be ignored" warning on every install."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import tomllib

    setuptools = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    for package, patterns in setuptools["package-data"].items():
        assert package in listed, f"package-data names {package}, which packages does not list"
        reaching = [pattern for pattern in patterns if "/" in pattern]
        assert not reaching, f"{package}: {reaching} reach into a subfolder; list that folder as a package"


def test_import_is_side_effect_free() -> None:
    """Importing hurex_mj and hurex_mj.physics.pma loads neither MuJoCo nor dm_control."""
    code = ("import sys, hurex_mj, hurex_mj.physics.pma; "
            "print('mujoco' in sys.modules, 'dm_control' in sys.modules)")
    env = {k: v for k, v in os.environ.items()}
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split() == ["False", "False"]


def test_the_0_1_module_paths_are_gone() -> None:
    """0.3 removed the aliases of the flat 0.1 layout (CHANGELOG.md): an old path is an
    ImportError, and the public modules are reached from the package."""
    code = ("import importlib\n"
            "for old in ('hurex_mj.twin', 'hurex_mj.params', 'hurex_mj.pma', 'hurex_mj.env', 'hurex_mj._moved'):\n"
            "    try:\n        importlib.import_module(old)\n    except ImportError:\n        print('gone', old)\n"
            "from hurex_mj import pma, env\n"
            "print(pma.__name__, env.__name__)\n")
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], cwd="/", capture_output=True, text=True,
                         check=True)
    lines = out.stdout.splitlines()
    assert lines[:5] == [f"gone hurex_mj.{name}" for name in ("twin", "params", "pma", "env", "_moved")]
    assert lines[5].split() == ["hurex_mj.physics.pma", "hurex_mj.envs.dm_env"]


def test_the_version_is_the_one_of_pyproject() -> None:
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import tomllib

    assert tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"] == hurex_mj.__version__
    from importlib.metadata import version

    assert version("hurex-mj") == hurex_mj.__version__


def test_an_uninstalled_checkout_says_so_in_one_line() -> None:
    """From the root of a checkout, `python -m hurex_mj` imports the checkout's hurex_mj,
    whose controllers/assets/scenarios only an install maps in: one line says so, no
    traceback (the supported ways: an editable install, or running from elsewhere)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    out = subprocess.run([sys.executable, "-m", "hurex_mj", "params"], cwd=root, capture_output=True, text=True)
    if out.returncode == 0:
        pytest.skip("this checkout is installed editable: the mapping is there")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "pip install -e ." in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_the_0_1_re_exports_are_gone_and_the_names_have_one_home() -> None:
    """0.3 removed the 0.1 re-exports (CHANGELOG.md): each name is imported from its module."""
    import hurex_mj.experiments as experiments
    from hurex_mj.analysis.report_tables import SPASTICITY_PAIR
    from hurex_mj.controllers import make_controller
    from hurex_mj.video import DEFAULT_SIZE, MAX_FPS, QUALITIES  # noqa: F401

    assert SPASTICITY_PAIR == ("gait_spastic", "gait_patient") and MAX_FPS == 120.0
    for name in ("json_safe", "SPASTICITY_PAIR", "TargetResult", "write_json", "write_text", "PAPER_SET",
                 "EXTENDED_SET", "evaluate_targets"):
        assert not hasattr(experiments, name), name
    gains = make_controller("pid").gains
    with pytest.raises(TypeError):
        gains["stiffness"]  # the 0.1 dict interface: use gains.stiffness
    import hurex_mj.sim.scenario as scenario

    assert not hasattr(scenario, "run_scenario") and not hasattr(scenario, "build")


def test_license_and_citation_agree_with_pyproject() -> None:
    """LICENSE is the licence pyproject.toml declares, and CITATION.cff names the same version
    and licence (a release that bumps one and not the other fails here)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import re

    import tomllib

    project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    assert project["license"] == "Apache-2.0"
    assert "Apache License" in (root / "LICENSE").read_text() and "Version 2.0" in (root / "LICENSE").read_text()
    citation = (root / "CITATION.cff").read_text()
    fields = dict(re.findall(r"^(version|license|cff-version): \"?([^\"\n]+)\"?$", citation, flags=re.M))
    assert fields == {"cff-version": "1.2.0", "version": project["version"], "license": project["license"]}


def test_every_install_hint_names_an_extra_of_pyproject_and_none_the_index() -> None:
    """hurex-mj is installed from a checkout: no message may say `pip install hurex-mj[...]`,
    which fails (the package is not on the package index); the hints name pyproject's extras."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    import tomllib

    from hurex_mj.core.extras import EXTRAS, install_hint

    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert set(EXTRAS) == set(extras)
    assert install_hint("gym").startswith('pip install ".[gym]"')
    with pytest.raises(ValueError, match="no extra 'gpu'"):
        install_hint("gpu")
    texts = [root / "README.md", *(root / "hurex_mj").rglob("*.py"), *(root / "docs").rglob("*.md")]
    offending = [str(p.relative_to(root)) for p in texts if "hurex-mj[" in p.read_text(encoding="utf-8")]
    assert not offending, f"`pip install hurex-mj[...]` fails (not on the index): {offending}"


def test_no_environment_or_build_output_is_tracked() -> None:
    """A virtual environment (even a symlink to one) committed by mistake makes every fresh
    clone, CI's included, run in someone else's environment."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
    generated = [p for p in tracked if p.split("/")[0] in {".venv", "build", "site", "out"} or ".egg-info" in p]
    assert not generated, f"generated files are tracked: {generated}"
