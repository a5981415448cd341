"""The safety supervisor between the controller and the valves: limits, plausibility, watchdog, safe states.

Every tick it checks the reading as it is taken (:meth:`Supervisor.inspect`), then what the
controller asked for (:meth:`Supervisor.decide`), and returns the duties the valves get. It
enforces, whatever the controller asks:

| check | cause | trips when (defaults in :class:`SafetySettings`) |
|---|---|---|
| pressure ceiling | `pressure_ceiling` | a measured PMA pressure above `pressure_ceiling_bar` (<= the 6 bar rating); within `ceiling_headroom_bar` below it no inlet opens, and within half of it the exhaust opens fully (clamp, no event) |
| both PMAs exhausted | (clamp, no event) | both duties exhaust while both pressures are below `exhaust_floor_bar`: the lower one is closed |
| soft knee limits | `knee_soft_limit` | the measured knee outside [`knee_min`, `knee_max`] |
| velocity / cable torque | `knee_velocity_limit`, `cable_torque_limit` | abs(velocity) above the limit that follows the reference (:mod:`hurex_mj.sim.speed_limit`: `velocity_floor` plus `1 + velocity_margin` times the reference's recent peak speed, at most the `velocity_limit` ceiling; the ceiling alone without a reference sample), or abs(F0 - F1) r above `torque_limit` |
| NaN | `sensor_nan` | any channel non-finite (the hip's included) |
| jump beyond physics | `encoder_jump` | the encoder moved more than `jump_tolerance` beyond what its velocity channel explains over the tick |
| frozen encoder | `encoder_frozen` | the encoder repeats one value while the velocity channel integrates to more than `frozen_tolerance` (leaky sum, 0.5 s) |
| encoder vs velocity | `encoder_velocity_mismatch` | encoder motion minus the velocity channel's, leaky sum, beyond `frozen_tolerance` (a drift) |
| hip encoder vs the hip drive's command | `hip_command_mismatch`, `hip_jump`, `hip_frozen` | the hip reading off the reference's hip angle by more than `hip_tolerance`, its motion over a tick beyond the command's by more than `hip_jump_tolerance`, or repeating one value while the command moves more than `hip_frozen_tolerance` (:mod:`hurex_mj.sim.hip_checks`) |
| load cell vs pressure (eq 10) | `force_mismatch` | a load cell differs from eq 10 at the measured pressure and knee by more than `force_tolerance` (at least 6 sigma of the load cells' stated noise), `persistence` ticks in a row |
| pressure model (eqs 7-9, 14) | `pressure_rise` (filling with no inlet asked), `pressure_stuck` (not venting), `pressure_fall` | a PMA's pressure differs from the pneumatic model's one-tick predictions (from the last measurement and the duties sent), summed over `pressure_window` ticks, by more than `pressure_tolerance_bar` plus `pressure_model_error` of the predicted changes |
| runaway confirmed | `pressure_runaway` | after a `pressure_rise` or `pressure_ceiling` trip of either PMA, whatever state is latched: that PMA's pressure keeps rising beyond the model's prediction for the duties sent (summed since the trip, the same tolerance) |
| watchdog | `controller_exception`, `controller_missed_tick`, `controller_late_tick`, `controller_nonfinite` | the controller raised, gave no answer, answered after `latency_limit`, or gave a non-finite duty |

On the first violation it latches a safe state until :meth:`Supervisor.reset`:

| safe state | duties | what the physics does |
|---|---|---|
| `hold` | both valves closed | the air mass in each PMA is kept, so the cable forces and the knee stay where they are (eq 8 with no flow) |
| `vent` | both exhaust at `vent_duty` | both PMAs empty slowly; the knee becomes back-drivable and the leg hangs |
| `descent` | vent, closing both valves at any tick whose measured speed exceeds `descent_speed` | the leg is lowered to hanging no faster than that |
| `brace` | the PMA whose pressure rose by itself exhausts fully, its antagonist fills fully (held if it too rose by itself, exhausted if its runaway was confirmed too); `hold` once the braced PMA follows the model again for `brace_release` | a stuck-open inlet cannot be closed; co-contraction balances it near mid-range, at most at the supply (<= the rating); a knee past the soft limit brace drives it toward is braked |
| `brake` | against the motion (measured velocity's sign at the trip): its antagonist fills fully, its agonist exhausts fully; `hold` once the speed is at most `brake_speed` (or after `brake_time`), at once at a trip no faster (:mod:`hurex_mj.sim.braking`) | a knee reaching a soft limit, or moving faster than the motion asked, is stopped before the hard stop instead of coasting on under hold; a held knee that trips either is switched to it |

Which one per cause, and which latched state gives way to which: :mod:`hurex_mj.sim.escalation`
(chosen from the simulation study of :mod:`hurex_mj.experiments.safe_states`,
``docs/faults.md``). A pressure above the model or the ceiling is first only a suspicion
(a false alarm, or a valve that fails to vent, looks the same for a tick): it gets `hold`,
the gentlest state, and escalates to `brace` (event `pressure_runaway`) only when that PMA
keeps filling. While latched, a measured pressure near the ceiling (`ceiling_headroom_bar`)
still opens that PMA's exhaust. Every event is logged once per cause (per cause and PMA for
the pressure causes) with time, cause, the values that tripped it and the reaction, and
again at each later change of state (a release, a braced knee at its soft limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hurex_mj.core.fields import Choice, Field, Flag, check_declared, declare
from hurex_mj.physics.params import TwinParams
from hurex_mj.sim import escalation
from hurex_mj.sim.bracing import brace_duties, past_braced_limit
from hurex_mj.sim.braking import Brake
from hurex_mj.sim.encoder_checks import LEAK, EncoderChecks
from hurex_mj.sim.escalation import CAUSES, SAFE_STATE_BY_CAUSE, SAFE_STATES, SUSPECTED_RUNAWAY, event_key, next_state
from hurex_mj.sim.hip_checks import HipChecks
from hurex_mj.sim.load_cell_check import LoadCellCheck
from hurex_mj.sim.pressure_checks import PressureChecks
from hurex_mj.sim.pressure_model import PressurePredictor
from hurex_mj.sim.speed_limit import SpeedLimit
from hurex_mj.sim.watchdog import checked_answer

#: The nominal device's largest net cable torque, N m: one PMA at the 6 bar supply, the
#: other exhausted (eq 10 at eq 14's contractions), the largest over the +-1.5 rad knee
#: range of :func:`hurex_mj.physics.statics.cable_torque_limits` (118.4 N m), rounded up.
#: A larger torque on the load cells is one the PMAs cannot give: a sensor or cable fault.
DEVICE_TORQUE_NM = 120.0


@dataclass(frozen=True)
class SafetySettings:
    """[safety]: the supervisor's limits and tolerances (every default a stated choice)."""

    enabled: bool = declare(True, Flag(), "false: no supervisor (a bare controller, for study)")
    pressure_ceiling: float = declare(6.0, Field("bar gauge", 0.0, 6.0, "Festo DMSP-40 rating 6 bar", low_open=True),
                                      "highest PMA pressure allowed")
    ceiling_headroom: float = declare(
        0.05, Field("bar", 0.0, 1.0, "chosen: the knee's motion compresses a closed PMA after the tick's reading; "
                    "a brace filling to the supply passed a 6 bar ceiling by under 1 mbar without it"),
        "no inlet opens this close below the ceiling, and the exhaust opens fully within half of it")
    exhaust_floor: float = declare(0.1, Field("bar gauge", 0.0, 6.0, "chosen"),
                                   "below this in both PMAs, exhausting both at once is refused")
    knee_min: float = declare(-1.0472, Field("rad", -math.pi, math.pi, "chosen: -60 deg"), "soft knee limit (extension)")
    knee_max: float = declare(1.4486, Field("rad", -math.pi, math.pi, "chosen: 83 deg, inside the 86 deg hard stop"),
                              "soft knee limit (flexion)")
    knee_margin: float = declare(0.0436, Field("rad", 0.0, 0.5, "chosen: 2.5 deg"),
                                 "the knee must stay within the soft limits plus this after a trip")
    velocity_limit: float = declare(
        math.radians(500.0), Field("rad/s", 0.0, 100.0, "the device's fastest intended motion, the measured mean "
                                   "gait (Olshen et al. 1989) at the 1.1 s walking stride, plus 25 %: knee speeds in "
                                   "walking rise with gait speed (Mentiplay et al. 2018, Gait Posture 65:190-196)",
                                   low_open=True),
        "absolute ceiling of the knee speed, whatever the reference")
    velocity_margin: float = declare(0.25, Field("-", 0.0, 10.0, "chosen: a tracking knee overshoots its reference's "
                                                 "speed by less"), "fraction above the reference's recent peak speed "
                                     "the knee may move")
    velocity_floor: float = declare(math.radians(60.0), Field("rad/s", 0.0, 100.0, "chosen: above the speeds a knee "
                                                              "load the controller rejects drives the knee to while "
                                                              "the reference is slow"),
                                    "knee speed allowed on top of the reference's (under the ceiling)")
    reference_speed_memory: float = declare(1.0, Field("s", 0.0, 60.0, "chosen: longer than a lagging knee's delay "
                                                       "behind the reference", low_open=True),
                                            "time constant of the reference's remembered peak speed")
    torque_limit: float = declare(DEVICE_TORQUE_NM, Field("N m", 0.0, 200.0, "the device: the largest torque its "
                                                          "PMAs give at the supply (DEVICE_TORQUE_NM)", low_open=True),
                                  "largest net cable torque allowed")
    jump_tolerance: float = declare(0.0262, Field("rad", 0.0, 1.0, "chosen: 1.5 deg", low_open=True),
                                    "encoder motion per tick beyond its velocity channel")
    frozen_tolerance: float = declare(0.00873, Field("rad", 0.0, 1.0, "chosen: 0.5 deg", low_open=True),
                                      "motion the velocity channel shows while the encoder repeats a value, or "
                                      "encoder and velocity channel disagree by (leaky sums, 0.5 s)")
    hip_tolerance: float = declare(math.radians(1.0), Field("rad", 0.0, 1.0, "chosen: the hip drive's tracking, the "
                                                            "encoder's count and the channel's delay stay well inside",
                                                            low_open=True), "hip encoder vs the hip drive's command")
    hip_jump_tolerance: float = declare(math.radians(0.5), Field("rad", 0.0, 1.0, "chosen: a few encoder counts",
                                                                 low_open=True),
                                        "hip encoder motion per tick beyond the command's")
    hip_frozen_tolerance: float = declare(math.radians(0.5), Field("rad", 0.0, 1.0, "chosen: as the knee encoder's",
                                                                   low_open=True),
                                          "command motion while the hip encoder repeats a value (leaky sum, 0.5 s)")
    force_tolerance: float = declare(40.0, Field("N", 0.0, 1000.0, "chosen", low_open=True),
                                     "load cell vs eq 10")
    pressure_tolerance: float = declare(0.06, Field("bar", 0.0, 6.0, "chosen", low_open=True),
                                        "pressure vs the pneumatic model, summed over the window (plus "
                                        "`pressure_model_error` of the predicted change)")
    pressure_model_error: float = declare(0.1, Field("-", 0.0, 1.0, "chosen: a valve flowing 10 % off the nominal "
                                                     "model's eq 7 is model error, further off a fault"),
                                          "fraction of the predicted pressure change the pressure check allows "
                                          "as the nominal model's error (valve area, discharge coefficient)")
    pressure_window: int = declare(20, Field("ticks", 1, 1000, "chosen: 200 ms", integer=True),
                                   "ticks the pressure residual is summed over")
    persistence: int = declare(2, Field("ticks", 1, 100, "chosen", integer=True),
                               "ticks in a row a model check must fail")
    latency_limit: float = declare(0.01, Field("s", 0.0, 1.0, "one 100 Hz tick", low_open=True),
                                   "latest the controller may answer")
    vent_duty: float = declare(0.1, Field("-", 0.0, 1.0, "chosen", low_open=True), "exhaust duty of `vent`")
    descent_speed: float = declare(0.349, Field("rad/s", 0.0, 10.0, "chosen: 20 deg/s", low_open=True),
                                   "speed limit of `descent`")
    brake_speed: float = declare(0.0349066, Field("rad/s", 0.0, 10.0, "chosen: 2 deg/s, the safe-state study"),
                                 "`brake` brakes while the knee moves on faster than this, then holds")
    brake_time: float = declare(0.5, Field("s", 0.0, 10.0, "chosen", low_open=True), "longest `brake` brakes")
    brace_release: float = declare(
        0.1, Field("s", 0.0, 10.0, "chosen: ten ticks in a row of a full pressure window within its tolerance, the "
                   "pressure checks' own test of following the model (a stuck valve that frees itself)",
                   low_open=True),
        "`brace` gives way to `hold` once the braced PMA has followed the pressure model this long")
    safe_state: str = declare("auto", Choice(("auto",) + SAFE_STATES),
                              "`auto`: per cause (SAFE_STATE_BY_CAUSE); else this one for every cause (for study)")

    def __post_init__(self) -> None:
        check_declared(self, prefix="safety.")


@dataclass(frozen=True)
class Event:
    """One supervisor event: time s, cause, the measured values that tripped it, the reaction."""

    time: float
    cause: str
    values: tuple[tuple[str, float], ...]
    reaction: str

    def as_dict(self) -> dict[str, Any]:
        return {"time_s": self.time, "cause": self.cause, "values": dict(self.values), "reaction": self.reaction}


class Supervisor:
    """One run's supervisor (mutable: latch, last readings, events). Plain floats per tick."""

    def __init__(self, settings: SafetySettings, nominal: TwinParams, sample_time: float,
                 valve_areas: tuple[float, float], leak_areas: tuple[float, float] = (0.0, 0.0),
                 knee_noise: float = 0.0, pressure_noise: float = 0.0, hip_noise: float = 0.0,
                 hip_delay: float = 0.0, force_noise: float = 0.0) -> None:
        self.settings = s = settings
        self.sample_time = float(sample_time)
        #: the pneumatic model of the pressure checks: the nominal device, the controllers' model
        self.model = PressurePredictor(nominal, sample_time, valve_areas, leak_areas)
        self._predict = self.model.predict
        self._radius = nominal.pulley_radius
        # the per-tick check groups, each with its own state (the sensors' noise widens their tolerances)
        self._encoder = EncoderChecks(s, sample_time, knee_noise)
        self._load_cells = LoadCellCheck(s, nominal, force_noise)
        self._pressure = PressureChecks(s, pressure_noise, sample_time)
        self._speed = SpeedLimit(s, sample_time)
        self._hip = HipChecks(s, sample_time, hip_noise, hip_delay)
        self._limits = (s.knee_min, s.knee_max, s.torque_limit, s.pressure_ceiling)
        self._forced: tuple[float, str, int] | None = None
        self.reset()

    def reset(self) -> None:
        """Clear the latch and the history (a new run, or the operator's reset)."""
        self.state: str | None = None
        self.events: list[Event] = []
        self._causes: set[Any] = set()  # escalation.event_key: a cause, or (cause, PMA)
        self._last: tuple[float, float, float, float] | None = None  # knee, velocity, p0, p1
        self._prediction: tuple[float, float] | None = None
        self._runaway: int | None = None  # the PMA brace exhausts: the first named filling by itself
        self._confirmed: set[int] = set()  # the PMAs whose runaway was confirmed and not released since
        self._reading: tuple | None = None  # the inspected reading of this tick (time, knee, velocity, p0, p1, finite)
        self._sent: tuple[float, float] = (0.0, 0.0)  # the duties of the last tick
        self._brake = Brake.of(self.settings, self.sample_time)
        for checks in (self._encoder, self._load_cells, self._pressure, self._speed, self._hip):
            checks.reset()
        self.clamped_ticks = 0

    @property
    def pressure_peak_ratio(self) -> float:
        """The largest pressure window residual over its threshold so far (>= 1 is a trip): the
        margin a fault-free run leaves before a false alarm."""
        return self._pressure.peak_ratio

    def force(self, t: float, cause: str, pma: int = 0) -> None:
        """Trip `cause` (naming PMA `pma` for the pressure causes) at the first tick at or
        after `t` s, whatever the measurements: a false alarm on purpose, for studying what
        a safe state does to a healthy knee. Part of the run's set-up: :meth:`reset` keeps it."""
        if cause not in CAUSES:
            raise ValueError(f"cause {cause!r} is not one of {', '.join(CAUSES)}")
        self._forced = (float(t), cause, int(pma))

    @property
    def tripped(self) -> bool:
        return self.state is not None

    # ---- the tick ----
    def filter(self, t: float, m: Any, answer: Any, latency: float, reference: Any = None) -> tuple[float, float]:
        """The duties for the valves, given the measurement `m` and the controller's `answer`
        (two duties, None for a missed tick, or the exception it raised) after `latency` s:
        :meth:`inspect` (unless this tick's reading was inspected already), then :meth:`decide`."""
        if self._reading is None or self._reading[0] != t:
            self.inspect(t, m, reference)
        return self.decide(t, answer, latency)

    def inspect(self, t: float, m: Any, reference: Any = None) -> None:
        """Every check of the tick's reading `m` (all but the watchdog's on the answer), as soon
        as it is taken: a trip latches at the tick whose reading shows it, before anyone acts
        on it. `reference` is the tick's reference sample (the knee's and the hip's commanded
        motion: the speed limit follows it, the hip encoder is checked against it); None: the
        absolute speed limit only, and no hip command."""
        knee, velocity, hip = float(m.knee), float(m.knee_velocity), float(m.hip)
        f0, f1 = float(m.cable_forces[0]), float(m.cable_forces[1])
        p0, p1 = float(m.pressures_bar[0]), float(m.pressures_bar[1])
        finite = math.isfinite(knee + velocity + hip + f0 + f1 + p0 + p1)
        speed_limit = self._speed.update(reference)
        forced = self._forced
        if forced is not None and t >= forced[0] and event_key(forced[1], forced[2]) not in self._causes:
            self._runaway = forced[2]
            self._trip(t, forced[1], (("forced", 1.0), ("pma", float(forced[2]))), detail="forced", pma=forced[2])
        if not finite:  # first: a controller fed NaN answers NaN, and the cause is the sensor
            self._trip(t, "sensor_nan", (("knee_rad", knee), ("knee_velocity_rad_s", velocity), ("force0_n", f0),
                                         ("force1_n", f1), ("p0_bar", p0), ("p1_bar", p1), ("hip_rad", hip)))
        else:
            self._limits_check(t, knee, velocity, f0, f1, p0, p1, speed_limit)
            self._plausibility(t, knee, velocity, f0, f1, p0, p1)
            if self.state == "brace" and self.settings.safe_state == "auto":
                self._brace_check(t, knee, p0, p1)
        self._hip.check(t, hip if finite else math.nan, reference, self._trip)
        self._reading = (t, knee, velocity, p0, p1, finite)

    def decide(self, t: float, answer: Any, latency: float) -> tuple[float, float]:
        """The duties for the valves after :meth:`inspect` of this tick's reading: the
        watchdog on the controller's `answer`, the safe state's duties once latched, the clamp."""
        _, knee, velocity, p0, p1, finite = self._reading
        self._reading = None
        duties = checked_answer(t, answer, latency, self.settings.latency_limit, self._trip)
        if self.state is not None:
            duties = self._safe_duties(velocity if finite else math.nan)
        elif duties is None:
            duties = (0.0, 0.0)
        duties = self._clamp(duties, p0, p1)
        self._remember(knee, velocity, p0, p1, duties, finite)
        return duties

    def _limits_check(self, t, knee, velocity, f0, f1, p0, p1, vmax: float) -> None:
        lo, hi, tmax, ceiling = self._limits
        if not lo <= knee <= hi:
            self._trip(t, "knee_soft_limit", (("knee_rad", knee), ("limit_rad", lo if knee < lo else hi)))
        if abs(velocity) > vmax:
            self._trip(t, "knee_velocity_limit", (("knee_velocity_rad_s", velocity), ("limit_rad_s", vmax),
                                                  ("reference_peak_rad_s", self._speed.reference_peak)))
        torque = abs(f0 - f1) * self._radius
        if torque > tmax:
            self._trip(t, "cable_torque_limit", (("torque_nm", torque), ("limit_nm", tmax)))
        for k in sorted((0, 1), key=lambda j: -(p0, p1)[j]):  # the higher first: the one braced against
            if (p0, p1)[k] > ceiling:
                self._trip(t, "pressure_ceiling", (("p0_bar", p0), ("p1_bar", p1), ("ceiling_bar", ceiling)), pma=k)

    def _plausibility(self, t, knee, velocity, f0, f1, p0, p1) -> None:
        last = self._last
        if last is not None:
            self._encoder.check(t, knee, velocity, last[0], last[1], self._trip)
        self._load_cells.check(t, knee, (f0, f1), (p0, p1), self._trip)
        if self._prediction is not None and last is not None:
            self._pressure.check(t, (p0, p1), self._prediction, (last[2], last[3]), self._sent, self._causes,
                                 lambda t, cause, values, k: self._trip(t, cause, values, pma=k), self._escalate)

    def _brace_check(self, t: float, knee: float, p0: float, p1: float) -> None:
        """Brace's way out (:data:`hurex_mj.sim.escalation.RELEASES`, ``SWITCHES``): the braced PMA
        follows the model again (released to hold), or the knee is past the soft limit brace
        drives it toward (the antagonist filled) and is braked."""
        k = 0 if self._runaway is None else self._runaway
        if k in self._confirmed and self._pressure.follows(k):
            self._confirmed.discard(k)
            self.state = escalation.RELEASES["brace"]
            self._pressure.watch(k)
            self._log(t, "pressure_runaway", (("pma", float(k)), ("pressure_bar", (p0, p1)[k])),
                      f"released from brace to {self.state}: PMA {k} follows the pressure model again, "
                      f"watching PMA {k} for a runaway")
            return
        limit = past_braced_limit(k, knee, self._limits[0], self._limits[1])
        if limit is not None:
            self._switch(t, "knee_soft_limit", (("knee_rad", knee), ("limit_rad", limit)))

    def _trip(self, t: float, cause: str, values, detail: str = "", pma: int | None = None) -> None:
        key = event_key(cause, pma)
        if key in self._causes:
            return
        self._causes.add(key)
        reaction = self._switch(t, cause, values, log=False)
        if cause in SUSPECTED_RUNAWAY and pma is not None:
            if self._runaway is None:  # the first PMA named stays the one braced against
                self._runaway = pma
            if pma not in self._confirmed and self._pressure.watch(pma):
                reaction += f", watching PMA {pma} for a runaway"
        if detail:
            reaction += f" ({detail})"
        self._log(t, cause, values, reaction)

    def _switch(self, t: float, cause: str, values, log: bool = True) -> str:
        """Latch, or switch to, the state `cause` asks for (:func:`hurex_mj.sim.escalation.next_state`);
        the reaction's text. With `log`, an event is logged only when the state changed."""
        s = self.settings.safe_state
        before = self.state
        self.state = next_state(before, SAFE_STATE_BY_CAUSE[cause] if s == "auto" else s, s == "auto")
        if self.state == "brake" and before != "brake":
            self._brake.reset()
        if before is None:
            reaction = f"safe state {self.state}"
        elif self.state != before:
            reaction = f"switched from {before} to {self.state}"
        else:
            reaction = f"already in safe state {self.state}"
        if log and self.state != before:
            self._log(t, cause, values, reaction)
        return reaction

    def _escalate(self, t: float, k: int, values) -> None:
        """Watched suspect PMA `k` keeps filling: a confirmed runaway (``pressure_runaway``)."""
        self._causes.add(("pressure_runaway", k))
        self._confirmed.add(k)
        before = self.state
        auto = self.settings.safe_state == "auto"
        self.state = next_state(before, SAFE_STATE_BY_CAUSE["pressure_runaway"], auto)
        if self.state == "brace" and before != "brace":
            self._runaway = k
        reaction = (f"escalated from {before} to {self.state}" if self.state != before else
                    f"kept {before} (forced)" if not auto else f"already in safe state {before}")
        self._log(t, "pressure_runaway", values, reaction)

    def _log(self, t: float, cause: str, values, reaction: str) -> None:
        self.events.append(Event(float(t), cause, tuple((k, float(v)) for k, v in values), reaction))

    # ---- what the valves get ----
    def _safe_duties(self, velocity: float) -> tuple[float, float]:
        state, vent = self.state, -self.settings.vent_duty
        if state == "hold" or state == "descent" and not abs(velocity) <= self.settings.descent_speed:  # NaN: hold
            return 0.0, 0.0
        if state == "brace":  # a PMA filling by itself: exhaust it fully, balance it with its antagonist
            k = 0 if self._runaway is None else self._runaway
            return brace_duties(k, self._pressure.suspects[1 - k] is not None, 1 - k in self._confirmed)
        if state == "brake":  # against the motion, then "hold" for good
            duties, self.state = self._brake.step(velocity)
            if self.state == "hold":  # a confirmed runaway not released is watched again, held
                for k in self._confirmed:
                    self._pressure.watch(k)
            return duties
        return vent, vent

    def _clamp(self, duties: tuple[float, float], p0: float, p1: float) -> tuple[float, float]:
        """The ceiling and the both-exhausted guard, on any duties (controller's or safe state's)."""
        u0, u1 = duties
        ceiling, floor = self.settings.pressure_ceiling, self.settings.exhaust_floor
        headroom = self.settings.ceiling_headroom
        full, vent_above = ceiling - headroom, ceiling - 0.5 * headroom
        clamped = False
        if p0 >= vent_above and u0 > -1.0:
            u0, clamped = -1.0, True
        elif p0 >= full and u0 > 0.0:
            u0, clamped = 0.0, True
        if p1 >= vent_above and u1 > -1.0:
            u1, clamped = -1.0, True
        elif p1 >= full and u1 > 0.0:
            u1, clamped = 0.0, True
        if self.state != "vent" and self.state != "descent" and u0 < 0.0 and u1 < 0.0 and p0 < floor and p1 < floor:
            if p0 <= p1:
                u0 = 0.0
            else:
                u1 = 0.0
            clamped = True
        if clamped:
            self.clamped_ticks += 1
        return u0, u1

    def _remember(self, knee, velocity, p0, p1, duties, finite: bool) -> None:
        if not finite:
            self._last = self._prediction = None
            return
        self._last = (knee, velocity, p0, p1)
        self._sent = duties
        self._prediction = (self._predict(0, p0, knee, velocity, duties[0]),
                            self._predict(1, p1, knee, velocity, duties[1]))


__all__ = ["SafetySettings", "Supervisor", "Event", "SAFE_STATES", "SAFE_STATE_BY_CAUSE", "CAUSES", "SUSPECTED_RUNAWAY", "LEAK",
           "DEVICE_TORQUE_NM"]
