"""`hurex-mj --version` (issue 24)."""

from __future__ import annotations

import pytest

import hurex_mj
from hurex_mj import cli


def test_version_prints_the_package_version_and_exits_0(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"hurex-mj {hurex_mj.__version__}"
