"""Locate the shipped MJCF assets and scenario files, installed or in a source checkout.

A wheel installs ``assets/`` and ``scenarios/`` inside the package (``hurex_mj/assets``,
``hurex_mj/scenarios``, see ``pyproject.toml``); a source checkout keeps them at the top
level beside ``hurex_mj/``. Both layouts are searched, installed first.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"hurex_mj data folder {name!r} not found beside or inside {_PACKAGE_DIR}")


def asset_path(*parts: str) -> Path:
    """Path of a file under the MJCF assets folder, e.g. ``asset_path("hurex_knee", "scene.xml")``."""
    path = _data_dir("assets").joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"asset {'/'.join(parts)} not found in {path.parent}")
    return path


def scenario_dir() -> Path:
    """Folder of the shipped scenario files."""
    return _data_dir("scenarios")
