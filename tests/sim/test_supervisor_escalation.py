"""Issue 26 items 1 and 2: the supervisor's safe states after the fault that latched them.

A brace whose runaway cleared gives way to hold once the braced PMA follows the pressure
model again, and a knee past the soft limit brace drives it toward is braked (brace held on
drove a healthy knee onto its hard stop). A runaway of either PMA is escalated whatever was
latched before (a hold for the other PMA masked it).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from hurex_mj.core.units import EQ14_OFFSET_RAD, PERCENT_PER_M
from hurex_mj.experiments.fault_checks import fault_figures
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.escalation import RELEASES, SAFE_STATES, SWITCHES, next_state
from hurex_mj.sim.scenario import load_scenario
from hurex_mj.sim.supervisor import SafetySettings, Supervisor

NOMINAL = TwinParams()
TS = 0.01
AREA = NOMINAL.valve_area_max
TOL = SafetySettings().pressure_tolerance


def reading(knee: float = 0.0, pressures: tuple[float, float] = (1.5, 1.5)) -> SimpleNamespace:
    """A still knee whose load cells read eq 10 at the measured pressures (a sound device)."""
    c0 = NOMINAL.initial_contraction + NOMINAL.pulley_radius * (knee + EQ14_OFFSET_RAD)
    c1 = NOMINAL.initial_contraction + NOMINAL.pulley_radius * (EQ14_OFFSET_RAD - knee)
    forces = (float(kernel.force_n(c0 * PERCENT_PER_M, pressures[0])),
              float(kernel.force_n(c1 * PERCENT_PER_M, pressures[1])))
    return SimpleNamespace(knee=knee, knee_velocity=0.0, hip=0.0, cable_forces=forces, pressures_bar=pressures)


def feed(sup: Supervisor, readings, t0: float = 0.0) -> list:
    """Every tick's duties (the controller asks for closed valves); tick k at t0 + k TS."""
    return [sup.filter(t0 + k * TS, m, (0.0, 0.0), 0.0) for k, m in enumerate(readings)]


def causes(sup: Supervisor) -> list[str]:
    return [e.cause for e in sup.events]


def _within_limits(scenario, log) -> bool:
    s = scenario.safety
    return bool(s.knee_min - s.knee_margin <= log.knee.min() and log.knee.max() <= s.knee_max + s.knee_margin)


# ---- item 1: a fault that clears ----
@pytest.mark.parametrize("controller", ["pid", "ff_pid"])
def test_brace_gives_way_to_hold_once_the_braced_pma_follows_the_model_again(controller):
    scenario = load_scenario("sine_valve_stuck_open_inlet_clears")
    log = run_scenario(scenario, controller)
    events = [(e["cause"], e["reaction"]) for e in log.events]
    assert events[:2] == [("pressure_rise", "safe state hold, watching PMA 0 for a runaway"),
                          ("pressure_runaway", "escalated from hold to brace")]
    released = [e for e in log.events if e["reaction"].startswith("released from brace to hold")]
    end = scenario.faults[0].end
    assert len(released) == 1 and released[0]["time_s"] > end  # not before the valve works again
    # released while the knee was still inside the limits; braced on, it lay on the -86 deg stop
    assert _within_limits(scenario, log) and np.degrees(log.knee.min()) > -30.0
    after = log.time > released[0]["time_s"]
    assert np.all(log.duties[after] != 1.0)  # no PMA is filled by a safe state after the release
    states = [change.split(" at ")[0] for change in fault_figures(log, scenario)["escalations"]]
    assert states == ["brace", "hold"]  # the fault table's safe-state column shows the release


def test_a_knee_past_the_soft_limit_brace_drives_it_toward_is_braked():
    scenario = load_scenario("sine_valve_stuck_open_inlet_clears")
    scenario = dataclasses.replace(scenario, safety=dataclasses.replace(scenario.safety, brace_release=10.0))
    log = run_scenario(scenario, "ff_pid")  # brace never released: the soft limit must stop it
    limit = [e for e in log.events if e["cause"] == "knee_soft_limit"]
    assert limit and limit[0]["reaction"] == "switched from brace to brake"
    assert _within_limits(scenario, log)


def test_the_escalation_order_is_one_table():
    assert next_state(None, "vent") == "vent" and next_state("hold", "brake") == "brake"
    assert next_state("brace", "brake") == "brake" and next_state("vent", "brake") == "vent"
    assert all(next_state(s, "brace") == "brace" for s in SAFE_STATES)  # a confirmed runaway, from any state
    assert next_state("hold", "brace", auto=False) == "hold"  # a forced state is kept
    assert set(RELEASES) <= set(SAFE_STATES) and all(set(pair) <= set(SAFE_STATES) for pair in SWITCHES)


# ---- item 2: a runaway of either PMA, whatever was latched ----
def _jump(k: int, p: float) -> tuple[float, float]:
    return (p, 1.5) if k == 0 else (1.5, p)


def test_a_runaway_of_the_other_pma_is_escalated_from_a_hold_for_the_first():
    sup = Supervisor(SafetySettings(), NOMINAL, TS, (AREA, AREA))
    jump = 1.5 + TOL + 1e-3
    feed(sup, [reading()] * 5 + [reading(pressures=_jump(1, jump))] + [reading(pressures=_jump(1, jump))] * 30)
    assert causes(sup) == ["pressure_rise"] and sup.state == "hold"  # PMA 1 held, a false alarm: it stays
    readings = [reading(pressures=(jump + 0.025 * (k + 1), jump)) for k in range(30)]
    duties = feed(sup, readings, t0=0.36)
    runaway = [e for e in sup.events if e.cause == "pressure_runaway"]
    assert [dict(e.values)["pma"] for e in sup.events if e.cause == "pressure_rise"] == [1.0, 0.0]
    assert len(runaway) == 1 and dict(runaway[0].values)["pma"] == 0.0
    assert runaway[0].reaction == "escalated from hold to brace" and sup.state == "brace"
    # PMA 0 exhausted; its antagonist, itself suspected (it rose by itself), held rather than filled
    assert duties[-1] == (-1.0, 0.0)


def test_a_runaway_is_escalated_from_vent_too():
    sup = Supervisor(SafetySettings(), NOMINAL, TS, (AREA, AREA))
    feed(sup, [reading()] * 5 + [reading(pressures=(1.5, 1.5 - TOL - 1e-3))] * 25)
    assert causes(sup) == ["pressure_fall"] and sup.state == "vent"
    low = 1.5 - TOL - 1e-3
    feed(sup, [reading(pressures=(1.5 + 0.03 * (k + 1), low)) for k in range(30)], t0=0.3)
    assert "pressure_runaway" in causes(sup) and sup.state == "brace"
    assert [e.reaction for e in sup.events if e.cause == "pressure_runaway"] == ["escalated from vent to brace"]


@pytest.mark.parametrize("controller", ["pid", "ff_pid"])
def test_a_second_fault_on_the_other_pma_is_braced_not_masked_by_the_first_hold(controller):
    scenario = load_scenario("gait_walking_two_valve_faults")
    log = run_scenario(scenario, controller)
    first, second = sorted(f.start for f in scenario.faults)
    rises = [e for e in log.events if e["cause"] == "pressure_rise"]
    assert [e["values"]["pma"] for e in rises] == [1.0, 0.0] and first <= rises[0]["time_s"] < second
    runaway = [e for e in log.events if e["cause"] == "pressure_runaway"]
    assert runaway and runaway[0]["values"]["pma"] == 0.0 and runaway[0]["time_s"] >= second
    assert runaway[0]["reaction"] == "escalated from hold to brace"
    assert _within_limits(scenario, log) and log.pressures_bar.max() <= scenario.safety.pressure_ceiling
