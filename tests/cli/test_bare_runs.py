"""Runs without the safety supervisor whose controller fails (issue 26 item 6): a failed run,
one line naming scenario, controller and time, exit 3, the log up to the failure kept in
``<controller>.partial``; the twin's own check of its input stays the API user's InputError."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hurex_mj import cli
from hurex_mj.core.fields import InputError
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.sim.runlog import RunLog

FAULT_START_S = 0.3
BARE = """description = "a bare run with a controller that fails"
[reference]
kind = "sine"
amplitude_deg = 10.0
period_s = 2.0
cycles = 1.0
[[faults]]
start_s = {start}
kind = "{kind}"
{extra}
[safety]
enabled = false
[run]
controllers = ["pid"]
"""
FAULTS = {"controller_nonfinite": "", "encoder_dropout": "", "load_cell_nan": 'pma = "flexor"',
          "controller_raise": ""}


def bare_scenario(folder: Path, kind: str) -> Path:
    path = folder / f"bare_{kind}.toml"
    path.write_text(BARE.format(start=FAULT_START_S, kind=kind, extra=FAULTS[kind]), encoding="utf-8")
    return path


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_a_bare_run_whose_controller_fails_is_a_failed_run_with_its_log_kept(tmp_path, capsys, kind):
    scenario = bare_scenario(tmp_path, kind)
    out = tmp_path / "out"
    status = cli.main(["run", str(scenario), "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err and "is not a finite number" not in err, err
    assert status == cli.EXIT_IMPOSSIBLE
    lines = [line for line in err.splitlines() if line.startswith("hurex-mj:") and "hurex-mj run:" not in line]
    assert len(lines) == 1, err
    line = lines[0]
    partial = out / f"bare_{kind}" / "pid.partial"
    assert line.startswith("hurex-mj: run failed: ")
    assert f"scenario 'bare_{kind}'" in line and "controller 'pid'" in line
    assert f"t = {FAULT_START_S:.3f} s" in line and "[safety] enabled = false" in line and str(partial) in line
    log = RunLog.load_npz(partial / "log.npz")
    assert (partial / "log.csv").exists()
    assert log.time[0] == 0.0 and math.isclose(log.time[-1], FAULT_START_S, abs_tol=1e-9)
    assert len(log.time) == round(FAULT_START_S / 0.01) + 1  # every tick up to the failure, the state then last
    assert all(math.isfinite(v) for v in log.duties.ravel())
    assert not (out / f"bare_{kind}" / "pid").exists()  # no result claims to be the whole run


def test_a_bare_run_in_paper_is_a_failed_run_with_exit_3(tmp_path, capsys):
    scenario = bare_scenario(tmp_path, "controller_raise")
    status = cli.main(["paper", "--scenario", str(scenario), "--out", str(tmp_path / "out"), "--workers", "1",
                       "--no-figures", "--no-gain-study"])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert status == cli.EXIT_IMPOSSIBLE
    assert "RunFailed" in err and "t = 0.300 s" in err


def test_the_twins_own_check_of_a_non_finite_duty_stays_the_api_users_input_error():
    twin = KneeTwin()
    with pytest.raises(InputError, match=r"valves\[0\] = nan is not a finite number"):
        twin.step((math.nan, 0.0), 0.01)
