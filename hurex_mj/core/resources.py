"""Locate the shipped MJCF assets and scenario files, in a wheel and in an editable install alike.

``assets/`` and ``scenarios/`` at the top of the repository are installed as the packages
``hurex_mj.assets`` and ``hurex_mj.scenarios`` by ``package-dir`` in ``pyproject.toml``, the
one mechanism that maps them (a wheel copies them inside ``hurex_mj/``; an editable install
points the two names at the checkout's folders). Their location comes from the import
system, never from a guess about the folder layout.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _package_folder(package: str) -> Path:
    spec = importlib.util.find_spec(package)
    locations = list(spec.submodule_search_locations or ()) if spec is not None else []
    if not locations:
        raise FileNotFoundError(f"{package} is not installed: install hurex-mj (pip install . or pip install -e .)")
    return Path(locations[0])


def asset_path(*parts: str) -> Path:
    """Path of a file under the MJCF assets folder, e.g. ``asset_path("hurex_knee", "scene.xml")``."""
    folder = _package_folder("hurex_mj.assets")
    path = folder.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"asset {'/'.join(parts)} not found in {folder}")
    return path


def scenario_dir() -> Path:
    """Folder of the shipped scenario files."""
    return _package_folder("hurex_mj.scenarios")
