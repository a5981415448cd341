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


def test_import_is_side_effect_free() -> None:
    """Importing hurex_mj and hurex_mj.physics.pma loads neither MuJoCo nor dm_control."""
    code = ("import sys, hurex_mj, hurex_mj.physics.pma; "
            "print('mujoco' in sys.modules, 'dm_control' in sys.modules)")
    env = {k: v for k, v in os.environ.items()}
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split() == ["False", "False"]


def test_old_module_paths_are_the_new_modules() -> None:
    """Every 0.1 path of the flat layout still imports, as the very module that moved."""
    import importlib
    import warnings

    from hurex_mj._moved import MOVED

    for old, new in MOVED.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            assert importlib.import_module(old) is importlib.import_module(new), old


def test_an_old_module_path_warns_with_its_new_home() -> None:
    code = ("import warnings; warnings.simplefilter('error', DeprecationWarning)\n"
            "try:\n    import hurex_mj.twin\nexcept DeprecationWarning as w:\n    print(w)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True)
    assert "hurex_mj.twin moved to hurex_mj.plant.twin" in out.stdout
    code = "from hurex_mj.twin import KneeTwin; from hurex_mj import pma, env; print(KneeTwin.__module__)"
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd="/", capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "hurex_mj.plant.twin"


def test_the_public_module_paths_do_not_warn() -> None:
    code = ("import warnings; warnings.simplefilter('error')\n"
            "import hurex_mj.pma, hurex_mj.env\n"
            "from hurex_mj import pma\n"
            "print(hurex_mj.pma.__name__, hurex_mj.env.__name__)")
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["hurex_mj.physics.pma", "hurex_mj.sim.env"]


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


def test_names_of_the_0_1_api_that_moved_still_answer() -> None:
    from hurex_mj.controllers import make_controller
    from hurex_mj.analysis.report_tables import SPASTICITY_PAIR
    from hurex_mj.video import DEFAULT_SIZE, MAX_FPS, QUALITIES  # noqa: F401

    assert SPASTICITY_PAIR == ("gait_spastic", "gait_patient") and MAX_FPS == 120.0
    gains = make_controller("pid").gains
    with pytest.warns(DeprecationWarning, match="gains.name"):
        assert gains["stiffness"] == gains.stiffness
