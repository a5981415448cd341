"""Bridge sessions that go wrong on the server's side or in the handshake: each ends as it says, never as a controller fault."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest

from hurex_mj.bridge import wire
from hurex_mj.bridge.client import BridgeClient
from hurex_mj.bridge.drive import drive
from hurex_mj.bridge.endpoint import ServerEndpoint
from hurex_mj.bridge.serve import ClientLost, serve
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.sim.scenario import load_scenario


class Server:
    """`serve` in a thread: its port once bound, its record or exception once ended."""

    def __init__(self, out, duration: float, scenario: str = "nominal_sine", **options) -> None:
        self.ready, self.result = threading.Event(), {}
        settings = BridgeSettings(**{"port": 0, "connect_timeout": 20.0, **options})

        def run() -> None:
            try:
                self.result["record"] = serve(load_scenario(scenario), "ff_pid", settings, out, figures=False,
                                              duration=duration, on_ready=self._bound)
            except BaseException as exc:  # noqa: BLE001 - looked at by the test
                self.result["error"] = exc
                self.ready.set()

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()
        assert self.ready.wait(20), "the server did not bind"

    def _bound(self, host: str, port: int) -> None:
        self.port = port
        self.ready.set()

    def join(self) -> dict:
        self.thread.join(60)
        assert not self.thread.is_alive(), "the server did not end"
        return self.result


def test_a_socket_error_loses_the_client_into_the_safe_state_never_a_controller_fault(tmp_path, monkeypatch):
    real_send = ServerEndpoint.send_measurement

    def unreachable(self, seq, values):
        if seq >= 20:
            raise OSError(113, "No route to host")
        return real_send(self, seq, values)

    monkeypatch.setattr(ServerEndpoint, "send_measurement", unreachable)
    server = Server(tmp_path, 2.0)
    with BridgeClient("127.0.0.1", server.port, timeout=3.0) as client:
        summary = client.run(lambda tick: (0.0, 0.0))  # END still gets through: only measurements fail
    assert (summary.reason, summary.ticks) == ("client_lost", 20)
    result = server.join()
    assert isinstance(result["error"], ClientLost)
    assert "unreachable" in str(result["error"]) and "tick 20" in str(result["error"])
    record = result["error"].record
    assert record["bridge"]["ended"] == "client_lost"
    assert [e["cause"] for e in record["events"]] == ["controller_missed_tick"]
    assert record["events"][0]["time_s"] == pytest.approx(0.2)


def test_a_defect_of_the_bridge_is_raised_with_the_files_kept_aside(tmp_path, monkeypatch):
    from hurex_mj.bridge import remote

    def broken(self, t, m, r):
        raise KeyError("a bug")

    monkeypatch.setattr(remote.RemoteController, "_values", broken)
    server = Server(tmp_path, 1.0)
    with BridgeClient("127.0.0.1", server.port, timeout=3.0) as client:
        summary = client.run(lambda tick: (0.0, 0.0))
    assert summary.reason == "server_error"
    result = server.join()
    assert isinstance(result["error"], KeyError)
    metrics = json.loads((tmp_path / "nominal_sine" / "bridge.partial" / "metrics.json").read_text())
    assert metrics["bridge"]["ended"] == "server_error"
    assert "controller_exception" not in [e["cause"] for e in metrics["events"]]


def test_a_lost_welcome_is_sent_again_with_the_same_token(tmp_path):
    server = Server(tmp_path, 0.5, client_timeout=0.5)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(5.0)
    hello = wire.pack(wire.HELLO, nonce=12345)
    sock.sendto(hello, ("127.0.0.1", server.port))
    first = wire.parse(sock.recvfrom(4096)[0])  # this WELCOME is "lost": the client asks again
    sock.sendto(hello, ("127.0.0.1", server.port))
    while True:
        layout, values = wire.parse(sock.recvfrom(4096)[0])
        if layout is wire.WELCOME:
            break
        assert layout is wire.MEASUREMENT  # the first tick's, sent meanwhile
    assert first[0] is wire.WELCOME and values["token"] == first[1]["token"] and values["nonce"] == 12345
    sock.close()
    result = server.join()
    assert isinstance(result["error"], ClientLost) and result["error"].record["bridge"]["welcomes_resent"] == 1


def test_one_client_object_serves_two_sessions_in_a_row(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # a free port, for both servers in turn
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    summaries = []
    with BridgeClient("127.0.0.1", port, timeout=10.0) as client:
        for k in range(2):
            server = Server(tmp_path / str(k), 0.5, port=port)
            client.connect()
            summaries.append(client.run(lambda tick: (0.0, 0.0)))
            assert "error" not in server.join()
    assert [(s.reason, s.ticks) for s in summaries] == [("done", 50), ("done", 50)]


def test_real_time_silence_counts_from_the_first_tick_not_from_the_wait_for_hello(tmp_path):
    server = Server(tmp_path, 0.5, clock="realtime", client_timeout=1.0)
    time.sleep(1.5)  # longer than the client timeout, before any tick
    summary = drive(load_scenario("nominal_sine"), "ff_pid", "127.0.0.1", server.port, timeout=5.0)
    result = server.join()
    assert summary.reason == "done", result.get("error")
    assert result["record"]["bridge"]["ticks_run"] == 50


def test_a_real_time_command_wait_never_exceeds_the_watchdog(tmp_path):
    """At a 20 ms tick, 0.8 of the period is beyond the supervisor's 10 ms latency limit: the
    wait WELCOME announces is the limit, so a command in time is never a late tick."""
    scenario = tmp_path / "slow_tick.toml"
    scenario.write_text('[reference]\nkind = "sine"\namplitude_deg = 10.0\nperiod_s = 20.0\n'
                        '[run]\ncontrollers = ["ff_pid"]\n[controller.ff_pid]\nsample_time = 0.02\n')
    server = Server(tmp_path, 0.2, scenario=str(scenario), clock="realtime")
    with BridgeClient("127.0.0.1", server.port, timeout=5.0) as client:
        welcome = client.connect()
        client.run(lambda tick: (0.0, 0.0))
    server.join()
    assert welcome.sample_time == 0.02 and welcome.deadline == pytest.approx(0.01)


def test_the_python_example_client_tracks_the_sine(tmp_path):
    """examples/bridge/pd_client.py's policy through the bridge: every tick answered, and its
    own error record is the run's (nominal_sine's sensors are ideal)."""
    import math
    import runpy
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "bridge" / "pd_client.py"
    if not example.exists():
        pytest.skip(f"{example} is not here (an installed package without the checkout)")
    policy = runpy.run_path(str(example))["pd_policy"](20.0, 1.0)
    server = Server(tmp_path, 2.0)
    with BridgeClient("127.0.0.1", server.port, timeout=5.0) as client:
        summary = client.run(policy)
    record = server.join()["record"]
    rmse = math.degrees(math.sqrt(sum(e * e for e in policy.errors) / len(policy.errors)))
    assert summary.ticks == len(policy.errors) == 200
    errors_deg = [math.degrees(e) for e in policy.errors]
    assert max(abs(e) for e in errors_deg) <= record["max_abs_error_deg"] + 1e-9
    assert rmse == pytest.approx(record["rmse_deg"], rel=0.05)  # the run's RMSE also counts its final state
