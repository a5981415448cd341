"""The documentation site builds with warnings as errors, and its API reference covers every module (issue 24)."""

from __future__ import annotations

import importlib.util
import os
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hurex_mj

ROOT = Path(__file__).resolve().parents[2]
#: Modules the API reference leaves out: the command line (its reference is `--help`).
NOT_IN_THE_REFERENCE = ("hurex_mj.cli", "hurex_mj.__main__")


def package_modules() -> list[str]:
    found = []
    for info in pkgutil.walk_packages(hurex_mj.__path__, prefix="hurex_mj."):
        if not info.ispkg and not info.name.startswith(NOT_IN_THE_REFERENCE):
            if info.name.count(".") >= 2:  # hurex_mj.<layer>.<module>...
                found.append(info.name)
    return sorted(found)


@pytest.mark.slow
def test_the_docs_site_builds_strict_and_documents_every_module(tmp_path) -> None:
    if not (ROOT / "mkdocs.yml").is_file():
        pytest.skip("not run from a source checkout")
    mkdocs = Path(sys.executable).with_name("mkdocs")
    if importlib.util.find_spec("mkdocstrings") is None or not mkdocs.is_file():
        pytest.skip("the docs extra is not installed (pip install \".[docs]\"; `make install` installs it)")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", DISABLE_MKDOCS_2_WARNING="true")
    site = tmp_path / "site"
    result = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(site)], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    pages = "".join(p.read_text(encoding="utf-8") for p in (site / "reference").rglob("index.html"))
    missing = [m for m in package_modules() if f'id="{m}"' not in pages]
    assert not missing, f"modules without a section in the API reference: {missing}"
    twin = (site / "reference" / "plant" / "index.html").read_text(encoding="utf-8")
    assert "knee_velocity" in twin and "air_exhausted" in twin  # the twin's state table, from its docstring
    assert "flowchart LR" in (site / "architecture" / "index.html").read_text(encoding="utf-8")
    shutil.rmtree(site)
