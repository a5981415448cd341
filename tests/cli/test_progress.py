"""The command line's progress bar: drawn on a terminal with the time left, absent in logs, and fed by the long commands (issue 24)."""

from __future__ import annotations

import io

from hurex_mj import cli
from hurex_mj.bench import speed
from hurex_mj.cli.progress import progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_on_a_terminal_shows_the_time_left_and_none_in_a_log() -> None:
    assert progress_bar("log", stream=io.StringIO()) is None
    screen = Terminal()
    show = progress_bar("work", stream=screen)
    assert show is not None
    show(0.5)
    assert "work" in screen.getvalue() and "50.0 %" in screen.getvalue() and "left" in screen.getvalue()
    show(1.0)


def test_identify_device_reports_each_seed_done(tmp_path, monkeypatch) -> None:
    told: list[float] = []
    monkeypatch.setattr("hurex_mj.cli.identify.progress_bar", lambda label: told.append)
    assert cli.main(["identify", "device", "--seeds", "2", "--duration", "5", "--out", str(tmp_path)]) == cli.EXIT_OK
    assert told == [0.5, 1.0]


def test_the_benchmark_reports_each_case_done(monkeypatch) -> None:
    for case in ("measure", "closed_loop", "lockstep", "controller_ticks_us", "compile_times"):
        monkeypatch.setattr(speed, case, lambda *args, _name=case: {"case": _name})
    told: list[float] = []
    figures = speed.run_all(progress=told.append)
    assert told == [0.2, 0.4, 0.6, 0.8, 1.0]
    assert figures["lockstep"] == {"case": "lockstep"} and figures["settings"]["batch_runs"] == 64


def test_soak_draws_its_progress(tmp_path, monkeypatch) -> None:
    told: list[float] = []
    monkeypatch.setattr("hurex_mj.cli.soak.progress_bar", lambda label: told.append)
    assert cli.main(["soak", "--duration", "2", "--no-tracemalloc", "--json", str(tmp_path / "soak.json")]) \
        == cli.EXIT_OK
    assert told and told == sorted(told) and told[-1] == 1.0
