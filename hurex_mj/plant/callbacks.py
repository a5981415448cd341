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
from typing import Callable, Iterator, Protocol, Sequence

import mujoco

from hurex_mj.core.units import PA_PER_BAR, PERCENT_PER_M
from hurex_mj.physics import pneumatic_kernel as kernel
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.model import (
    ACT_AIR_IN,
    ACT_AIR_OUT,
    ACT_PRESSURE,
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


class KneeLoad(Protocol):
    """An external torque on the knee (patient, disturbance), N m, positive = flexion."""

    def torque(self, t: float, knee: float, knee_velocity: float) -> float:
        ...


class PneumaticCallbacks:
    """The twin's callbacks, bound to one compiled model.

    The pneumatic constants are the params' :class:`~hurex_mj.physics.params.PneumaticConstants`
    (plain floats); the callbacks touch only floats and the mjData arrays by index.
    """

    def __init__(self, model: mujoco.MjModel, params: TwinParams, indices: KneeIndices,
                 valves: ValveBank, hip: Trajectory, knee_loads: Sequence[KneeLoad] = ()) -> None:
        self.model = model
        self.valves = valves
        self.hip = hip
        self.knee_loads = tuple(knee_loads)
        self._idx = indices
        self._act_to_pma = {int(a): k for k, a in enumerate(indices.pma_actuators)}
        self._air = params.pneumatics()
        self._kp = HIP_DRIVE_BANDWIDTH ** 2
        self._kv = 2.0 * HIP_DRIVE_DAMPING_RATIO * HIP_DRIVE_BANDWIDTH
        #: Step bookkeeping: the control callback runs at the start of every mj_step (and of
        #: every mj_forward). ``steps_seen`` is the number of consecutive timesteps, from
        #: ``time_origin``, at whose start it ran; ``step_missed`` is set when it first runs
        #: at a later timestep than the next expected one, i.e. some step went without the
        #: callbacks. The twin compares both with the simulated time.
        self.time_origin = 0.0
        self.steps_seen = 0
        self.step_missed = False
        self._dt = float(params.timestep)
        #: Per PMA, the pressure (Pa abs) the next Euler step must give, and the time it was
        #: predicted at: a step taken without the callbacks leaves act unchanged (act_dot 0),
        #: which the next step's start sees, even after an mj_forward made with them.
        self._predicted_pressure = [0.0, 0.0]
        self._predicted_for = [-1, -1]  # the step index whose start state was predicted
        self._current_step = -1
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
        if self._depth == 0:
            if not _OPEN:
                _BEFORE_TWINS.clear()
                _BEFORE_TWINS.update(installed_callbacks())
            _OPEN.append(self)
            install_callbacks(self._own())
        self._depth += 1
        try:
            yield self
        finally:
            self._depth -= 1
            if self._depth == 0:
                _OPEN.remove(self)
                install_callbacks(_OPEN[-1]._own() if _OPEN else dict(_BEFORE_TWINS))

    # ---- fall-through for other models ----
    @staticmethod
    def _owner(m: mujoco.MjModel, key: str) -> Callable | None:
        """The callback for a model that is not this twin's: the open twin's it belongs to,
        else the one installed before the first twin (never a chain of twins, which blocks
        closed and reopened out of order would turn into a loop)."""
        for twin in _OPEN:
            if twin.model is m:
                return twin._own()[key]
        return _BEFORE_TWINS.get(key)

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
        pressure = d.act[adr + ACT_PRESSURE]
        contraction = air.contraction_at_zero_angle - d.actuator_length[i]
        inlet_area, exhaust_area = self.valves.areas(pma, d.ctrl[i])
        cf, cr, g, ch, un = air.discharge, air.critical_ratio, air.gamma, air.choked, air.unchoked
        inflow = kernel.mass_flow(inlet_area, air.supply_pa, pressure, cf, cr, g, ch, un) if inlet_area > 0.0 else 0.0
        outflow = kernel.mass_flow(exhaust_area, pressure, air.atmosphere_pa, cf, cr, g, ch, un) if exhaust_area > 0.0 else 0.0
        volume = kernel.volume_m3(contraction)
        volume_rate = -kernel.volume_slope_m2(contraction) * d.actuator_velocity[i]
        rate = kernel.pressure_rate(pressure, volume, volume_rate, inflow - outflow, g, air.gas_constant,
                                    air.temperature)
        act_dot = d.act_dot  # one view of the array for the three writes
        act_dot[adr + ACT_AIR_IN] = inflow
        act_dot[adr + ACT_AIR_OUT] = outflow
        act_dot[adr + ACT_PRESSURE] = rate
        self._predicted_pressure[pma] = pressure + rate * self._dt  # MuJoCo's explicit Euler step of act
        self._predicted_for[pma] = self._current_step + 1
        return 0.0

    def act_gain(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """d(tendon force)/d(P abs), N/Pa: -1/(slope of eq 10), the cable pulls (negative)."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("gain", 1.0, m, d, i)
        c_pct = (self._air.contraction_at_zero_angle - d.actuator_length[i]) * PERCENT_PER_M
        return -1.0 / (PA_PER_BAR * kernel.eq10_slope_bar_per_n(c_pct))

    def act_bias(self, m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
        """Tendon force at P = 0 abs, N; with the gain, force = -(P_gauge_bar - offset)/slope."""
        pma = self._act_to_pma.get(i) if m is self.model else None
        if pma is None:
            return self._other_actuator("bias", 0.0, m, d, i)
        c_pct = (self._air.contraction_at_zero_angle - d.actuator_length[i]) * PERCENT_PER_M
        return (kernel.eq10_offset_bar(c_pct) + self._air.atmosphere_pa / PA_PER_BAR) / kernel.eq10_slope_bar_per_n(c_pct)

    def control(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Hip drive (computed torque) and external knee torques, before the actuation stage."""
        if m is not self.model:
            other = self._owner(m, "control")
            if other is not None:
                other(m, d)
            return
        step = int(round((d.time - self.time_origin) / self._dt))
        self._current_step = step  # read by act_dyn, which runs after this in the same forward
        if step == self.steps_seen:
            self.steps_seen += 1
            # The step that led here ran with this twin's act_dyn iff each PMA's pressure is
            # where that act_dyn's Euler step put it (a step without it leaves act unchanged).
            predicted_for, predicted = self._predicted_for, self._predicted_pressure
            if predicted_for[0] == step or predicted_for[1] == step:
                act, adr = d.act, self._idx.pma_pressure
                for k in (0, 1):
                    if predicted_for[k] == step and abs(act[adr[k]] - predicted[k]) > 1e-9 * abs(predicted[k]):
                        self.step_missed = True
        elif step > self.steps_seen:
            self.step_missed = True
        idx = self._idx
        t = d.time
        knee, knee_vel = d.qpos[idx.knee_qpos], d.qvel[idx.knee_dof]
        knee_torque = 0.0
        for load in self.knee_loads:
            knee_torque += load.torque(t, knee, knee_vel)
        d.qfrc_applied[idx.knee_dof] = knee_torque
        d.ctrl[idx.hip_actuator] = self._hip_torque(d, knee_torque)

    def restart_step_count(self, time: float, steps: int = 0) -> None:
        """Step bookkeeping restarts: `steps` timesteps since `time` are accounted for."""
        self.time_origin = time
        self.steps_seen = steps
        self.step_missed = False
        self._predicted_for = [-1, -1]

    def _hip_torque(self, d: mujoco.MjData, knee_torque: float) -> float:
        """Torque that gives the hip the commanded acceleration, N m.

        M [a_h, a_k]^T = f + [tau_h, 0]^T with f the bias, passive, applied, constraint and
        actuator forces; the actuator and constraint forces are the previous step's (they
        are computed after this callback), a one-step lag that the PD absorbs.
        """
        idx = self._idx
        angle, velocity, acceleration = self.hip.state(d.time)
        hip_cmd = (acceleration + self._kv * (velocity - d.qvel[idx.hip_dof])
                   + self._kp * (angle - d.qpos[idx.hip_qpos]))
        k, h = idx.knee_dof, idx.hip_dof
        f_knee = (d.qfrc_passive[k] - d.qfrc_bias[k] + knee_torque + d.qfrc_actuator[k]
                  + d.qfrc_constraint[k])
        f_hip = d.qfrc_passive[h] - d.qfrc_bias[h]
        m_hh, m_kk, m_hk = d.M[idx.hip_mass_diag], d.M[idx.knee_mass_diag], d.M[idx.hip_knee_mass]
        knee_acc = (f_knee - m_hk * hip_cmd) / m_kk
        return m_hh * hip_cmd + m_hk * knee_acc - f_hip
