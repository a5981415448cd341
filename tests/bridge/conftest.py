"""Shared set-up of the bridge's hostile tests: a server in a thread of this process, or ``hurex-mj serve`` as a
subprocess, on a free loopback port, and the comparison with the in-process run.

MuJoCo's callbacks are process-wide: a served run in a thread and an in-process run must
not overlap, so every in-process reference run here starts after the server's thread ended.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from hurex_mj.bridge.serve import serve
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.core.files import json_safe
from hurex_mj.experiments.record import run_record
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario

#: The log's columns a served run must reproduce (compute_time is the wall clock, a network round trip in it).
RUN_COLUMNS = ("time", "reference", "knee", "knee_measured", "knee_velocity", "hip", "pressures_bar", "cable_forces",
               "duties", "air_used")
#: Metrics that measure the wall clock or name the folder, not the run.
TIMING_METRICS = {"controller", "tick_mean_us", "tick_median_us", "tick_p99_us", "tick_max_us"}
LISTENING = re.compile(r"hurex-mj serve: listening on (\S+):(\d+)$")


class ServerThread:
    """:func:`hurex_mj.bridge.serve.serve` of one scenario in a daemon thread; :meth:`result` joins it."""

    def __init__(self, scenario_name: str, out: Path, *, controller: str = "ff_pid", duration: float | None = 2.0,
                 **settings) -> None:
        self.scenario = load_scenario(scenario_name)
        self.out = Path(out)
        self.settings = BridgeSettings(**{"port": 0, "connect_timeout": 20.0, **settings})
        self.record: dict | None = None
        self.error: BaseException | None = None
        self._ready = threading.Event()
        self.port = 0
        self._thread = threading.Thread(target=self._serve, args=(controller, duration), daemon=True)
        self._thread.start()
        assert self._ready.wait(30), "the server did not bind"
        if self.error is not None:
            raise self.error

    def _serve(self, controller: str, duration: float | None) -> None:
        def ready(host: str, port: int) -> None:
            self.port = port
            self._ready.set()

        try:
            self.record = serve(self.scenario, controller, self.settings, self.out, figures=False,
                                duration=duration, on_ready=ready)
        except BaseException as exc:  # noqa: BLE001 - the test's thread looks at it
            self.error = exc
        finally:
            self._ready.set()

    def join(self, timeout: float = 60.0) -> None:
        self._thread.join(timeout)
        assert not self._thread.is_alive(), "the server did not end"

    def result(self, timeout: float = 60.0) -> dict:
        """The metrics record; the server's exception raised here if it raised one."""
        self.join(timeout)
        if self.error is not None:
            raise self.error
        return self.record

    @property
    def folder(self) -> Path:
        return self.out / self.scenario.name / "bridge"


@pytest.fixture
def server_thread(tmp_path):
    """A factory of :class:`ServerThread` writing under the test's tmp_path; every one is joined at the end."""
    started: list[ServerThread] = []

    def start(scenario_name: str = "nominal_sine", **options) -> ServerThread:
        server = ServerThread(scenario_name, options.pop("out", tmp_path / "served"), **options)
        started.append(server)
        return server

    yield start
    for server in started:
        server.join(60.0)


def hurex_mj_command() -> list[str]:
    """The installed ``hurex-mj`` (the console script beside this Python, else ``python -m hurex_mj``)."""
    script = Path(sys.executable).with_name("hurex-mj")
    return [str(script)] if script.exists() else [sys.executable, "-m", "hurex_mj"]


def _default_sigint() -> None:  # a child of a shell's background job may inherit SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class ServeProcess:
    """``hurex-mj serve ARGS`` as a subprocess (or `command` instead of the console script); :attr:`port` is
    read from its ready line."""

    def __init__(self, args: list[str], cwd: Path, command: list[str] | None = None) -> None:
        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([*(command or hurex_mj_command()), "serve", *args], cwd=cwd, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     preexec_fn=_default_sigint)
        self.stderr_lines: list[str] = []
        line = ""
        while True:  # the ready line, or the process's end
            line = self.proc.stderr.readline()
            if not line:
                break
            self.stderr_lines.append(line.rstrip("\n"))
            match = LISTENING.match(line.strip())
            if match:
                self.host, self.port = match.group(1), int(match.group(2))
                return
        self.proc.wait(30)
        raise AssertionError(f"hurex-mj serve ended ({self.proc.returncode}) before listening: "
                             + "\n".join(self.stderr_lines))

    def finish(self, timeout: float = 60.0) -> tuple[int, str, str]:
        """Wait for the end: (exit status, stdout, the whole stderr)."""
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
            raise AssertionError("hurex-mj serve did not end: " + err) from None
        return self.proc.returncode, out, "\n".join(self.stderr_lines) + "\n" + err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.communicate()


@pytest.fixture
def serve_process(tmp_path):
    """A factory of :class:`ServeProcess` run in tmp_path; every one still running at the end is killed."""
    started: list[ServeProcess] = []

    def start(args: list[str], command: list[str] | None = None) -> ServeProcess:
        process = ServeProcess(args, tmp_path, command)
        started.append(process)
        return process

    yield start
    for process in started:
        process.kill()


def assert_run_equals(folder: Path, record: dict, reference: RunLog, scenario_name: str, controller: str,
                      rows: int | None = None) -> None:
    """The served run in `folder` (and its `record`) is `reference`, every column but compute_time and every
    metric but the timing ones; `rows`: only the first rows of the log are compared (an early end)."""
    log = RunLog.load_npz(folder / "log.npz")
    for column in RUN_COLUMNS:
        ours, theirs = getattr(log, column), getattr(reference, column)
        if rows is not None:
            ours, theirs = ours[:rows], theirs[:rows]
        np.testing.assert_array_equal(ours, theirs, err_msg=column)
    if rows is not None:
        return
    assert json.dumps(log.events) == json.dumps(reference.events)  # as text: a NaN duty in an event is equal
    expected = run_record(reference, load_scenario(scenario_name), controller)
    on_disk = json.loads((folder / "metrics.json").read_text())
    for key, value in expected.items():
        if key not in TIMING_METRICS:
            assert on_disk[key] == json_safe(value), key
            assert json_safe(record[key]) == json_safe(value), key


@pytest.fixture
def same_run():
    """:func:`assert_run_equals` (the test modules are not importable: pytest's importlib mode)."""
    return assert_run_equals
