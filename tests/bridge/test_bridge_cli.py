"""``hurex-mj serve`` and ``hurex-mj drive`` against bad input, a vanished client and Ctrl-C: one line and exit 2
for every bad flag before any work, exit 1 with one line for a lost or absent peer, exit 130 with whole files.

The bad-input cases run the command line in this process (:func:`hurex_mj.cli.main`); a lost
client and Ctrl-C run ``hurex-mj serve`` as a subprocess (its ready line gives the port) with
a Python client in a thread of this one.
"""

from __future__ import annotations

import json
import signal
import socket
import threading
import time

import numpy as np
import pytest

from hurex_mj import cli
from hurex_mj.bridge.client import BridgeClient
from hurex_mj.bridge.serve import ClientLost
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario, make_controller


def status_of(argv: list[str]) -> int:
    """`hurex-mj ARGV`'s exit status (argparse's usage error exits by SystemExit)."""
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return exc.code


def error_line(text: str) -> str:
    """The one error line of a command's stderr (no traceback, exactly one ``error:`` line)."""
    assert "Traceback" not in text, text
    lines = [line for line in text.splitlines() if "error:" in line]
    assert len(lines) == 1, text
    return lines[0]


@pytest.fixture
def no_build(monkeypatch):
    """Fail the test if the served scenario is built (work done before the input was checked)."""
    import hurex_mj.bridge.serve

    def built(*args, **kwargs):
        raise AssertionError("the scenario was built before the bad input was reported")

    monkeypatch.setattr(hurex_mj.bridge.serve, "build", built)


@pytest.mark.parametrize("flags, named", [
    (["--port", "70000"], ["--port", "[0, 65535]"]),
    (["--port", "-1"], ["--port", "[0, 65535]"]),
    (["--deadline", "0"], ["--deadline", "(0, 1]"]),
    (["--deadline", "1.5"], ["--deadline", "(0, 1]"]),
    (["--held-ticks", "-1"], ["--held-ticks", "[0, 1000]"]),
    (["--held-ticks", "0.5"], ["--held-ticks"]),
    (["--client-timeout", "0"], ["--client-timeout", "(0, 3600]"]),
    (["--host", "10.0.0.1"], ["10.0.0.1", "--allow-remote"]),
    (["--host", "not-an-ip"], ["--host", "IPv4 or IPv6"]),
    (["--host", "1.2.3"], ["--host", "IPv4 or IPv6"]),
    (["--clock", "fast"], ["--clock", "lockstep", "realtime"]),
])
def test_serve_rejects_bad_flags_in_one_line_before_any_work(tmp_path, capsys, no_build, flags, named) -> None:
    out = tmp_path / "out"
    status = status_of(["serve", "nominal_sine", *flags, "--out", str(out), "--connect-timeout", "1"])
    assert status == cli.EXIT_BAD_INPUT
    captured = capsys.readouterr()
    line = error_line(captured.err)
    for word in named:
        assert word in line, line
    assert "listening" not in captured.err and not out.exists()


def test_serve_on_a_port_in_use_names_it_before_any_work(tmp_path, capsys, no_build) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        status = status_of(["serve", "nominal_sine", "--port", str(port), "--out", str(tmp_path / "out")])
    assert status == cli.EXIT_BAD_INPUT
    captured = capsys.readouterr()
    line = error_line(captured.err)
    assert f"port {port}" in line and "in use" in line and "--port" in line, line
    assert "listening" not in captured.err
    assert not list((tmp_path / "out").iterdir())


def test_serve_on_an_address_of_another_machine_names_the_host(tmp_path, capsys, no_build) -> None:
    """192.0.2.1 (TEST-NET-1, RFC 5737) is no address of this machine: the bind fails on the host, not the port."""
    status = status_of(["serve", "nominal_sine", "--host", "192.0.2.1", "--allow-remote", "--port", "0",
                       "--out", str(tmp_path / "out")])
    assert status == cli.EXIT_BAD_INPUT
    line = error_line(capsys.readouterr().err)
    assert "192.0.2.1" in line and "--host" in line and "--port" not in line, line


def test_serve_on_every_address_warns(tmp_path, capsys) -> None:
    """--allow-remote with 0.0.0.0 binds (port 0: any free one) and warns in one line; with no
    client it ends after --connect-timeout with exit 1."""
    status = status_of(["serve", "nominal_sine", "--host", "0.0.0.0", "--allow-remote", "--port", "0",
                       "--connect-timeout", "0.3", "--out", str(tmp_path / "out")])
    assert status == cli.EXIT_FAILED
    err = capsys.readouterr().err
    warning = [line for line in err.splitlines() if "warning" in line]
    assert len(warning) == 1 and "0.0.0.0" in warning[0] and "not loopback" in warning[0], err
    assert "hurex-mj serve: listening on 0.0.0.0:" in err
    assert "no client said HELLO within 0.3 s" in error_line(err)


@pytest.mark.parametrize("flags, named", [
    (["--port", "0"], ["--port", "[1, 65535]"]),
    (["--port", "65536"], ["--port", "[1, 65535]"]),
    (["--host", "no such host!"], ["--host", "an IP address or a host name"]),
    (["--timeout", "0"], ["--timeout", "(0, 3600]"]),
])
def test_drive_rejects_bad_flags_in_one_line(capsys, flags, named) -> None:
    status = status_of(["drive", "nominal_sine", "--controller", "ff_pid", "--timeout", "1", *flags])
    assert status == cli.EXIT_BAD_INPUT
    line = error_line(capsys.readouterr().err)
    for word in named:
        assert word in line, line


def test_drive_with_no_server_fails_within_its_timeout(capsys) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    tic = time.monotonic()
    status = status_of(["drive", "nominal_sine", "--controller", "ff_pid", "--port", str(port), "--timeout", "1"])
    assert status == cli.EXIT_FAILED
    assert time.monotonic() - tic < 6.0  # the timeout, and the controller's construction
    line = error_line(capsys.readouterr().err)
    assert f"127.0.0.1:{port}" in line and "1 s" in line, line


def test_drive_against_another_scenario_is_bad_input(capsys, server_thread) -> None:
    """The controller is built on the scenario's nominal model: driving a server of another
    scenario is refused (exit 2, both names); the server, left without commands, ends client_lost."""
    server = server_thread("step_response", duration=1.0, client_timeout=0.5)
    status = status_of(["drive", "nominal_sine", "--controller", "ff_pid", "--port", str(server.port), "--timeout", "5"])
    assert status == cli.EXIT_BAD_INPUT
    line = error_line(capsys.readouterr().err)
    assert "'step_response'" in line and "'nominal_sine'" in line, line
    with pytest.raises(ClientLost):
        server.result()


# ---- the subprocess: a lost client, Ctrl-C ----
def _policy(answered: list, stop_at: int | None = None, blocked: threading.Event | None = None,
            released: threading.Event | None = None):
    controller = make_controller(load_scenario("nominal_sine"), "ff_pid")
    controller.reset()

    def answer(tick):
        if stop_at is not None and len(answered) == stop_at:
            if blocked is None:
                raise ConnectionAbortedError("the client is gone")
            blocked.set()
            released.wait(30)
        answered.append(tick.seq)
        return controller.step(tick.time, tick.measurement, tick.reference)
    return answer


def _client_thread(port: int, policy, result: dict) -> threading.Thread:
    def run() -> None:
        try:
            with BridgeClient("127.0.0.1", port, timeout=20.0) as client:
                result["summary"] = client.run(policy)
        except BaseException as exc:  # noqa: BLE001 - the test looks at it
            result["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def _whole_run(folder) -> tuple[dict, RunLog]:
    """The run's files parse: metrics.json, log.npz, log.csv (one row per log row); no other run folder (a
    whole run's leaves no ``bridge.partial``, a broken one's no ``bridge``)."""
    metrics = json.loads((folder / "metrics.json").read_text())
    log = RunLog.load_npz(folder / "log.npz")
    rows = (folder / "log.csv").read_text().strip().splitlines()
    assert len(rows) == len(log.time) + 1
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]
    return metrics, log


def test_serve_exits_1_when_the_client_vanishes(tmp_path, serve_process) -> None:
    out = tmp_path / "out"
    server = serve_process(["nominal_sine", "--port", "0", "--duration", "3", "--client-timeout", "0.5",
                            "--no-figures", "--out", str(out)])
    answered, result = [], {}
    _client_thread(server.port, _policy(answered, stop_at=40), result).join(30)
    assert isinstance(result.get("error"), ConnectionAbortedError)
    status, stdout, err = server.finish()
    assert status == cli.EXIT_FAILED
    line = error_line(err)
    assert "the client sent no command for 0.5 s at tick 40" in line, line
    metrics, log = _whole_run(out / "nominal_sine" / "bridge")
    assert metrics["bridge"]["ended"] == "client_lost" and metrics["bridge"]["ticks_run"] == 41
    np.testing.assert_array_equal(log.duties[40:], 0.0)


@pytest.mark.parametrize("where", ["waiting for a command", "free running", "real time"])
def test_ctrl_c_writes_whole_files_and_ends_the_session(tmp_path, serve_process, where) -> None:
    """SIGINT mid-run, while the server waits for a command, anywhere in its loop, or in real time
    (mostly waiting for a tick's time): exit 130, the run up to then is kept aside in
    ``bridge.partial/`` as whole files with ``bridge.ended == "interrupted"`` (no ``bridge/``: an
    interrupted run never takes a run's place), and the client ends with the server's END
    (interrupted)."""
    out = tmp_path / "out"
    clock = ["--clock", "realtime"] if where == "real time" else []
    server = serve_process(["nominal_sine", "--port", "0", "--duration", "60", "--no-figures", "--out", str(out),
                            *clock])
    answered, result = [], {}
    blocked, released = threading.Event(), threading.Event()
    if where == "waiting for a command":
        policy = _policy(answered, stop_at=100, blocked=blocked, released=released)
    else:
        policy = _policy(answered)
    client = _client_thread(server.port, policy, result)
    until = time.monotonic() + 30
    while len(answered) < 150 and not blocked.is_set() and time.monotonic() < until:
        time.sleep(0.01)
    assert len(answered) >= 100, "the run did not start"
    server.proc.send_signal(signal.SIGINT)
    status, stdout, err = server.finish()
    released.set()
    client.join(30)
    assert status == cli.EXIT_INTERRUPTED, err
    assert "Traceback" not in err and "interrupted" in err
    assert "error" not in result, result.get("error")
    assert result["summary"].reason == "interrupted"
    metrics, log = _whole_run(out / "nominal_sine" / "bridge.partial")
    bridge = metrics["bridge"]
    assert bridge["ended"] == "interrupted" and bridge["ticks_planned"] == 6000
    # the tick being answered when the signal came is not run (in the first case: tick 100, whose command waited)
    assert bridge["ticks_run"] in ((100,) if blocked.is_set() else (len(answered) - 1, len(answered)))
    assert len(log.time) == bridge["ticks_run"] + 1
    assert result["summary"].server_ticks == bridge["ticks_run"]


def test_ctrl_c_before_any_client_writes_nothing(tmp_path, serve_process) -> None:
    out = tmp_path / "out"
    server = serve_process(["nominal_sine", "--port", "0", "--no-figures", "--out", str(out)])
    server.proc.send_signal(signal.SIGINT)
    status, _, err = server.finish()
    assert status == cli.EXIT_INTERRUPTED and "Traceback" not in err
    assert not list(out.iterdir())
