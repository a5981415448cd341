"""A lockstep bridge run is the in-process run: the same log and metrics, bit for bit, with or without faults.

The server (:func:`hurex_mj.bridge.serve.serve`) runs in a thread, the shipped controller
as the client (:func:`hurex_mj.bridge.drive.drive`) in this one, over loopback UDP; the
reference run is :func:`hurex_mj.sim.build.run_scenario`, the runner of ``hurex-mj run``.
"""

from __future__ import annotations

import json
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hurex_mj.bridge import wire
from hurex_mj.bridge.drive import drive
from hurex_mj.bridge.serve import serve
from hurex_mj.bridge.settings import BridgeSettings
from hurex_mj.core.fields import FieldError
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.runlog import RunLog
from hurex_mj.sim.scenario import load_scenario


def served(scenario_name: str, controller: str, out, duration: float, **options) -> tuple[dict, object]:
    """Serve `scenario_name` in a thread and drive it with `controller`; returns (record, summary)."""
    scenario = load_scenario(scenario_name)
    ready, result = threading.Event(), {}
    bridge = BridgeSettings(port=0, connect_timeout=30.0, **options)

    def server() -> None:
        try:
            result["record"] = serve(scenario, controller, bridge, out, figures=False, duration=duration,
                                     on_ready=lambda host, port: (result.update(port=port), ready.set()))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test's thread
            result["error"] = exc
            ready.set()

    thread = threading.Thread(target=server, daemon=True)
    thread.start()
    assert ready.wait(30), "the server did not bind"
    summary = drive(scenario, controller, "127.0.0.1", result["port"], timeout=30.0)
    thread.join(60)
    assert not thread.is_alive(), "the server did not end"
    if "error" in result:
        raise result["error"]
    return result["record"], summary


def reference_run(scenario_name: str, controller: str, duration: float | None):
    """The in-process run of ``hurex-mj run`` the served one must equal."""
    return run_scenario(load_scenario(scenario_name), controller, duration=duration)


@pytest.mark.parametrize("controller", ["ff_pid", "pid"])
def test_lockstep_nominal_sine_is_the_in_process_run(tmp_path, controller, same_run) -> None:
    record, summary = served("nominal_sine", controller, tmp_path, 4.0)
    assert summary.reason == "done" and summary.ticks == record["bridge"]["ticks_planned"] == 400
    assert record["bridge"]["commands_accepted"] == 400 and record["bridge"]["dropped_total"] == 0
    same_run(tmp_path / "nominal_sine" / "bridge", record, reference_run("nominal_sine", controller, 4.0),
             "nominal_sine", controller)


@pytest.mark.parametrize("scenario_name", ["sine_encoder_spike", "sine_controller_missed_tick",
                                           "sine_controller_late_tick", "sine_controller_nonfinite",
                                           "sine_load_cell_nan", "gait_valve_stuck_open_inlet"])
def test_lockstep_fault_scenarios_give_the_in_process_events(tmp_path, scenario_name, same_run) -> None:
    """Sensor, controller and valve faults, each with its supervisor events: a missed tick
    of the scenario's controller faults sends no measurement, as the in-process controller
    is not asked."""
    scenario = load_scenario(scenario_name)
    duration = scenario.faults[0].start + 1.5
    record, summary = served(scenario_name, "ff_pid", tmp_path, duration)
    assert record["event_count"] >= 1, "the fault gave no event: the comparison would show nothing"
    same_run(tmp_path / scenario_name / "bridge", record, reference_run(scenario_name, "ff_pid", duration),
             scenario_name, "ff_pid")
    assert summary.ticks == record["bridge"]["measurements_sent"]


@pytest.mark.slow
def test_lockstep_full_nominal_sine_is_the_in_process_run(tmp_path, same_run) -> None:
    """The issue's done-when at the scenario's own length (60 s)."""
    record, _ = served("nominal_sine", "ff_pid", tmp_path, None)
    same_run(tmp_path / "nominal_sine" / "bridge", record, reference_run("nominal_sine", "ff_pid", None),
             "nominal_sine", "ff_pid")


_values = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=50, deadline=None)
@given(seq=st.integers(0, 2**32 - 1), token=st.integers(0, 2**64 - 1), u0=_values, u1=_values)
def test_a_command_crosses_the_wire_bit_for_bit(seq, token, u0, u1) -> None:
    layout, values = wire.parse(wire.pack(wire.COMMAND, token, seq=seq, duty_flexor=u0, duty_extensor=u1))
    assert layout is wire.COMMAND
    assert (values["seq"], values["token"], values["duty_flexor"], values["duty_extensor"]) == (seq, token, u0, u1)


def test_every_datagram_kind_has_one_fixed_size_and_a_header() -> None:
    for layout in wire.LAYOUTS.values():
        assert layout.size == layout.struct.size and layout.names[:5] == ("magic", "version", "kind", "flags", "token")
    assert wire.HELLO.size == 24 and wire.COMMAND.size == 40 and wire.MEASUREMENT.size == 16 + 8 + 17 * 8


@pytest.mark.parametrize("mutate, reason", [
    (lambda d: d[:-1], "truncated"), (lambda d: d + b"\0", "oversized"), (lambda d: b"XXXX" + d[4:], "bad_magic"),
    (lambda d: d[:4] + (wire.VERSION + 1).to_bytes(2, "little") + d[6:], "wrong_version"),
    (lambda d: d[:6] + bytes([99]) + d[7:], "unknown_kind"), (lambda d: d[:10], "truncated"),
])
def test_a_malformed_datagram_is_named_by_why(mutate, reason) -> None:
    valid = wire.pack(wire.COMMAND, 7, seq=1, duty_flexor=0.1, duty_extensor=0.2)
    with pytest.raises(wire.WireError) as caught:
        wire.parse(mutate(valid))
    assert caught.value.reason == reason


def test_the_scenario_name_is_cut_at_a_character_boundary() -> None:
    name = "é" * 20  # 40 bytes of UTF-8
    assert wire.decode_name(wire.encode_name(name)) == "é" * 16


@pytest.mark.parametrize("options, field", [({"host": "10.1.2.3"}, "bridge.host"), ({"host": "example.org"}, "bridge.host"),
                                            ({"port": 70000}, "bridge.port"), ({"deadline": 0.0}, "bridge.deadline"),
                                            ({"clock": "fast"}, "bridge.clock")])
def test_bridge_settings_name_the_field(options, field) -> None:
    with pytest.raises(FieldError) as caught:
        BridgeSettings(**options)
    assert caught.value.field == field


def test_a_remote_address_needs_the_explicit_flag() -> None:
    assert not BridgeSettings(host="0.0.0.0", allow_remote=True).loopback
    assert BridgeSettings(host="::1").loopback


def test_an_impossible_state_keeps_the_log_aside_and_tells_the_client(tmp_path, monkeypatch) -> None:
    from hurex_mj.plant.twin import KneeTwin, PhysicallyImpossibleState

    real_step = KneeTwin.step

    def breaks(self, valves, duration=None):
        if self.time >= 0.3:
            raise PhysicallyImpossibleState(f"contraction out of range at t = {self.time:.3f} s")
        return real_step(self, valves, duration)

    monkeypatch.setattr(KneeTwin, "step", breaks)
    with pytest.raises(PhysicallyImpossibleState) as caught:
        served("nominal_sine", "ff_pid", tmp_path, 2.0)
    partial = tmp_path / "nominal_sine" / "bridge.partial"
    assert "'nominal_sine'" in str(caught.value) and str(partial) in str(caught.value)
    assert not (tmp_path / "nominal_sine" / "bridge").exists(), "a broken run must not stand in a run's place"
    metrics = json.loads((partial / "metrics.json").read_text())
    assert metrics["bridge"]["ended"] == "impossible_state" and not list(partial.glob("*.png"))
    assert RunLog.load_npz(partial / "log.npz").time[-1] == pytest.approx(0.3)
