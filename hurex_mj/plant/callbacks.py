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
hand over to the previously installed callback or MuJoCo's default). The math in them
is plain float arithmetic calling :mod:`hurex_mj.physics.pneumatic_kernel`.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
from typing import Callable, Iterator, Protocol, Sequence

import mujoco

from hurex_mj.core.units import PERCENT_PER_M
from hurex_mj.physics import mckibben
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.mckibben import McKibbenParams
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.layout import (
    U_CABLE_BROKEN,
    U_CABLE_SLACK,
    U_CURRENT_STEP,
    U_EXHAUST_STUCK,
    U_EXTRA_LEAK,
    U_INLET_STUCK,
    U_PREDICTED_FOR,
    U_PREDICTED_PRESSURE,
    U_STEP_MISSED,
    U_STEPS_SEEN,
    U_SUPPLY_DROP,
    U_TIME_ORIGIN,
)
from hurex_mj.plant.model import (
    ACT_AIR_IN,
    ACT_AIR_OUT,
    ACT_HYSTERESIS,
    KneeIndices,
    install_callbacks,
    installed_callbacks,
)
from hurex_mj.plant.valves import ValveBank

#: Bandwidth of the hip drive's residual PD loop, rad/s. The feed-forward is exact up to
#: one step's lag in the actuator force, so the PD only removes drift; with a 1 ms Euler
#: step kv dt = 0.4 keeps it well inside the explicit stability limit (kv dt < 2).
HIP_DRIVE_BANDWIDTH = 200.0
HIP_DRIVE_DAMPING_RATIO = 1.0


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
    """The twin's callbacks, bound to one compiled model.

    The pneumatic constants are the params' :class:`~hurex_mj.physics.params.PneumaticConstants`
    (plain floats); the callbacks touch only floats and the mjData arrays by index.
    """

    backend = "python"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: TwinParams, indices: KneeIndices,
                 valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad] = (),
                 muscle: McKibbenParams | None = None) -> None:
        self.model = model
        self.data = data
        self.valves = valves
        self.hip = hip
        self.knee_loads = tuple(knee_loads)
        self._idx = indices
        self._act_to_pma = {int(a): k for k, a in enumerate(indices.pma_actuators)}
        self._air = params.pneumatics()
        self._kp = HIP_DRIVE_BANDWIDTH ** 2
        self._kv = 2.0 * HIP_DRIVE_DAMPING_RATIO * HIP_DRIVE_BANDWIDTH
        self._dt = float(params.timestep)
        self._coefs = (-params.pulley_radius, params.pulley_radius)  # tendon coefficients on the knee, m
        self._force_min = float(model.actuator_forcerange[indices.pma_actuators[0], 0])
        #: The physical muscle (None: eq 10) and the offset of the pressure in a PMA's act.
        self.muscle = muscle
        self._pressure_offset = indices.pma_pressure[0] - indices.pma_act_adr[0]
        if muscle is not None:
            self._gain_args, self._bias_args = muscle.gain_args(), muscle.bias_args()
        # Full-open valve area and the always-open leak per PMA, m^2 (for stuck-valve faults).
        self._full_area = tuple(float(valves.areas(k, 1.0)[0]) for k in (0, 1))
        self._leak_area = tuple(float(valves.areas(k, 0.0)[1]) for k in (0, 1))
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

    # ---- the physics ----
    def act_dyn(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Write act_dot of PMA actuator i: [inlet kg/s, exhaust kg/s, dP/dt Pa/s]."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("dyn", 0.0, m, d, i)
        adr = self._idx.pma_act_adr[pma]
        air = self._air
        pressure = d.act[adr + self._pressure_offset]
        user = d.userdata
        contraction = air.contraction_at_zero_angle - d.actuator_length[i] + user[U_CABLE_SLACK[pma]]
        inlet_area, exhaust_area = self.valves.areas(pma, d.ctrl[i])
        stuck = user[U_INLET_STUCK[pma]]
        if stuck != 0.0:  # the inlet spool holds its stuck opening whatever the duty
            inlet_area = (stuck - 1.0) * self._full_area[pma]
        stuck = user[U_EXHAUST_STUCK[pma]]
        if stuck != 0.0:
            exhaust_area = self._leak_area[pma] + (stuck - 1.0) * self._full_area[pma]
        exhaust_area = exhaust_area + user[U_EXTRA_LEAK[pma]]
        supply = air.supply_pa - user[U_SUPPLY_DROP]
        cf, cr, g, ch, un = air.discharge, air.critical_ratio, air.gamma, air.choked, air.unchoked
        inflow = kernel.mass_flow(inlet_area, supply, pressure, cf, cr, g, ch, un) if inlet_area > 0.0 else 0.0
        outflow = kernel.mass_flow(exhaust_area, pressure, air.atmosphere_pa, cf, cr, g, ch, un) if exhaust_area > 0.0 else 0.0
        volume = kernel.volume_m3(contraction)
        volume_rate = -kernel.volume_slope_m2(contraction) * d.actuator_velocity[i]
        rate = kernel.pressure_rate(pressure, volume, volume_rate, inflow - outflow, g, air.gas_constant,
                                    air.temperature)
        act_dot = d.act_dot  # one view of the array for the three writes
        act_dot[adr + ACT_AIR_IN] = inflow
        act_dot[adr + ACT_AIR_OUT] = outflow
        act_dot[adr + self._pressure_offset] = rate
        if self.muscle is not None:  # Maxwell-slip states follow the contraction rate (ratio per s)
            ratio_rate = -d.actuator_velocity[i] / self.muscle.rest_length
            act, slips = d.act, self.muscle.slips
            for j in range(mckibben.ELEMENTS):
                act_dot[adr + ACT_HYSTERESIS + j] = mckibben.maxwell_slip_rate(act[adr + ACT_HYSTERESIS + j],
                                                                               ratio_rate, slips[j])
        user[U_PREDICTED_PRESSURE[pma]] = pressure + rate * self._dt  # MuJoCo's explicit Euler step of act
        user[U_PREDICTED_FOR[pma]] = user[U_CURRENT_STEP] + 1.0
        return 0.0

    def act_gain(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """d(tendon force)/d(P abs), N/Pa: -1/(slope of eq 10), the cable pulls (negative)."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("gain", 1.0, m, d, i)
        user = d.userdata
        if user[U_CABLE_BROKEN[pma]] != 0.0:
            return 0.0
        if self.muscle is not None:
            return self._physical(d, i, pma)[0]
        return kernel.actuator_gain((self._air.contraction_at_zero_angle - d.actuator_length[i]
                                     + user[U_CABLE_SLACK[pma]]) * PERCENT_PER_M)

    def act_bias(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Tendon force at P = 0 abs, N; with the gain, force = -(P_gauge_bar - offset)/slope."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("bias", 0.0, m, d, i)
        user = d.userdata
        if user[U_CABLE_BROKEN[pma]] != 0.0:
            return 0.0
        if self.muscle is not None:
            return self._physical(d, i, pma)[1]
        c_pct = (self._air.contraction_at_zero_angle - d.actuator_length[i] + user[U_CABLE_SLACK[pma]]) * PERCENT_PER_M
        return kernel.actuator_bias(c_pct, self._air.atmosphere_pa)

    def _physical(self, d: mujoco.MjData, i: int, pma: int) -> tuple[float, float]:
        """(gain N/Pa abs, bias N) of the physical muscle's tendon force: the pull is
        g (P - atmosphere) + b (McKibben law at the hysteresis state), the tendon force its negative."""
        contraction = self._air.contraction_at_zero_angle - d.actuator_length[i] + d.userdata[U_CABLE_SLACK[pma]]
        adr, act = self._idx.pma_act_adr[pma] + ACT_HYSTERESIS, d.act
        w0, w1, w2 = act[adr], act[adr + 1], act[adr + 2]
        g = mckibben.gain(contraction, w0, w1, w2, *self._gain_args)
        b = mckibben.bias(contraction, w0, w1, w2, *self._bias_args)
        return -g, g * self._air.atmosphere_pa - b

    def control(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Hip drive (computed torque) and external knee torques, before the actuation stage."""
        if m is not self.model:
            other = self._owner(m, "control")
            if other is not None:
                other(m, d)
            return
        self._count_step(d)
        idx = self._idx
        t = d.time
        knee, knee_vel = d.qpos[idx.knee_qpos], d.qvel[idx.knee_dof]
        knee_torque = 0.0
        for load in self.knee_loads:
            knee_torque += load.torque(t, knee, knee_vel)
        d.qfrc_applied[idx.knee_dof] = knee_torque
        d.ctrl[idx.hip_actuator] = self._hip_torque(d, knee_torque)

    def _count_step(self, d: mujoco.MjData) -> None:
        """Step bookkeeping (in ``d.userdata``, see :mod:`hurex_mj.plant.layout`).

        The control callback runs at the start of every mj_step (and every mj_forward).
        ``steps_seen`` counts the consecutive timesteps from the time origin at whose start
        it ran; ``step_missed`` is set when it first runs at a later timestep than the next
        expected one, or when a PMA's pressure is not where the previous step's act_dyn said
        its Euler step would put it (a step without the callbacks leaves act unchanged).
        """
        user = d.userdata
        step = float(round((d.time - user[U_TIME_ORIGIN]) / self._dt))
        user[U_CURRENT_STEP] = step  # read by act_dyn, which runs after this in the same forward
        seen = user[U_STEPS_SEEN]
        if step == seen:
            user[U_STEPS_SEEN] = seen + 1.0
            act, adr = d.act, self._idx.pma_pressure
            for k in (0, 1):
                if user[U_PREDICTED_FOR[k]] == step:
                    predicted = user[U_PREDICTED_PRESSURE[k]]
                    if abs(act[adr[k]] - predicted) > 1e-9 * abs(predicted):
                        user[U_STEP_MISSED] = 1.0
        elif step > seen:
            user[U_STEP_MISSED] = 1.0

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

    def _hip_torque(self, d: mujoco.MjData, knee_torque: float) -> float:
        """Torque that gives the hip the commanded acceleration, N m.

        M [a_h, a_k]^T = f + [tau_h, 0]^T with f the bias, passive, applied and cable forces,
        all from the current state (the cable force law evaluated here, since MuJoCo computes
        ``qfrc_actuator`` after this callback), so a step depends on the state alone; the
        knee's joint-limit reaction is left to the PD.
        """
        idx, air = self._idx, self._air
        angle, velocity, acceleration = self.hip.state(d.time)
        hip_cmd = (acceleration + self._kv * (velocity - d.qvel[idx.hip_dof])
                   + self._kp * (angle - d.qpos[idx.hip_qpos]))
        cable_torque = 0.0
        user = d.userdata
        for k, act_id in enumerate(idx.pma_actuators):
            if user[U_CABLE_BROKEN[k]] != 0.0:
                continue
            pressure = d.act[idx.pma_pressure[k]]
            if self.muscle is None:
                c_pct = (air.contraction_at_zero_angle - d.actuator_length[act_id] + user[U_CABLE_SLACK[k]]) * PERCENT_PER_M
                force = kernel.actuator_force(c_pct, pressure, air.atmosphere_pa, self._force_min)
            else:
                force = kernel.tendon_force(*self._physical(d, act_id, k), pressure, self._force_min)
            cable_torque += self._coefs[k] * force
        k, h = idx.knee_dof, idx.hip_dof
        f_knee = d.qfrc_passive[k] - d.qfrc_bias[k] + knee_torque + cable_torque
        f_hip = d.qfrc_passive[h] - d.qfrc_bias[h]
        m_hh, m_kk, m_hk = d.M[idx.hip_mass_diag], d.M[idx.knee_mass_diag], d.M[idx.hip_knee_mass]
        knee_acc = (f_knee - m_hk * hip_cmd) / m_kk
        return m_hh * hip_cmd + m_hk * knee_acc - f_hip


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
