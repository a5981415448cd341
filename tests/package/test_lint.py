"""The source passes ruff (pyflakes errors, import order) as configured in pyproject.toml."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_ruff_finds_nothing() -> None:
    pytest.importorskip("ruff", reason="ruff comes with the test extra")
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not run from a source checkout")
    out = subprocess.run([sys.executable, "-m", "ruff", "check", "hurex_mj", "controllers", "tests", "examples"], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
