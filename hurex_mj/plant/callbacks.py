"""MuJoCo callbacks that put the pneumatics and the hip drive inside ``mj_step``.

Per PMA actuator (state ``act = [air from supply kg, air to exhaust kg, pressure Pa abs]``):

- ``mjcb_act_dyn`` writes ``act_dot``: the inlet and exhaust mass flows of eq 7 and the
  pressure rate of eq 8 with V, V-dot from eqs 9 and 14;
- ``mjcb_act_gain`` / ``mjcb_act_bias`` make the tendon force ``gain * P + bias``, the
  inverse of eq 10 (linear in P); the actuator's ``forcerange`` [-1e5, 0] N removes any
  pushing part, so a cable below its zero-force pressure is slack.

``mjcb_control`` writes the hip drive torque that makes the hip follow the prescribed
theta_h(t) (computed torque plus a stiff PD on the residual), and the external knee
torques (patient, disturbances) into ``qfrc_applied`` of the knee dof, which it owns:
a value written there by hand is overwritten; add knee torques as ``knee_loads``.

Callbacks are process-wide C globals. They are installed only after compiling (MuJoCo
#1014: compiling with a Python callback installed fails), only for the duration of a
``with callbacks.installed():`` block, and restore the previous ones on exit or on an
exception. For any model other than this twin's they behave as if not installed (they
hand over to the previously installed callback or MuJoCo's default). The physics in
them is :mod:`hurex_mj.plant.bodies` (the copy :mod:`hurex_mj.plant.law_bodies` makes for the
registered muscle laws), the functions the native backend compiles.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
from typing import Any, Callable, Iterator, Protocol, Sequence

import mujoco

from hurex_mj.physics.muscle_laws import registered_laws
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.law_bodies import bodies_for
from hurex_mj.plant.layout import (
    U_CURRENT_STEP,
    U_PREDICTED_FOR,
    U_PREDICTED_PRESSURE,
    U_STEP_MISSED,
    U_STEPS_SEEN,
    U_TIME_ORIGIN,
)
from hurex_mj.plant.model import KneeIndices, install_callbacks, installed_callbacks
from hurex_mj.plant.parameters import parameter_words, valve_words
from hurex_mj.plant.valves import ValveBank

#: MuJoCo's callbacks are process-wide, so which twin's are installed is process-wide state
#: too: the twins whose ``installed()`` block is open (innermost last), and the callbacks
#: that were installed before the first of them.
_OPEN: list["PneumaticCallbacks"] = []
_BEFORE_TWINS: dict[str, Callable | None] = {}


def foreign_callbacks_open() -> bool:
    """Whether callbacks other than compiled ones are in play: the user's own (installed
    before the first open twin) or an open Python-backend twin's."""
    return any(cb is not None for cb in _BEFORE_TWINS.values()) or any(t.backend != "native" for t in _OPEN)


class KneeLoad(Protocol):
    """An external torque on the knee (patient, disturbance), N m, positive = flexion."""

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        ...


class PneumaticCallbacks:
    """The twin's callbacks, bound to one compiled model (the Python backend).

    The physics is :mod:`hurex_mj.plant.bodies` run on the twin's parameter vector
    (:mod:`hurex_mj.plant.parameters`, held as a list of Python floats: indexing one is
    cheaper than indexing a numpy array) and the mjData's numpy views.
    """

    backend = "python"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: TwinParams, indices: KneeIndices,
                 valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad] = (),
                 muscle: Any = "eq10") -> None:
        self.model = model
        self.data = data
        self.valves = valves
        self.hip = hip
        self.knee_loads = tuple(knee_loads)
        #: The muscle law (what :func:`hurex_mj.physics.muscle_laws.resolve_muscle` takes).
        self.muscle = muscle
        #: The bodies for the registered laws (this twin's law code picks its own).
        self._bodies = bodies_for(registered_laws())
        self._act_to_pma = {int(a): k for k, a in enumerate(indices.pma_actuators)}
        self._knee_qpos, self._knee_dof = indices.knee_qpos, indices.knee_dof
        force_min = float(model.actuator_forcerange[indices.pma_actuators[0], 0])
        #: The parameter vector the bodies read (the one the native backend writes into the model).
        self.words = parameter_words(params, valves, hip, knee_loads, indices, force_min, muscle)
        self._p = [float(w) for w in self.words]
        #: Whether the valve bank is the proportional one described in the words (else its areas() runs).
        self._valve_record = valve_words(valves) is not None
        self._depth = 0

    # ---- install / restore ----
    def _own(self) -> dict[str, Callable]:
        return {"dyn": self.act_dyn, "gain": self.act_gain, "bias": self.act_bias, "control": self.control}

    @contextlib.contextmanager
    def installed(self) -> Iterator["PneumaticCallbacks"]:
        """Install the callbacks for the block; restore the previous ones afterwards.

        Re-entrant: a nested block keeps the outer installation. Blocks of several twins
        may close in any order: on leaving, the innermost twin still open is installed, or
        when none is, the callbacks that were installed before the first twin's block.
        """
        self.open()
        try:
            yield self
        finally:
            self.close()

    def open(self) -> None:
        """Enter an ``installed()`` block without the context manager (for hot loops: pair
        every open() with a close(), in a ``finally``)."""
        if self._depth == 0:
            if not _OPEN:
                _BEFORE_TWINS.clear()
                _BEFORE_TWINS.update(installed_callbacks())
            _OPEN.append(self)
            install_callbacks(self._own())
        self._depth += 1

    def close(self) -> None:
        """Leave the block entered by :meth:`open`."""
        self._depth -= 1
        if self._depth == 0:
            _OPEN.remove(self)
            install_callbacks(_OPEN[-1]._own() if _OPEN else dict(_BEFORE_TWINS))

    def is_open(self) -> bool:
        """Whether this twin's ``installed()`` block is open (its callbacks are in place)."""
        return self._depth > 0

    # ---- fall-through for other models ----
    @staticmethod
    def _owner(m: mujoco.MjModel, key: str) -> Callable | None:
        """The callback for a model that is not this twin's: the open twin's it belongs to,
        else the one installed before the first twin (never a chain of twins, which blocks
        closed and reopened out of order would turn into a loop)."""
        for twin in _OPEN:
            if twin.model is m:
                return twin._callable(key)
        before = _BEFORE_TWINS.get(key)
        if isinstance(before, ctypes._CFuncPtr):  # a native callback takes the structs' addresses
            return functools.partial(_call_native, before)
        return before

    def _callable(self, key: str) -> Callable:
        """This twin's callback `key` as a Python callable taking (model, data[, index])."""
        return self._own()[key]

    def _other_actuator(self, key: str, default: float, m, d, i):
        other = self._owner(m, key)
        return other(m, d, i) if other is not None else default

    # ---- the physics: the bodies of hurex_mj.plant.bodies, as the native backend compiles them ----
    def act_dyn(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Write act_dot of PMA actuator i: [inlet kg/s, exhaust kg/s, law states, dP/dt Pa/s]."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("dyn", 0.0, m, d, i)
        if self._valve_record:
            self._bodies.pma_dyn(self._p, pma, i, d.act, d.act_dot, d.ctrl, d.userdata, d.actuator_length,
                           d.actuator_velocity)
        else:  # a bank without a record answers its areas itself
            inlet_area, exhaust_area = self.valves.areas(pma, d.ctrl[i])
            self._bodies.pma_rates(self._p, pma, i, inlet_area, exhaust_area, d.act, d.act_dot, d.userdata,
                             d.actuator_length, d.actuator_velocity)
        return 0.0

    def act_gain(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """d(tendon force)/d(P abs), N/Pa: the cable pulls (negative)."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("gain", 1.0, m, d, i)
        return self._bodies.tendon_gain(self._p, pma, i, d.act, d.userdata, d.actuator_length)

    def act_bias(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Tendon force at P = 0 abs, N."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("bias", 0.0, m, d, i)
        return self._bodies.tendon_bias(self._p, pma, i, d.act, d.userdata, d.actuator_length)

    def control(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Step bookkeeping, then the external knee torques and the hip drive (computed torque),
        before the actuation stage; the hip and the loads are the Python objects' answers."""
        if m is not self.model:
            other = self._owner(m, "control")
            if other is not None:
                other(m, d)
            return
        p, t, bodies = self._p, d.time, self._bodies
        bodies.count_step(p, t, d.act, d.userdata)
        knee, knee_vel = d.qpos[self._knee_qpos], d.qvel[self._knee_dof]
        knee_torque = 0.0
        for load in self.knee_loads:
            knee_torque += load.torque(t, knee, knee_vel)
        angle, velocity, acceleration = self.hip.state(t)
        bodies.drive(p, angle, velocity, acceleration, knee_torque, d.qpos, d.qvel, d.act, d.actuator_length,
                     d.userdata, d.qfrc_passive, d.qfrc_bias, d.M, d.qfrc_applied, d.ctrl)

    @property
    def steps_seen(self) -> int:
        """Consecutive timesteps since the time origin that ran with the callbacks."""
        return int(self.data.userdata[U_STEPS_SEEN])

    @property
    def step_missed(self) -> bool:
        """Whether a step since the time origin ran without the callbacks."""
        return bool(self.data.userdata[U_STEP_MISSED])

    @step_missed.setter
    def step_missed(self, missed: bool) -> None:
        self.data.userdata[U_STEP_MISSED] = 1.0 if missed else 0.0

    def restart_step_count(self, time: float, steps: int = 0) -> None:
        """Step bookkeeping restarts: `steps` timesteps since `time` are accounted for."""
        restart_step_count(self.data, time, steps)


def _call_native(pointer, m: mujoco.MjModel, d: mujoco.MjData, *index: int):
    return pointer(int(m._address), int(d._address), *index)


def restart_step_count(data: mujoco.MjData, time: float, steps: int = 0) -> None:
    """Restart the step bookkeeping of `data`: `steps` timesteps since `time` are accounted for."""
    user = data.userdata
    user[U_TIME_ORIGIN] = time
    user[U_STEPS_SEEN] = float(steps)
    user[U_STEP_MISSED] = 0.0
    user[U_CURRENT_STEP] = -1.0
    for k in (0, 1):
        user[U_PREDICTED_FOR[k]] = -1.0
        user[U_PREDICTED_PRESSURE[k]] = 0.0
