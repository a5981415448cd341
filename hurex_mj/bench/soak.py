"""The soak benchmark: an hour of supervised gait with random faults and disturbances; air balance, memory, events.

``hurex-mj soak`` (a benchmark, not a test of the default suite) runs one twin without a
reset for ``duration`` s (default one hour) of the 16 s gait with a patient
(``gait_patient``), FF+PID, the native backend and the safety supervisor, with the faults
and disturbances of :mod:`hurex_mj.bench.soak_plan`. Each fault is armed at its start and
cleared at its end; at the first tick after it clears, the supervisor and the controller
are reset (the operator's reset) and the gait resumes through a blend (``reengage`` s,
minimum jerk) from the knee angle where the safe state left it (at least ``resume_inside``
inside the soft limits) to the gait reference:
resumed at once, with the knee held tens of degrees off the reference, FF+PID's step
response overshoots (docs/limitations.md) and drove the knee to its 86 deg stop.
It prints three figures:

| figure | what | target |
|---|---|---|
| air balance | per PMA, eq 8's law as ``tests/physics_checks/test_twin_physics.py::test_eq8_energy_balance`` checks it, ``gamma R T (m_in - m_out) = sum of d(P V) + (gamma - 1) * integral of P dV`` (trapezoid at every 1 ms step), the residual divided by ``gamma R T`` (kg of air) as a fraction of the air moved through the PMA's valve (the larger of the air drawn and the air exhausted; of :data:`BALANCE_FLOOR_KG` while both are less: a PMA that has moved no air yet has its absolute residual against that floor), at a quarter, half, three quarters and the end | within 0.5 %, not growing |
| memory | resident set (``/proc/self/statm``) and Python heap (``tracemalloc``, traced from the start; ``trace_python = False`` skips it, about 5x faster) at 5 %, 50 % and 100 % of the run | no growth |
| events | every detectable injected fault has an event inside its window; no event outside a window | none missed, none outside |

Why sums of d(P V) per step: a cable-slack fault changes the PMA's contraction at once by
the slack, with no flow and no work term in eq 8 (the model applies it as a step in
length), so the volume before each step is taken with the slack in place at that step.
Air balance and memory are read without a reset of the twin, so nothing accumulated is lost.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as wallclock
import tracemalloc
from dataclasses import dataclass
from typing import Any, Callable

from hurex_mj.bench.soak_plan import Plan, SoakSettings, make_plan
from hurex_mj.core.fields import InputError
from hurex_mj.core.units import EQ14_OFFSET_RAD, PA_PER_BAR
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.plant.faults import FaultSchedule, ValveStuckClosed, describe
from hurex_mj.plant.layout import U_CABLE_SLACK
from hurex_mj.sim.build import build
from hurex_mj.sim.runner import ClosedLoop
from hurex_mj.sim.scenario import Scenario, load_scenario

#: Fractions of the run at which the air balance and the memory are read.
BALANCE_AT = (0.25, 0.5, 0.75, 1.0)
MEMORY_AT = (0.05, 0.5, 1.0)
#: The least air a PMA's balance residual is a fraction of, kg: a PMA that has moved less
#: through its valve (nothing yet, early in a short soak) is measured against this instead
#: (chosen: 1 mg, far below what one fill of a PMA draws).
BALANCE_FLOOR_KG = 1e-6


@dataclass(frozen=True)
class FaultRecord:
    """One injected fault and the events the supervisor logged in its window."""

    description: str
    kind: str
    start: float
    end: float
    detectable: bool
    events: tuple[dict, ...]
    asked: float = math.nan  # stuck-closed valves: the opening sent to that valve while stuck, duty x s

    @property
    def detection_s(self) -> float:
        """Time from the fault to its first event, s (NaN: none)."""
        return self.events[0]["time_s"] - self.start if self.events else math.nan


@dataclass(frozen=True)
class SoakResult:
    """What a soak measured (module doc)."""

    settings: SoakSettings
    scenario: str
    controller: str
    simulated_s: float
    wall_s: float
    balance: tuple[tuple[float, float, float], ...]  # (time s, flexor, extensor) residual / air moved
    memory: tuple[tuple[float, int, int], ...]  # (time s, RSS bytes, tracemalloc bytes)
    faults: tuple[FaultRecord, ...]
    outside: tuple[dict, ...]  # events outside every fault window
    loads: int

    @property
    def missed(self) -> tuple[FaultRecord, ...]:
        return tuple(f for f in self.faults if f.detectable and not f.events)

    @property
    def worst_balance(self) -> float:
        return max(max(abs(a), abs(b)) for _, a, b in self.balance)

    def lines(self) -> list[str]:
        """The figures, as printed by ``hurex-mj soak``."""
        detectable = [f for f in self.faults if f.detectable]
        times = sorted(f.detection_s for f in detectable if f.events)
        out = [f"soak: {self.scenario}, {self.controller}, {self.simulated_s:.0f} s simulated in {self.wall_s:.1f} s "
               f"({self.simulated_s / self.wall_s:.0f}x real time), seed {self.settings.seed}, "
               f"{len(self.faults)} faults, {self.loads} disturbance loads"]
        for t, a, b in self.balance:
            out.append(f"air balance at {t:7.1f} s: residual / air moved (at least {1e6 * BALANCE_FLOOR_KG:g} mg) "
                       f"{100 * a:+.4f} % (flexor), "
                       f"{100 * b:+.4f} % (extensor)")
        for t, rss, heap in self.memory:
            traced = f"{heap / 2**20:.3f} MiB" if self.settings.trace_python else "not traced"
            out.append(f"memory at {t:7.1f} s: RSS {rss / 2**20:.1f} MiB, Python heap (tracemalloc) {traced}")
        out.append(f"faults: {len(self.faults)} injected, {len(detectable)} detectable, "
                   f"{len(detectable) - len(self.missed)} with an event, {len(self.missed)} missed; "
                   f"{sum(bool(f.events) for f in self.faults if not f.detectable)} undetectable ones seen; "
                   f"{len(self.outside)} events outside a fault window")
        if times:
            out.append(f"detection: median {1000 * times[len(times) // 2]:.0f} ms, worst {1000 * times[-1]:.0f} ms")
        out.extend(f"missed: {f.description}" + ("" if math.isnan(f.asked) else
                                                 f" (the valve was asked to open {f.asked:.3f} duty x s)")
                   for f in self.missed)
        met = self.worst_balance <= 0.005 and not self.missed and not self.outside
        out.append(f"targets (balance within 0.5 %, no missed event, none outside a fault window): "
                   f"{'met' if met else 'NOT met'}; memory: compare the lines above")
        out.extend(f"outside: {e['cause']} at {e['time_s']:.2f} s ({e['reaction']})" for e in self.outside)
        return out


class AirBalance:
    """Eq 8's balance per PMA, accumulated at every physics step (module doc)."""

    def __init__(self, twin: Any) -> None:
        p = twin.params
        self.twin, self._rt = twin, p.gas_constant * p.temperature
        self._gamma = p.gamma
        self._eq14 = (p.initial_contraction, p.pulley_radius)
        self._knee, self._pressure = twin.indices.knee_qpos, tuple(twin.indices.pma_pressure)
        self.d_pv, self.p_dv = [0.0, 0.0], [0.0, 0.0]
        self._before = self._state()

    def _state(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(P Pa abs, V m^3) of both PMAs, the volume with the cable slack now in place."""
        d = self.twin.data
        knee, user, act = float(d.qpos[self._knee]), d.userdata, d.act
        initial, radius = self._eq14
        out = []
        for k, sign in ((0, 1.0), (1, -1.0)):
            contraction = initial + radius * (sign * knee + EQ14_OFFSET_RAD) + float(user[U_CABLE_SLACK[k]])
            out.append((float(act[self._pressure[k]]), kernel.volume_m3(contraction)))
        return out[0], out[1]

    def before_tick(self) -> None:
        """After the plant faults of a tick are written: the volumes the coming steps start from."""
        self._before = self._state()

    def after_step(self) -> None:
        after = self._state()
        for k in (0, 1):
            (p0, v0), (p1, v1) = self._before[k], after[k]
            self.d_pv[k] += p1 * v1 - p0 * v0
            self.p_dv[k] += 0.5 * (p0 + p1) * (v1 - v0)
        self._before = after

    def relative_residuals(self) -> tuple[float, float]:
        """Per PMA: (m_in - m_out - (sum d(PV) + (gamma - 1) int P dV) / (gamma R T)) / max(m_in,
        m_out, :data:`BALANCE_FLOOR_KG`): the residual as a fraction of the air moved through the
        valve (the integration's error grows with it, whichever way the air went: a PMA that only
        exhausts has drawn nothing), or of the floor while less has moved."""
        twin, g = self.twin, self._gamma
        m_in, m_out = twin.air_used_per_pma, twin.air_exhausted_per_pma
        return tuple((float(m_in[k] - m_out[k]) - (self.d_pv[k] + (g - 1.0) * self.p_dv[k]) / (g * self._rt))
                     / max(float(m_in[k]), float(m_out[k]), BALANCE_FLOOR_KG) for k in (0, 1))


def blended(ref: Any, s: float, length: float, held: float) -> Any:
    """`ref` blended from the constant angle `held` rad: held + w(s) (ref - held), w the
    minimum-jerk step 10 s^3 - 15 s^4 + 6 s^5 of s in [0, 1] over `length` s (its first two
    derivatives vanish at both ends, so the angle, velocity and acceleration are continuous)."""
    w = s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)
    w1 = 30.0 * s * s * (1.0 - s) ** 2 / length
    w2 = 60.0 * s * (1.0 - 3.0 * s + 2.0 * s * s) / length ** 2
    w3 = 60.0 * (1.0 - 6.0 * s + 6.0 * s * s) / length ** 3
    e = ref.angle - held
    return dataclasses.replace(
        ref, angle=held + w * e, velocity=w1 * e + w * ref.velocity,
        acceleration=w2 * e + 2.0 * w1 * ref.velocity + w * ref.acceleration,
        jerk=w3 * e + 3.0 * w2 * ref.velocity + 3.0 * w1 * ref.acceleration + w * ref.jerk)


def rss_bytes() -> int:
    """Resident set size of this process, bytes (Linux /proc; else the peak from getrusage)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        import resource  # noqa: PLC0415 - the fallback off Linux
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def soak_scenario(name: str, settings: SoakSettings, plan: Plan) -> Scenario:
    """`name` lasting the soak, with the plan's loads beside its own (its faults are the plan's)."""
    base = load_scenario(name)
    options = dict(base.reference_options)
    stride = options.get("stride_period_s", options.get("period_s"))
    if stride:
        options["cycles"] = min(1000.0, math.ceil(settings.duration / stride) + 1.0)
    return dataclasses.replace(base, reference_options=options, faults=(),
                               disturbances=tuple(base.disturbances) + plan.loads)


def run_soak(settings: SoakSettings = SoakSettings(), scenario: str = "gait_patient", controller: str = "ff_pid",
             progress: Callable[[float], None] | None = None) -> SoakResult:
    """Run the soak of `settings` (module doc) and return its figures."""
    plan = make_plan(settings)
    loop = _Soak(soak_scenario(scenario, settings, plan), controller, settings, plan)
    tracing = settings.trace_python and not tracemalloc.is_tracing()
    if tracing:
        tracemalloc.start()
    try:
        tic = wallclock.perf_counter()
        loop.run(progress)
        wall = wallclock.perf_counter() - tic
    finally:
        if tracing:
            tracemalloc.stop()
    return SoakResult(settings, scenario, controller, loop.twin.time, wall, tuple(loop.balance), tuple(loop.memory),
                      tuple(loop.records), tuple(loop.outside), len(plan.loads))


class _Reengaging:
    """The soak's reference: the gait, blended from the held knee angle for ``length`` s
    after an operator's reset (:func:`blended`, module doc)."""

    def __init__(self, reference: Any, length: float) -> None:
        self.reference, self.length = reference, length
        self._resume: tuple[float, float] | None = None  # (time s, held knee rad) of the last reset

    def resume(self, t: float, held: float) -> None:
        self._resume = (t, held)

    def sample(self, t: float) -> Any:
        ref = self.reference.sample(t)
        if self._resume is not None:
            start, held = self._resume
            if t - start < self.length:
                ref = blended(ref, (t - start) / self.length, self.length, held)
            else:
                self._resume = None
        return ref


class _Soak:
    """The soak's run: a :class:`hurex_mj.sim.runner.ClosedLoop` without a log (a log would
    grow for an hour), stepped one physics step at a time for the air balance, its fault
    schedule swapped as each fault is armed and cleared."""

    def __init__(self, scenario: Scenario, controller: str, settings: SoakSettings, plan: Plan) -> None:
        setup = build(scenario, controller, duration=settings.duration, backend="native")
        if setup.supervisor is None:
            raise InputError(f"scenario {scenario.name}: the soak needs the safety supervisor ([safety] enabled = true)")
        self.twin, self.inner = setup.twin, setup.controller
        self.reference = _Reengaging(setup.reference, settings.reengage)
        self.supervisor, self.settings, self.plan = setup.supervisor, settings, plan
        self.supply = scenario.plant.supply_pressure_bar * PA_PER_BAR
        self.loop = ClosedLoop(self.twin, self.inner, self.reference, settings.duration,
                               initial_mean_force=setup.initial_mean_force, supervisor=self.supervisor, log=False)
        self.dt, self.n_ticks = self.loop.sample_time, self.loop.n_ticks
        self.balance: list[tuple[float, float, float]] = []
        self.memory: list[tuple[float, int, int]] = []
        self.records: list[FaultRecord] = []
        self.outside: list[dict] = []
        self._pending = list(plan.faults)
        self._fault = None
        self._asked = 0.0

    def run(self, progress: Callable[[float], None] | None) -> None:
        twin, loop, n_steps = self.twin, self.loop, self.twin.params.steps_in(self.dt, "the controller's period")
        balance = AirBalance(twin)
        checkpoints = sorted({round(f * self.n_ticks) for f in BALANCE_AT + MEMORY_AT})
        with twin.callbacks():
            for k in range(1, self.n_ticks + 1):
                t = loop.time
                duties = loop.decide()
                self._account(t, loop.commanded)
                balance.before_tick()
                for _ in range(n_steps):
                    twin.step(duties, self.twin.params.timestep)
                    balance.after_step()
                self._update_faults(twin.time)  # before the reading: a sensor fault acts on it
                loop.observe()
                if k in checkpoints:
                    self._checkpoint(k, balance)
                    if progress is not None:
                        progress(k / self.n_ticks)
        self._clear(twin.time)

    def _update_faults(self, t: float) -> None:
        """Clear the fault whose end has come, arm the next one whose start has (at time `t` s)."""
        if self._fault is not None and t >= self._fault.end:
            self._clear(t)
        if self._pending and t >= self._pending[0].start:
            self._arm(self._pending.pop(0))

    def _account(self, t: float, duties: tuple[float, float]) -> None:
        """A stuck-closed valve: add the opening the supervisor passed to it at the tick from `t` s."""
        fault = self._fault
        if isinstance(fault, ValveStuckClosed) and fault.active(t):
            self._asked += fault.refused_duty(duties) * self.dt

    def _arm(self, fault: Any) -> None:
        self._fault = fault
        self.loop.set_faults(FaultSchedule((fault,), self.supply))  # a controller fault wraps the controller
        self._asked = 0.0
        if self.supervisor.events:  # events since the last reset belong to no fault
            self._collect(outside=True)  # (no reset otherwise: its history sees a jump at the first tick)

    def _clear(self, t: float) -> None:
        """The fault has cleared: file its events, write the fault-free words, reset (operator)."""
        fault = self._fault
        if fault is None:
            self._collect(outside=True)
            return
        self.records.append(FaultRecord(describe(fault), fault.kind, fault.start, fault.end,
                                        fault.detection != "never", tuple(self._collect(outside=False)),
                                        self._asked if isinstance(fault, ValveStuckClosed) else math.nan))
        self.loop.faults.apply_plant(self.twin, t)  # inactive now: every word back to 0
        self._fault = None
        self.loop.set_faults(None)
        self.inner.reset()
        self.reference.resume(t, self._resume_from(self.twin.knee))

    def _resume_from(self, knee: float) -> float:
        """Where the blend after a reset starts, rad: the held `knee`, at least ``resume_inside``
        inside the soft limits (a knee the brake stopped at a limit would otherwise restart on it)."""
        safety, inside = self.supervisor.settings, self.settings.resume_inside
        return min(max(knee, safety.knee_min + inside), safety.knee_max - inside)

    def _collect(self, outside: bool) -> list[dict]:
        events = [e.as_dict() for e in self.supervisor.events]
        if outside:
            self.outside.extend(events)
        self.supervisor.reset()
        return events

    def _checkpoint(self, k: int, balance: AirBalance) -> None:
        t = self.twin.time
        fraction = k / self.n_ticks
        if any(abs(fraction - f) < 0.5 / self.n_ticks for f in BALANCE_AT):
            self.balance.append((t, *balance.relative_residuals()))
        if any(abs(fraction - f) < 0.5 / self.n_ticks for f in MEMORY_AT):
            self.memory.append((t, rss_bytes(), tracemalloc.get_traced_memory()[0]))


__all__ = ["run_soak", "SoakResult", "FaultRecord", "AirBalance", "soak_scenario", "rss_bytes", "BALANCE_AT",
           "BALANCE_FLOOR_KG",
           "MEMORY_AT"]
