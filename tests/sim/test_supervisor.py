"""The safety supervisor's own logic, fed synthetic measurement sequences (no simulation),
and its pressure model against an independent fine integration.

A "still" reading is self-consistent: the knee at rest, the load cells at eq 10's force
for the measured pressures and the knee's contractions (eq 14), so with the valves closed
every check is silent and the pressure model predicts no change. Each test then moves
one channel just beyond its threshold (it trips) or just inside it (it does not). A few
short closed loops at the end check the reactions on the twin (escalation on a real
stuck-open inlet, hold on a stuck-closed exhaust and on a forced false alarm, no event at
walking speed with big valves).
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from hurex_mj.core.units import EQ14_OFFSET_RAD, PA_PER_BAR, PERCENT_PER_M
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import cable_torque_limits
from hurex_mj.sim.build import build, make_supervisor
from hurex_mj.sim.runner import run
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.supervisor import DEVICE_TORQUE_NM, SafetySettings, Supervisor

NOMINAL = TwinParams()
TS = 0.01
AREA = NOMINAL.valve_area_max


def make(**settings) -> Supervisor:
    return Supervisor(SafetySettings(**settings), NOMINAL, TS, (AREA, AREA))


def eq10_forces(knee: float, pressures: tuple[float, float]) -> tuple[float, float]:
    """The load cells of a sound device: eq 10 at the measured pressures and eq 14's contractions."""
    c0 = NOMINAL.initial_contraction + NOMINAL.pulley_radius * (knee + EQ14_OFFSET_RAD)
    c1 = NOMINAL.initial_contraction + NOMINAL.pulley_radius * (EQ14_OFFSET_RAD - knee)
    return (float(kernel.force_n(c0 * PERCENT_PER_M, pressures[0])),
            float(kernel.force_n(c1 * PERCENT_PER_M, pressures[1])))


def reading(knee: float = 0.0, velocity: float = 0.0, pressures: tuple[float, float] = (1.5, 1.5),
            forces: tuple[float, float] | None = None, hip: float = 0.0) -> SimpleNamespace:
    forces = eq10_forces(knee, pressures) if forces is None else forces
    return SimpleNamespace(knee=knee, knee_velocity=velocity, hip=hip, cable_forces=forces, pressures_bar=pressures)


def feed(sup: Supervisor, readings, answer=(0.0, 0.0), latency: float = 0.0, t0: float = 0.0) -> list:
    """Every tick's duties; tick k at t0 + k TS."""
    return [sup.filter(t0 + k * TS, m, answer, latency) for k, m in enumerate(readings)]


def causes(sup: Supervisor) -> list[str]:
    return [e.cause for e in sup.events]


# ---- silence, pass-through ----
def test_a_still_consistent_device_raises_nothing_and_the_duties_pass():
    sup = make()
    duties = feed(sup, [reading()] * 200)
    assert sup.events == [] and sup.state is None and set(duties) == {(0.0, 0.0)}
    assert make().filter(0.0, reading(), (0.3, -0.2), 0.0) == (0.3, -0.2)


# ---- limits: just beyond trips, just inside does not ----
@pytest.mark.parametrize("inside", [True, False])
def test_soft_knee_limits(inside):
    s = SafetySettings()
    for limit, step in ((s.knee_max, 1e-6), (s.knee_min, -1e-6)):
        sup = make()
        feed(sup, [reading(knee=limit - step if inside else limit + step)])
        assert ("knee_soft_limit" in causes(sup)) is not inside
        if not inside:
            assert sup.state == "hold" and dict(sup.events[0].values)["limit_rad"] == limit


@pytest.mark.parametrize("inside", [True, False])
def test_velocity_limit(inside):
    limit = SafetySettings().velocity_limit
    for sign in (1.0, -1.0):
        sup = make()
        feed(sup, [reading(velocity=sign * limit * (1.0 - 1e-6 if inside else 1.0 + 1e-6))])
        assert ("knee_velocity_limit" in causes(sup)) is not inside


@pytest.mark.parametrize("inside", [True, False])
def test_cable_torque_limit(inside):
    limit = SafetySettings().torque_limit
    difference = limit / NOMINAL.pulley_radius * (1.0 - 1e-6 if inside else 1.0 + 1e-6)
    sup = make()
    feed(sup, [reading(forces=(300.0 + difference, 300.0))])
    assert ("cable_torque_limit" in causes(sup)) is not inside


@pytest.mark.parametrize("inside", [True, False])
def test_pressure_ceiling(inside):
    sup = make(pressure_ceiling=5.0)
    p0 = 5.0 - 1e-6 if inside else 5.0 + 1e-6
    feed(sup, [reading(pressures=(p0, 1.5))])
    assert ("pressure_ceiling" in causes(sup)) is not inside


def test_the_default_torque_limit_is_the_most_the_device_can_give():
    device = max(max(-low, high) for low, high in
                 (cable_torque_limits(NOMINAL, float(k)) for k in np.linspace(-NOMINAL.knee_limit, NOMINAL.knee_limit, 301)))
    assert SafetySettings().torque_limit == DEVICE_TORQUE_NM
    assert device <= DEVICE_TORQUE_NM <= 1.02 * device, device


# ---- plausibility ----
def test_nan_on_any_channel_trips_sensor_nan():
    for m in (reading(knee=math.nan), reading(velocity=math.inf), reading(forces=(math.nan, 300.0)),
              reading(pressures=(1.5, math.nan), forces=(300.0, 300.0))):
        sup = make()
        duties = feed(sup, [reading(), m])
        assert causes(sup) == ["sensor_nan"] and sup.state == "hold" and duties[-1] == (0.0, 0.0)


@pytest.mark.parametrize("inside", [True, False])
def test_encoder_jump(inside):
    tolerance = SafetySettings().jump_tolerance
    sup = make()
    feed(sup, [reading(), reading(knee=tolerance * (1.0 - 1e-4 if inside else 1.0 + 1e-4))])
    assert ("encoder_jump" in causes(sup)) is not inside


def test_frozen_encoder_trips_on_the_tick_the_leaky_sum_passes_its_tolerance():
    tolerance, velocity = SafetySettings().frozen_tolerance, 0.1  # rad/s shown while the encoder repeats 0
    # independent: the velocity channel's motion, leaky sum with factor 0.98 per tick
    total, expected_tick = 0.0, None
    for k in range(1, 200):
        total = total * 0.98 + velocity * TS
        if total > tolerance:
            expected_tick = k
            break
    sup = make()
    for k in range(200):
        sup.filter(k * TS, reading(velocity=velocity), (0.0, 0.0), 0.0)
        if sup.events:
            break
    assert "encoder_frozen" in causes(sup) and sup.events[0].time == pytest.approx(expected_tick * TS)


def test_an_encoder_drifting_from_its_velocity_channel_trips_mismatch_not_frozen():
    sup = make()
    feed(sup, [reading(knee=0.002 * k) for k in range(100)])  # 0.2 rad/s of motion the velocity channel never shows
    assert causes(sup)[0] == "encoder_velocity_mismatch" and "encoder_frozen" not in causes(sup)


@pytest.mark.parametrize("inside", [True, False])
def test_load_cell_against_eq10_needs_persistence(inside):
    s = SafetySettings()
    f0, f1 = eq10_forces(0.0, (1.5, 1.5))
    off = s.force_tolerance + (-0.5 if inside else 0.5)
    sup = make()
    feed(sup, [reading(forces=(f0 + off, f1))] * (s.persistence - 1) + [reading()] + [reading(forces=(f0 + off, f1))])
    assert sup.events == []  # never persistence ticks in a row
    feed(sup, [reading(forces=(f0, f1 - off))] * s.persistence, t0=1.0)
    assert ("force_mismatch" in causes(sup)) is not inside


def test_pressure_window_trips_just_beyond_its_tolerance_and_names_the_direction():
    tolerance = SafetySettings().pressure_tolerance
    for step, cause, state in ((tolerance + 1e-4, "pressure_rise", "hold"), (-(tolerance + 1e-4), "pressure_fall", "vent")):
        sup = make()
        feed(sup, [reading()] * 5 + [reading(pressures=(1.5 + step, 1.5))] * 30)
        assert causes(sup)[0] == cause and sup.state == state
        assert dict(sup.events[0].values)["pma"] == 0.0
    sup = make()
    feed(sup, [reading()] * 5 + [reading(pressures=(1.5 + tolerance - 1e-4, 1.5))] * 50)
    assert sup.events == [] and 0.99 < sup.pressure_peak_ratio < 1.0


def test_a_pma_that_does_not_vent_is_stuck_not_rising():
    sup = make()
    feed(sup, [reading()] * 30, answer=(-0.5, 0.0))  # exhaust asked, the pressure stays
    assert causes(sup) == ["pressure_stuck"] and sup.state == "hold"


def test_the_model_error_allowance_scales_with_the_predicted_change():
    """A valve filling at 80 % of the model's rate: tolerated by a 0.3 allowance, not by 0.1
    with no absolute tolerance to speak of (the residual is 20 % of the change)."""
    def run_with(error: float) -> list[str]:
        sup = make(pressure_model_error=error, pressure_tolerance=1e-6)
        p = 1.0
        for k in range(40):
            predicted = sup.model.predict(0, p, 0.0, 0.0, 0.5)
            sup.filter(k * TS, reading(pressures=(p, 1.5)), (0.5, 0.0), 0.0)
            p += 0.8 * (predicted - p)
        return causes(sup)
    assert run_with(0.3) == [] and run_with(0.1)[0] == "pressure_fall"


# ---- latch, reset, events ----
def test_latches_until_reset_and_reset_clears_everything():
    sup = make()
    feed(sup, [reading(knee=2.0)])
    assert sup.state == "hold"
    duties = feed(sup, [reading()] * 20, answer=(0.8, 0.8), t0=0.01)
    assert set(duties) == {(0.0, 0.0)} and sup.tripped
    sup.reset()
    assert sup.state is None and sup.events == [] and not sup.tripped and sup.clamped_ticks == 0
    assert sup.pressure_peak_ratio == 0.0
    # no history: a first reading far from the last one before the reset is no jump
    assert sup.filter(0.0, reading(knee=0.5), (0.8, 0.8), 0.0) == (0.8, 0.8) and sup.events == []
    feed(sup, [reading(knee=2.0)], t0=0.01)  # the same cause again is a new event after a reset
    assert causes(sup)[0] == "knee_soft_limit"


def test_one_event_per_cause_and_the_event_carries_time_cause_values_reaction():
    sup = make()
    feed(sup, [reading()] + [reading(knee=2.0)] * 10)
    feed(sup, [reading(knee=2.0, velocity=10.0)] * 5, t0=0.5)
    seen = causes(sup)
    assert len(seen) == len(set(seen)) and seen[:2] == ["knee_soft_limit", "encoder_jump"]
    first = sup.events[0].as_dict()
    assert first["time_s"] == pytest.approx(TS) and first["cause"] == "knee_soft_limit"
    assert first["values"] == {"knee_rad": 2.0, "limit_rad": SafetySettings().knee_max}
    assert first["reaction"] == "safe state brake"  # a still knee: brake holds at once
    speed = sup.events[seen.index("knee_velocity_limit")]
    # held, a knee that then moves faster than allowed is braked again
    assert speed.reaction == "switched from hold to brake" and speed.time == pytest.approx(0.5)
    assert sup.state == "brake"


def test_the_ceiling_still_vents_while_latched():
    sup = make(pressure_ceiling=5.0)
    feed(sup, [reading(knee=2.0)])  # latched in hold
    duties = feed(sup, [reading(knee=2.0, pressures=(5.0, 1.5)), reading(knee=2.0, pressures=(1.5, 5.2))], t0=0.01)
    assert duties == [(-1.0, 0.0), (0.0, -1.0)]


def test_both_pmas_are_never_exhausted_at_once_when_both_are_low():
    floor = SafetySettings().exhaust_floor
    sup = make()
    low = (floor / 2, floor / 3)
    assert sup.filter(0.0, reading(pressures=low), (-0.5, -0.5), 0.0) == (-0.5, 0.0)  # the lower one closed
    assert sup.clamped_ticks == 1 and sup.events == []
    assert make().filter(0.0, reading(pressures=(floor, floor)), (-0.5, -0.5), 0.0) == (-0.5, -0.5)
    vent = make(safe_state="vent")
    feed(vent, [reading(knee=2.0, pressures=low)])
    assert vent.filter(0.01, reading(knee=2.0, pressures=low), (0.0, 0.0), 0.0) == (-0.1, -0.1)  # vent may


# ---- watchdog ----
@pytest.mark.parametrize("answer, latency, cause", [
    (RuntimeError("boom"), 0.0, "controller_exception"),
    (None, 0.0, "controller_missed_tick"),
    ((0.1, 0.1), 0.0100001, "controller_late_tick"),
    ((math.nan, 0.1), 0.0, "controller_nonfinite"),
    ("not duties", 0.0, "controller_nonfinite"),
    ((0.1,), 0.0, "controller_nonfinite"),
])
def test_watchdog(answer, latency, cause):
    sup = make()
    duties = sup.filter(0.0, reading(), answer, latency)
    assert causes(sup) == [cause] and sup.state == "hold" and duties == (0.0, 0.0)
    if cause == "controller_exception":
        assert "RuntimeError: boom" in sup.events[0].reaction


def test_an_answer_exactly_at_the_latency_limit_is_in_time():
    sup = make()
    assert sup.filter(0.0, reading(), (0.1, 0.1), SafetySettings().latency_limit) == (0.1, 0.1) and sup.events == []


# ---- escalation ----
def _rise_then(after: float, ticks: int = 40, **settings) -> Supervisor:
    """PMA 0 jumps beyond the window's tolerance (a pressure_rise trip), then rises by `after` bar per tick."""
    sup = make(**settings)
    p = 1.5 + SafetySettings().pressure_tolerance + 1e-3
    feed(sup, [reading()] * 5 + [reading(pressures=(p, 1.5))])
    readings = [reading(pressures=(p + after * (k + 1), 1.5)) for k in range(ticks)]
    sup.trace = feed(sup, readings, t0=0.06)
    return sup


def test_a_held_suspect_that_keeps_filling_escalates_to_brace():
    sup = _rise_then(0.025)
    assert causes(sup)[:2] == ["pressure_rise", "pressure_runaway"]
    rise, runaway = sup.events[0], sup.events[1]
    assert rise.reaction.startswith("safe state hold") and runaway.reaction == "escalated from hold to brace"
    # counted from the tick after the trip (0.05 s): 0.05 bar after two ticks, 0.075 > 0.06 after three
    assert runaway.time == pytest.approx(0.06 + 2 * TS) and dict(runaway.values)["pma"] == 0.0
    assert sup.state == "brace" and sup.trace[-1] == (-1.0, 1.0)  # exhaust the runaway, fill its antagonist
    assert set(sup.trace[:2]) == {(0.0, 0.0)}  # held until confirmed


def test_a_false_alarm_stays_held():
    sup = _rise_then(0.0, ticks=300)
    assert causes(sup) == ["pressure_rise"] and sup.state == "hold" and set(sup.trace) == {(0.0, 0.0)}


def test_a_forced_safe_state_logs_the_escalation_but_keeps_its_state():
    sup = _rise_then(0.025, safe_state="hold")
    assert causes(sup)[:2] == ["pressure_rise", "pressure_runaway"] and sup.events[1].reaction == "kept hold (forced)"
    assert sup.state == "hold"


def test_force_trips_at_its_time_and_survives_reset():
    sup = make()
    sup.force(0.05, "pressure_rise", pma=1)
    sup.reset()
    feed(sup, [reading()] * 10)
    assert causes(sup) == ["pressure_rise"] and sup.events[0].time == pytest.approx(0.05)
    assert "forced" in sup.events[0].reaction and "PMA 1" in sup.events[0].reaction
    with pytest.raises(ValueError, match="not one of"):
        sup.force(1.0, "meteor")


# ---- the pressure model ----
def fine(k: int, p_bar: float, knee: float, velocity: float, duty: float, area: float, steps: int = 2000) -> float:
    """Eqs 7-9 and 14 integrated in `steps` explicit steps over the tick (the reference)."""
    air = NOMINAL.pneumatics()
    inlet, exhaust = max(duty, 0.0) * area, max(-duty, 0.0) * area
    sign = 1.0 if k == 0 else -1.0
    p = p_bar * PA_PER_BAR + air.atmosphere_pa
    dt = TS / steps
    for j in range(steps):
        x = NOMINAL.initial_contraction + NOMINAL.pulley_radius * (sign * (knee + velocity * dt * (j + 0.5)) + EQ14_OFFSET_RAD)
        flow = (kernel.mass_flow(inlet, air.supply_pa, p, air.discharge, air.critical_ratio, air.gamma, air.choked,
                                 air.unchoked) if inlet else 0.0)
        flow -= (kernel.mass_flow(exhaust, p, air.atmosphere_pa, air.discharge, air.critical_ratio, air.gamma,
                                  air.choked, air.unchoked) if exhaust else 0.0)
        p += dt * kernel.pressure_rate(p, kernel.volume_m3(x), kernel.volume_slope_m2(x) * NOMINAL.pulley_radius * sign
                                       * velocity, flow, air.gamma, air.gas_constant, air.temperature)
    return (p - air.atmosphere_pa) / PA_PER_BAR


@pytest.mark.parametrize("area, absolute, allowed", [(AREA, 1e-3, 0.005), (15 * AREA, 3e-3, 0.05)])
def test_the_pressure_model_matches_a_fine_integration(area, absolute, allowed):
    """Within `absolute` bar plus `allowed` of the change over the operating range: the
    nominal valve and one 15 times bigger (the valve-sizing study's walking-speed answer)."""
    sup = Supervisor(SafetySettings(), NOMINAL, TS, (area, area))
    rng = np.random.default_rng(3)
    for _ in range(150):
        k, p, knee = int(rng.integers(2)), rng.uniform(0.0, 5.5), rng.uniform(-0.9, 1.3)
        velocity, duty = rng.uniform(-3.0, 3.0), rng.choice([rng.uniform(-1.0, 1.0), 0.0, 1.0, -1.0])
        reference = fine(k, p, knee, velocity, duty, area)
        predicted = sup.model.predict(k, p, knee, velocity, duty)
        assert abs(predicted - reference) <= absolute + allowed * abs(reference - p), (k, p, knee, velocity, duty)


def test_the_supervisor_uses_the_controllers_model_of_the_valves():
    scenario = load_scenario("nominal_sine")
    bigger = dataclasses.replace(scenario, nominal=dataclasses.replace(scenario.nominal, valve_area_max=1e-5))
    assert make_supervisor(bigger, TS).model.valve_areas == (1e-5, 1e-5)
    assert make_supervisor(scenario, TS).model.valve_areas == (scenario.nominal.valve_area_max,) * 2


# ---- on the twin (short closed loops) ----
def _run(name: str, controller: str = "ff_pid", force=None, **safety):
    scenario = load_scenario(name)
    if safety:
        scenario = dataclasses.replace(scenario, safety=dataclasses.replace(scenario.safety, **safety))
    setup = build(scenario, controller)
    if force is not None:
        setup.supervisor.force(*force)
    log = run(setup.twin, setup.controller, setup.reference, setup.duration, initial_mean_force=setup.initial_mean_force,
              supervisor=setup.supervisor, faults=setup.faults)
    return scenario, log


def test_a_stuck_open_inlet_is_held_then_braced_and_stays_inside_the_limits():
    scenario, log = _run("sine_valve_stuck_open_inlet")
    causes_seen = [e["cause"] for e in log.events]
    assert causes_seen[:2] == ["pressure_rise", "pressure_runaway"]
    assert log.events[1]["time_s"] - log.events[0]["time_s"] <= 3 * TS + 1e-9  # confirmed within 3 ticks
    s = scenario.safety
    assert s.knee_min - s.knee_margin <= log.knee.min() and log.knee.max() <= s.knee_max + s.knee_margin
    assert log.pressures_bar.max() <= s.pressure_ceiling + 0.01


def test_a_stuck_closed_exhaust_is_held_not_braced():
    _, log = _run("sine_valve_stuck_closed_exhaust")
    assert "pressure_runaway" not in [e["cause"] for e in log.events] and log.events[0]["reaction"].startswith("safe state hold")
    after = log.time >= log.events[0]["time_s"]
    assert np.ptp(np.degrees(log.knee[after])) < 2.0  # held where it was (brace swung it by 60 deg)


def test_a_false_alarm_on_a_healthy_knee_is_harmless():
    _, log = _run("nominal_sine", force=(12.0, "pressure_rise", 1))
    assert [e["cause"] for e in log.events] == ["pressure_rise"]
    after = log.time >= 12.0
    assert np.ptp(np.degrees(log.knee[after])) < 1.0 and log.pressures_bar[after].max() < 2.0


def test_walking_speed_with_big_valves_raises_no_event():
    """The valve-sizing study's 1.1 s stride at its 30.7 mm^2 answer, with its 450 deg/s speed limit."""
    scenario = load_scenario("gait_walking")
    scenario = dataclasses.replace(scenario, nominal=dataclasses.replace(scenario.nominal, valve_area_max=3.07e-5),
                                   plant=dataclasses.replace(scenario.plant, valve_area_max=3.07e-5),
                                   safety=dataclasses.replace(scenario.safety, velocity_limit=math.radians(450.0)))
    setup = build(scenario, "ff_pid", duration=5.5)
    log = run(setup.twin, setup.controller, setup.reference, setup.duration, initial_mean_force=setup.initial_mean_force,
              supervisor=setup.supervisor)
    torque = np.abs(log.cable_forces[:, 0] - log.cable_forces[:, 1]) * NOMINAL.pulley_radius
    assert log.events == () and torque.max() > 25.0  # above the old 25 N m limit


def test_noisy_load_cells_in_range_do_not_trip_a_healthy_plant():
    """Issue 26 item 3: `[sensors] cable_force_noise_n = 40` (allowed up to 100) tripped
    force_mismatch at 0.07 s on a fault-free sine; the check now widens with the stated noise,
    as the pressure checks do, and still catches a load cell off by far more."""
    from hurex_mj.sim.build import run_scenario
    from hurex_mj.sim.scenario import parse

    base = {"reference": {"kind": "sine", "amplitude_deg": 10.0, "period_s": 2.0, "cycles": 2.0},
            "sensors": {"cable_force_noise_n": 40.0}}
    log = run_scenario(parse(base, name="noisy_load_cells"), "ff_pid")
    assert [e["cause"] for e in log.events] == []
    offset = {**base, "faults": [{"kind": "load_cell_offset", "pma": "flexor", "offset_n": 600.0, "start_s": 1.0}]}
    log = run_scenario(parse(offset, name="noisy_load_cell_offset"), "ff_pid")
    assert [e["cause"] for e in log.events][:1] == ["force_mismatch"]


@pytest.mark.parametrize("answer, usable", [((8.99e307, 8.99e307), True), ((-1.7e308, -1.7e308), True),
                                            ((math.inf, 0.0), False), ((0.0, math.nan), False)])
def test_the_watchdog_takes_huge_finite_duties_and_refuses_non_finite_ones(answer, usable):
    """Hypothesis found an action of 8.99e307 twice taken as non-finite (their sum overflows):
    huge finite duties are the valves' to clip, not a watchdog trip."""
    from hurex_mj.sim.watchdog import checked_answer

    trips = []
    result = checked_answer(0.0, answer, 0.0, 0.005, lambda *args, **kwargs: trips.append(args[1]))
    assert (result == answer, trips) == (True, []) if usable else (result is None and trips == ["controller_nonfinite"])
