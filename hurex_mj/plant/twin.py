"""KneeTwin: the HuREx knee plant (MuJoCo + pneumatics + sensors) behind a small API.

Action (``step(valves=...)``): two signed valve duties, held for ``duration`` s.

| index | PMA | duty u in [-1, 1] (clipped) |
|---|---|---|
| 0 | flexor (contracts as theta_k grows) | u > 0 inlet from supply, u < 0 exhaust |
| 1 | extensor | same |

Ground truth (attributes):

| attribute | unit | meaning |
|---|---|---|
| `time` | s | simulated time |
| `knee`, `knee_velocity` | rad, rad/s | theta_k, + = flexion (eq 1) |
| `hip`, `hip_velocity` | rad, rad/s | theta_h, + = extension; theta_h + theta_k = 0 hangs vertically |
| `pressures_bar` / `pressures_pa` | bar gauge / Pa abs, (2,) | PMA pressures |
| `cable_forces` | N, (2,) | cable tensions (>= 0) |
| `contractions` | m, (2,) | PMA contractions of eq 14 |
| `air_used` | kg | air drawn from the supply since reset (both PMAs, net of back-flow) |
| `air_exhausted` | kg | air vented to atmosphere since reset |

``measure()`` returns the same quantities through the sensor layer (noise, quantisation,
delay). A state no real device can be in (NaN, pressure at or below vacuum or more than
``overpressure_margin_bar`` above the supply, contraction outside 0-25 %, a pushing cable,
a MuJoCo warning) raises :class:`PhysicallyImpossibleState`. Pressure can physically
exceed the supply a little: a closed or slowly venting PMA that is stretched fast is
compressed (eq 8); the margin bounds that.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import signal
import threading
from collections.abc import Mapping
from collections.abc import Set as AbstractSet
from typing import Any, Iterator, Sequence

import mujoco
import numpy as np

from hurex_mj.core.fields import InputError, check_number
from hurex_mj.core.units import EQ14_OFFSET_RAD, LONGEST_RUN_S, MAX_CONTRACTION_M, PA_PER_BAR
from hurex_mj.physics.muscle_laws import resolve_muscle
from hurex_mj.physics.params import TwinParams, check_names
from hurex_mj.plant.callbacks import KneeLoad, PneumaticCallbacks
from hurex_mj.plant.errors import PhysicallyImpossibleState
from hurex_mj.plant.hip import Constant, Trajectory
from hurex_mj.plant.layout import FAULT_WORDS, HEADER_SIZE, U_PREDICTED_FOR, U_PREDICTED_PRESSURE
from hurex_mj.plant.model import build_mjcf, no_callbacks
from hurex_mj.plant.native.callbacks import NativeCallbacks, choose_backend
from hurex_mj.plant.parameters import parameter_words
from hurex_mj.plant.patient import beyond_device
from hurex_mj.plant.physics import KneePhysics
from hurex_mj.plant.sensors import Measurement, SensorSpec, SensorSuite
from hurex_mj.plant.truth import TwinTruth
from hurex_mj.plant.valves import ProportionalValves, ValveBank, clip_duty

#: Gauge pressure of both PMAs after a reset without pressures, bar (capped at the supply).
DEFAULT_PRESSURE_BAR = 2.0
#: Contraction bounds of the DMSP-40 (Festo datasheet: max 25 % of the rest length), m.
CONTRACTION_BOUNDS_M = (0.0, MAX_CONTRACTION_M)
#: Most physics steps taken in one MuJoCo call by a long step(): Python's signal handlers
#: (Ctrl-C) run only between calls, so this bounds how long an interruption waits.
CHUNK_STEPS = 1000


class KneeTwin(TwinTruth):
    """The HuREx knee twin.

    ``KneeTwin()`` is the nominal device; keyword overrides change parameters
    (``KneeTwin(shank_mass=6.0)``), see :class:`hurex_mj.physics.params.TwinParams` for every name,
    unit and range. ``hip`` is the prescribed hip trajectory (default: held at 0 rad),
    ``valves`` the valve bank, ``sensors`` the sensor specification (default: ideal),
    ``knee_loads`` external knee torques (patient model, disturbances), ``seed`` seeds the
    sensor noise generator. ``backend`` is ``"native"`` (the default: numba-compiled
    callbacks) or ``"python"`` (the reference, same results, several times slower); the
    twin falls back to Python with a warning where the native one cannot serve it, and
    :attr:`backend` says which runs. ``muscle`` is the plant's PMA law: ``"eq10"`` (the
    paper's fit, the default, what the controllers assume), ``"physical"`` (a McKibben
    law with Maxwell-slip hysteresis, :mod:`hurex_mj.physics.mckibben`; or its parameters)
    or any law of :data:`hurex_mj.physics.muscle_laws.MUSCLE_LAWS` (its name, its
    parameters, or a (law, parameters) pair); :attr:`muscle_law` is the law, :attr:`muscle`
    its parameters (None for eq 10).
    """

    def __init__(self, params: TwinParams | None = None, *, hip: Trajectory | None = None,
                 valves: ValveBank | None = None, sensors: SensorSpec | None = None,
                 knee_loads: Sequence[KneeLoad] = (), seed: int | None = 0, backend: str = "native",
                 muscle: Any = "eq10", **overrides: float) -> None:
        check_names(overrides)
        if params is not None and not isinstance(params, TwinParams):
            raise InputError(f"params = {params!r} must be a hurex_mj.TwinParams (or None for the nominal device)")
        self.params = (params or TwinParams()).replace(**overrides) if overrides else (params or TwinParams())
        self.valves = valves or ProportionalValves(self.params.valve_area_max)
        hip = hip or Constant(0.0)
        knee_loads = tuple(knee_loads)
        #: The PMA law (:class:`hurex_mj.physics.muscle_laws.MuscleLaw`) and its parameters (None for eq 10).
        self.muscle_law, self.muscle = resolve_muscle(muscle)
        law = (self.muscle_law, self.muscle)
        self.backend = choose_backend(backend, self.valves)
        words = (parameter_words(self.params, self.valves, hip, knee_loads, muscle=law)
                 if self.backend == "native" else None)
        self.mjcf_model = build_mjcf(self.params, parameter_words=len(words) if words else HEADER_SIZE,
                                     hysteresis_states=self.muscle_law.states)
        with no_callbacks():  # compiling fails while a Python callback is installed (MuJoCo #1014)
            self.physics = KneePhysics.from_mjcf_model(self.mjcf_model)
        self.model: mujoco.MjModel = self.physics.model.ptr
        self.data: mujoco.MjData = self.physics.data.ptr
        self.indices = self.physics.indices
        self.sensor_spec = sensors or SensorSpec.ideal()
        self._seed = seed
        callbacks = NativeCallbacks if self.backend == "native" else PneumaticCallbacks
        self._callbacks = callbacks(self.model, self.data, self.params, self.indices, self.valves, hip, knee_loads,
                                    law)
        self._sensors = SensorSuite(self.sensor_spec, np.random.default_rng(seed))
        #: Steps at the end of each step() whose truth the delayed channels can read (0: none delayed).
        self._recorded_steps = (int(self._sensors.max_delay / self.params.timestep + 1e-9) + 1
                                if self._sensors.needs_history else 0)
        self._last_duration: tuple[float, int] = (math.nan, 1)
        self._warning_counts = self.data.warning.number  # a view into mjData, read after every step
        p = self.params
        self._eq14 = (p.initial_contraction, p.pulley_radius, EQ14_OFFSET_RAD)
        self._time_at_reset = 0.0
        #: The state error that stopped the twin; stepping is refused until reset().
        self._impossible: PhysicallyImpossibleState | None = None
        self.reset()

    # ---- lifecycle ----
    def reset(self, knee: float = 0.0, pressures_bar: Sequence[float] | None = None, *,
              knee_velocity: float = 0.0, seed: int | None = None) -> Measurement:
        """Start at rest: knee angle (rad), PMA gauge pressures (bar; default
        :data:`DEFAULT_PRESSURE_BAR` each, or the supply when that is lower), hip on its
        trajectory. Re-seeds the sensor noise with `seed` (default: the constructor's
        seed), so a reset run is reproducible bit for bit. Returns the first measurement.
        """
        p = self.params
        if pressures_bar is None:
            pressures_bar = (min(DEFAULT_PRESSURE_BAR, p.supply_pressure_bar),) * 2
        check_number("knee", knee, -p.knee_limit, p.knee_limit, "rad")
        check_number("knee_velocity", knee_velocity, -50.0, 50.0, "rad/s")
        pressures = _pair(pressures_bar)
        if len(pressures) != 2:
            raise InputError(f"pressures_bar must be two gauge pressures in bar, got {pressures_bar!r}")
        for k, value in enumerate(pressures):
            check_number(f"pressures_bar[{k}]", value, 0.0, p.supply_pressure_bar, "bar gauge")
        mujoco.mj_resetData(self.model, self.data)  # also clears the fault words
        self._cable_faults = False
        self._impossible = None
        idx = self.indices
        hip_angle, hip_velocity, _ = self._callbacks.hip.state(0.0)
        self.data.qpos[idx.hip_qpos] = hip_angle
        self.data.qvel[idx.hip_dof] = hip_velocity
        self.data.qpos[idx.knee_qpos] = knee
        self.data.qvel[idx.knee_dof] = knee_velocity
        for k, adr in enumerate(idx.pma_pressure):
            self.data.act[adr] = pressures[k] * PA_PER_BAR + p.atmosphere_pa
        with self._callbacks.installed():
            mujoco.mj_forward(self.model, self.data)
        self._time_at_reset = self.data.time
        self._callbacks.restart_step_count(self._time_at_reset)
        rng = np.random.default_rng(self._seed if seed is None else seed)
        self._sensors.reset(self.truth_sample(), rng)
        return self.measure()

    @contextlib.contextmanager
    def callbacks(self) -> Iterator["KneeTwin"]:
        """Keep the twin's MuJoCo callbacks installed across many ``step`` calls (faster).

        Also the way to step ``twin.model`` / ``twin.data`` with raw ``mujoco.mj_step``;
        outside this block the callbacks are not installed and raw stepping would be wrong
        (the twin detects it at its next ``step`` or ``measure`` and raises).
        """
        with self._callbacks.installed():
            yield self

    def step(self, valves: Sequence[float], duration: float | None = None) -> None:
        """Hold the two valve duties (clipped to [-1, 1]) for `duration` s (default: one timestep).

        `duration` is rounded to a whole number of timesteps and must be at least one.
        """
        n = self._begin_step(valves, duration)
        callbacks = self._callbacks
        if callbacks.is_open():
            self._advance(n)
        else:
            callbacks.open()
            try:
                self._advance(n)
            finally:
                callbacks.close()
        self._finish_step()

    def _begin_step(self, valves: Sequence[float], duration: float | None) -> int:
        """Check the duties and the twin, write the duties; returns the timesteps to take."""
        duties = valves if type(valves) is tuple else _pair(valves)
        if len(duties) != 2:
            raise InputError(f"valves must be two duties in [-1, 1], got {valves!r}")
        for k, u in enumerate(duties):
            if type(u) is not float and (isinstance(u, bool) or not isinstance(u, numbers.Real)) or not math.isfinite(u):
                raise InputError(f"valves[{k}] = {u!r} is not a finite number; duties are in [-1, 1] "
                                 "(values outside are clipped)")
        n = self._steps_for(duration)
        self._check_integrity()
        if self._impossible is not None:
            raise PhysicallyImpossibleState(
                f"the twin stopped in a physically impossible state at t = {self._impossible.time:.4f} s "
                f"({self._impossible.reason}); call reset() before stepping again", time=self._impossible.time)
        ctrl, (flexor, extensor) = self.data.ctrl, self.indices.pma_actuators
        ctrl[flexor] = clip_duty(float(duties[0]))
        ctrl[extensor] = clip_duty(float(duties[1]))
        return n

    def _finish_step(self) -> None:
        self._check_integrity()  # the first step of this call may reveal an earlier raw one
        self._check_physical()

    def _steps_for(self, duration: float | None) -> int:
        """Whole timesteps in `duration` s (checked; the last answer is kept, a loop repeats it)."""
        if duration is None:
            return 1
        if duration != self._last_duration[0] or type(duration) is not float:
            dt = self.params.timestep
            check_number("duration", duration, dt * (1.0 - 1e-9), LONGEST_RUN_S, "s")  # rounded to whole timesteps
            self._last_duration = (float(duration), max(1, int(round(duration / dt))))
        return self._last_duration[1]

    def _advance(self, n: int, unrecorded_done: bool = False) -> None:
        """n physics steps; delayed sensor channels get the truth of the last steps they can read.

        With `unrecorded_done`, the steps before those were already taken (by a batch). A long
        step goes in chunks of :data:`CHUNK_STEPS` (the same mj_step sequence) with Ctrl-C and
        SIGTERM held to the chunk boundaries: an interruption stops it at the first boundary,
        the twin whole there (checked, the delayed channels' history recorded), and is raised.
        """
        try:
            if unrecorded_done:
                self._record_steps(min(n, self._recorded_steps))
            elif n <= CHUNK_STEPS:
                self._chunk(n)
            else:
                with _signals_held_to_boundaries() as caught:
                    for done in range(0, n, CHUNK_STEPS):
                        self._chunk(min(CHUNK_STEPS, n - done))
                        if caught:  # raised as the block ends
                            self._stopped_at_boundary()
                            break
        except Exception:
            # A callback raised mid-step (e.g. a knee load): keep the step counter
            # consistent with the time so the twin stays usable after the error.
            missed = self._callbacks.step_missed  # a raw step this call revealed stays reported
            self._callbacks.restart_step_count(self._time_at_reset, self._steps_since_reset())
            self._callbacks.step_missed = missed
            raise

    def _chunk(self, n: int) -> None:
        """n physics steps in one call but the last ones, whose truth the delayed channels record."""
        recorded = min(n, self._recorded_steps)
        if n > recorded:
            mujoco.mj_step(self.model, self.data, nstep=n - recorded)
        self._record_steps(recorded)

    def _record_steps(self, n: int) -> None:
        model, data = self.model, self.data
        for _ in range(n):
            mujoco.mj_step(model, data)
            self._sensors.record(self.truth_sample())

    def _stopped_at_boundary(self) -> None:
        """A long step interrupted at a chunk boundary: the checks of a finished step. A state
        error found is kept (the next step() reports it); the interruption is what is raised."""
        with contextlib.suppress(PhysicallyImpossibleState):
            self._finish_step()

    def set_fault_words(self, words: dict[str, float]) -> None:
        """Write plant-fault words both callback backends read, by name (the names of
        :data:`hurex_mj.plant.layout.FAULT_WORDS`: ``supply_drop`` Pa, ``inlet_stuck_flexor``,
        ``extra_leak_extensor`` m^2, ``cable_slack_flexor`` m ...; 0 = no fault); words not
        named keep their value. Cleared by :meth:`reset`; :mod:`hurex_mj.plant.faults` computes them."""
        unknown = [name for name in words if name not in FAULT_WORDS]
        if unknown:
            raise KeyError(f"no plant-fault word {', '.join(map(repr, unknown))}; the words are {', '.join(FAULT_WORDS)}")
        user = self.data.userdata
        for name, value in words.items():
            user[FAULT_WORDS[name]] = value
        # a slack or broken cable (cable_slack_*, cable_broken_*) changes the cable's truth
        self._cable_faults = any(user[adr] for name, adr in FAULT_WORDS.items() if name.startswith("cable_"))

    # ---- ground truth (the accessors are TwinTruth's) ----
    def truth(self) -> Measurement:
        """The ground truth in the layout of a measurement."""
        t, knee, knee_velocity, hip, f0, f1, p0, p1 = self.truth_sample()
        return Measurement(time=t, knee=knee, knee_velocity=knee_velocity, hip=hip,
                           cable_forces=np.array((f0, f1)), pressures_bar=np.array((p0, p1)))

    def measure(self) -> Measurement:
        """Sensor readings now (noise, quantisation and delay per the SensorSpec)."""
        return self.measure_sample(self.truth_sample())

    def measure_sample(self, truth: tuple) -> Measurement:
        """Sensor readings of `truth`, the :meth:`truth_sample` taken now (for a loop that
        needs both without computing the truth twice)."""
        self._check_no_raw_step()
        self._check_integrity()
        return self._sensors.read(truth)

    def _check_no_raw_step(self) -> None:
        """Flag a raw step that the step count cannot see: a callback run without a step (an
        ``mj_forward`` inside :meth:`callbacks`) counts its timestep ahead, so one raw
        ``mj_step`` after it leaves the count even. Such a step left each PMA's pressure where it
        was, not where the last act_dyn predicted for the timestep now reached: the check the
        next step's control callback makes (``count_step``), made here before a reading."""
        user, act = self.data.userdata, self.data.act
        step = float(self._steps_since_reset())
        for k, adr in enumerate(self.indices.pma_pressure):
            if user[U_PREDICTED_FOR[k]] == step:
                predicted = float(user[U_PREDICTED_PRESSURE[k]])
                if abs(float(act[adr]) - predicted) > 1e-9 * abs(predicted):
                    self._callbacks.step_missed = True  # reported by _check_integrity, also at the next step

    # ---- checks ----
    def _steps_since_reset(self) -> int:
        return int(round((self.data.time - self._time_at_reset) / self.params.timestep))

    def _check_integrity(self) -> None:
        steps = self._steps_since_reset()
        if self._callbacks.step_missed or self._callbacks.steps_seen < steps:
            missing = max(steps - self._callbacks.steps_seen, 1)
            raise RuntimeError(
                f"the twin's model was stepped (at least {missing} time(s)) without its pneumatic callbacks "
                "(MuJoCo would silently use gain 1, bias 0, act_dot 0); step through twin.step(), or call "
                "mujoco.mj_step inside `with twin.callbacks():`")

    def _check_physical(self) -> None:
        """Raise PhysicallyImpossibleState if the state left what the device can do.

        Plain float checks on the hot path; the message is built only on failure.
        """
        d, idx, p = self.data, self.indices, self.params
        p_max = p.supply_pa + p.overpressure_margin_bar * PA_PER_BAR
        lo, hi = CONTRACTION_BOUNDS_M
        contractions = self._contractions(float(d.qpos[idx.knee_qpos]))
        act, force = d.act.tolist(), d.actuator_force
        for k in (0, 1):
            pressure = act[idx.pma_pressure[k]]
            if not 0.0 < pressure <= p_max:  # also false for NaN
                self._raise_impossible(f"PMA {k} pressure {pressure!r} Pa abs is outside (0, {p_max:.0f}] Pa "
                                       f"(vacuum to supply + overpressure_margin_bar = {p.overpressure_margin_bar:g} bar)")
            if not lo <= contractions[k] <= hi:
                self._raise_impossible(f"PMA {k} contraction {contractions[k]!r} m is outside [{lo}, {hi}] m (0-25 %)")
            if force[idx.pma_actuators[k]] > 0.0:
                self._raise_impossible(f"cable {k} pushes with {float(force[idx.pma_actuators[k]])!r} N")
        if not math.isfinite(sum(d.qpos.tolist()) + sum(d.qvel.tolist()) + sum(act)):
            self._raise_impossible(f"non-finite state: qpos {d.qpos}, qvel {d.qvel}, act {d.act}")
        if any(self._warning_counts.tolist()):
            self._raise_impossible(f"MuJoCo warnings {self._warnings()}")

    def _raise_impossible(self, what: str) -> None:
        load = beyond_device(self._callbacks.knee_loads, self.params, self.knee, self.hip)
        what = f"{what}; {load}" if load else what
        self._impossible = PhysicallyImpossibleState(f"at t = {self.time:.4f} s: {what}", time=self.time, reason=what)
        raise self._impossible

    def _warnings(self) -> dict[str, int]:
        numbers = self.data.warning.number
        return {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(numbers) if n}


@contextlib.contextmanager
def _signals_held_to_boundaries() -> Iterator[list[int]]:
    """SIGINT and SIGTERM, where Python handles them, only noted during the block (in the
    list yielded) and delivered to their handlers once it ends: a handler that raises
    (Ctrl-C's KeyboardInterrupt) then never fires inside a physics callback, mid-step. Only
    the main thread handles signals; elsewhere nothing changes."""
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    previous = {}
    for number in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(number)
        if callable(handler):  # SIG_DFL and SIG_IGN act in C (or not at all): left alone
            previous[number] = signal.signal(number, lambda signum, frame: caught.append(signum))
    try:
        yield caught
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(caught):
            signal.raise_signal(number)


def _pair(values) -> tuple:
    """`values` as a tuple of its items; () for what is no ordered sequence (a number, None, a
    string, and a dict or set, whose iteration would give its keys): the caller names it."""
    if isinstance(values, (Mapping, AbstractSet, str, bytes)):
        return ()
    try:
        return tuple(values)
    except TypeError:
        return ()
