"""The soak benchmark's smoke test (60 simulated s) and its parts: the plan, the air balance, the re-engagement blend.

The hour itself is ``hurex-mj soak`` (a benchmark, figures in docs/faults.md, "Soak"); this checks the
same three properties on a minute: eq 8's balance within 0.5 %, no growth of memory, and
an event for every injected detectable fault and none outside a fault window.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import hurex_mj
from hurex_mj.bench.soak import AirBalance, blended, run_soak
from hurex_mj.bench.soak_plan import GLITCHES, SoakSettings, make_plan
from hurex_mj.core.fields import InputError
from hurex_mj.plant.faults import FAULT_CLASSES
from hurex_mj.tasks.references import ReferenceSample

GAMMA, RT = 1.4, 287.0 * 293.15
#: Eq 9, V(x) = a0 x^3 + a1 x^2 + a2 x + a3 (m^3, x in m), as tests/physics_checks/test_twin_physics.py writes it.
EQ9 = (0.0635, 0.035, 0.0059, 0.000377)


@pytest.mark.parametrize("trace", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_a_minute_of_soak_keeps_the_balance_the_memory_and_every_event(trace):
    """About 2 s without tracemalloc (the RSS only), about 8 s with it (slow: its tracing)."""
    result = run_soak(SoakSettings(duration=60.0, seed=0, trace_python=trace))
    print("\n" + "\n".join(result.lines()))
    assert result.simulated_s == pytest.approx(60.0)
    assert [t for t, *_ in result.balance] == pytest.approx([15.0, 30.0, 45.0, 60.0])
    assert result.worst_balance < 0.005  # eq 8's law, within 0.5 % of the air drawn
    (_, rss0, heap0), _, (_, rss1, heap1) = result.memory
    assert rss1 - rss0 < 16 * 2**20
    if trace:
        assert heap0 > 0 and heap1 - heap0 < 2**20  # the Python heap (tracemalloc): under 1 MiB more
    assert result.faults and all(f.events for f in result.faults if f.detectable) and not result.missed
    assert result.outside == ()
    for f in result.faults:  # each event inside its fault's window
        assert all(f.start <= e["time_s"] < f.end + 0.011 for e in f.events)


def test_the_plan_is_seeded_never_overlaps_and_uses_every_kind():
    a, b = make_plan(SoakSettings(seed=3)), make_plan(SoakSettings(seed=3))
    assert a == b and a != make_plan(SoakSettings(seed=4))
    starts = [f.start for f in a.faults]
    assert starts == sorted(starts) and all(f.end < g.start for f, g in zip(a.faults, a.faults[1:]))
    assert {f.kind for f in a.faults} == set(FAULT_CLASSES)  # an hour draws every kind
    for f in a.faults:
        low, high = GLITCHES.get(f.kind, (2.0, 5.0))
        assert low <= f.end - f.start <= high
    assert a.faults[-1].end + 1.0 <= 3600.0 and len(a.loads) > 100


def test_the_air_balance_is_the_physics_tests_law_on_an_open_loop():
    """AirBalance against the same law computed here from the twin's pressures and eq 9/14."""
    twin = hurex_mj.KneeTwin()
    twin.reset(knee=0.0, pressures_bar=(1.0, 1.2))
    balance = AirBalance(twin)
    p, v = _ticks(twin, balance, [(0.7, -0.5)] * 40 + [(-0.6, 0.9)] * 40)
    p_dv = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v, axis=0), axis=0)
    m_in, m_out = twin.air_used_per_pma, twin.air_exhausted_per_pma
    expected = (m_in - m_out - (p[-1] * v[-1] - p[0] * v[0] + (GAMMA - 1.0) * p_dv) / (GAMMA * RT)) / m_in
    assert np.allclose(balance.relative_residuals(), expected, rtol=1e-6, atol=1e-12)
    assert np.all(np.abs(expected) < 0.005)


def _volumes(twin) -> list[float]:
    """Eq 9 (the paper's cubic, coefficients as the physics tests write them) at eq 14's contractions."""
    return [EQ9[0] * x**3 + EQ9[1] * x**2 + EQ9[2] * x + EQ9[3]
            for x in (0.015 + 0.02 * (twin.knee + math.pi / 4), 0.015 + 0.02 * (math.pi / 4 - twin.knee))]


def _ticks(twin, balance: AirBalance, duties_per_tick) -> tuple[np.ndarray, np.ndarray]:
    """Step `twin` 10 ms per duty pair in 1 ms steps, feeding `balance`; the pressures (Pa)
    and the volumes (m^3) before and after every step."""
    p_log, v_log = [twin.pressures_pa.copy()], [_volumes(twin)]
    with twin.callbacks():
        for duties in duties_per_tick:
            balance.before_tick()
            for _ in range(10):
                twin.step(duties, twin.params.timestep)
                balance.after_step()
                p_log.append(twin.pressures_pa.copy())
                v_log.append(_volumes(twin))
    return np.array(p_log), np.array(v_log)


def test_the_blend_starts_at_the_held_knee_and_ends_on_the_reference():
    ref = ReferenceSample(angle=1.0, velocity=0.5, acceleration=-0.2, jerk=0.1, hip_angle=0.0, hip_velocity=0.0,
                          hip_acceleration=0.0, hip_jerk=0.0)
    start, end = blended(ref, 0.0, 3.0, 0.2), blended(ref, 1.0, 3.0, 0.2)
    assert (start.angle, start.velocity) == pytest.approx((0.2, 0.0), abs=1e-12)
    assert (end.angle, end.velocity, end.acceleration) == pytest.approx((1.0, 0.5, -0.2), abs=1e-12)
    assert start.acceleration == pytest.approx(0.0, abs=1e-12)
    # velocity and acceleration are the time derivatives of the blend (a constant reference: the blend's own)
    still = dataclasses.replace(ref, velocity=0.0, acceleration=0.0, jerk=0.0)
    h = 1e-5  # s
    for s in (0.2, 0.5, 0.9):
        at = [blended(still, s + k * h / 3.0, 3.0, 0.2) for k in (-1, 0, 1)]
        assert at[1].velocity == pytest.approx((at[2].angle - at[0].angle) / (2 * h), rel=1e-5, abs=1e-8)
        assert at[1].acceleration == pytest.approx((at[2].velocity - at[0].velocity) / (2 * h), rel=1e-5, abs=1e-8)
        assert at[1].jerk == pytest.approx((at[2].acceleration - at[0].acceleration) / (2 * h), rel=1e-5, abs=1e-8)


def test_bad_soak_settings_name_the_field():
    with pytest.raises(InputError, match="soak.duration"):
        SoakSettings(duration=0.0)
    with pytest.raises(InputError, match="soak.seed"):
        SoakSettings(seed=-1)


def test_the_command_prints_the_figures_and_writes_json_without_nan(tmp_path, capsys):
    from hurex_mj.cli.app import run_command
    from hurex_mj.core.files import json_safe as _json_safe

    out = tmp_path / "soak.json"
    assert run_command(["soak", "--duration", "15", "--no-tracemalloc", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "air balance at" in printed and "faults: 1 injected" in printed
    figures = json.loads(out.read_text())  # strict JSON: NaN would not load back as a number
    assert figures["faults"][0]["kind"] == "supply_loss" and figures["faults"][0]["asked"] is None
    assert _json_safe({"a": [math.nan, (1.0, math.inf)], "b": {"c": -math.inf}}) == {"a": [None, [1.0, None]],
                                                                                    "b": {"c": None}}
    with pytest.raises(SystemExit) as exit_info:
        run_command(["soak", "--duration", "0"])
    assert exit_info.value.code == 2 and "--duration" in capsys.readouterr().err


def test_a_pma_that_has_drawn_no_air_has_a_finite_balance():
    """Issue 24: the shortest soaks failed with ZeroDivisionError (a PMA that had drawn no air
    yet). The residual is a fraction of the air moved through the valve either way, or of the
    declared floor while less has moved (the law computed here as in the open-loop test)."""
    from hurex_mj.bench.soak import BALANCE_FLOOR_KG

    twin = hurex_mj.KneeTwin()
    twin.reset(knee=0.0, pressures_bar=(1.0, 1.2))
    balance = AirBalance(twin)
    p, v = _ticks(twin, balance, [(0.0, -0.6)] * 30)  # the flexor's valve stays shut, the extensor only exhausts
    m_in, m_out = twin.air_used_per_pma, twin.air_exhausted_per_pma
    assert m_in[0] == 0.0 and m_out[0] == 0.0 and m_in[1] == 0.0 and m_out[1] > BALANCE_FLOOR_KG
    p_dv = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v, axis=0), axis=0)
    residual = m_in - m_out - (p[-1] * v[-1] - p[0] * v[0] + (GAMMA - 1.0) * p_dv) / (GAMMA * RT)
    expected = residual / np.maximum(np.maximum(m_in, m_out), BALANCE_FLOOR_KG)
    found = balance.relative_residuals()
    assert np.all(np.isfinite(found)) and np.allclose(found, expected, rtol=1e-6, atol=1e-12)
    assert found[0] == pytest.approx(residual[0] / BALANCE_FLOOR_KG)  # nothing moved: against the floor
    assert abs(found[1]) < 0.005  # an exhaust-only PMA: against the air it exhausted, within 0.5 %


@pytest.mark.parametrize("duration", [1.0, 2.0])
def test_the_shortest_soaks_run_and_keep_the_balance(duration):
    result = run_soak(SoakSettings(duration=duration, seed=0, trace_python=False))
    assert result.simulated_s == pytest.approx(duration)
    assert len(result.balance) == 4 and result.worst_balance < 0.005
    assert "air balance at" in "\n".join(result.lines())
