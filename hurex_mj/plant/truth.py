"""TwinTruth: the ground-truth accessors of :class:`hurex_mj.plant.twin.KneeTwin` (floats and small arrays).

A mixin: it reads the twin's ``data``, ``indices``, ``physics``, ``params``, ``muscle_law``, ``muscle``
and cable-fault state, and computes every quantity with the same operations whether
it is asked as one float tuple (:meth:`truth_sample`, the hot path) or as arrays.
"""

from __future__ import annotations

import numpy as np

from hurex_mj.core.units import PA_PER_BAR
from hurex_mj.plant.hip import Trajectory
from hurex_mj.plant.layout import U_CABLE_BROKEN, U_CABLE_SLACK


class TwinTruth:
    """Ground truth of a KneeTwin (see its module docstring for the table of attributes)."""

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def knee(self) -> float:
        return self.physics.knee_angle()

    @property
    def knee_velocity(self) -> float:
        return self.physics.knee_velocity()

    @property
    def hip(self) -> float:
        return self.physics.hip_angle()

    @property
    def hip_velocity(self) -> float:
        return self.physics.hip_velocity()

    @property
    def pressures_pa(self) -> np.ndarray:
        return self.physics.pressures_pa()

    @property
    def pressures_bar(self) -> np.ndarray:
        sample = self.truth_sample()
        return np.array((sample[6], sample[7]))

    @property
    def cable_forces(self) -> np.ndarray:
        """Cable tensions, N: the muscle law's force at the current pressures and contractions.

        The same law the actuator callbacks apply, evaluated from the state rather than read
        from ``actuator_force``, so it stays right after an ``mj_forward`` made without the
        callbacks (which would leave MuJoCo's default gain 1 in ``actuator_force``).
        """
        sample = self.truth_sample()
        return np.array((sample[4], sample[5]))

    @property
    def contractions(self) -> np.ndarray:
        """PMA contractions, m, eq 14 at the current knee angle.

        From qpos rather than ``actuator_length``: after ``mj_step`` the latter still
        holds the lengths at the start of the step (MuJoCo computes them before it
        integrates), one timestep behind the pressures in ``act``.
        """
        return np.array(self._contractions(float(self.data.qpos[self.indices.knee_qpos])))

    def _contractions(self, knee: float) -> tuple[float, float]:
        """Eq 14 in floats, the operations of :func:`hurex_mj.physics.pma.contraction_from_knee`."""
        initial, radius, offset = self._eq14
        return initial + radius * (knee + offset), initial + radius * (offset - knee)

    def truth_sample(self) -> tuple[float, float, float, float, float, float, float, float]:
        """The ground truth as plain floats, cheaply: (time s, knee rad, knee velocity rad/s,
        hip rad, cable forces N (flexor, extensor), pressures bar gauge (flexor, extensor))."""
        d, idx = self.data, self.indices
        knee = float(d.qpos[idx.knee_qpos])
        c0, c1 = self._contractions(knee)
        act, atmosphere = d.act, self.params.atmosphere_pa
        p0 = (float(act[idx.pma_pressure[0]]) - atmosphere) / PA_PER_BAR
        p1 = (float(act[idx.pma_pressure[1]]) - atmosphere) / PA_PER_BAR
        if self._cable_faults:  # slack cables sit more contracted, broken ones carry nothing
            user = d.userdata
            c0, c1 = c0 + float(user[U_CABLE_SLACK[0]]), c1 + float(user[U_CABLE_SLACK[1]])
            broken = (user[U_CABLE_BROKEN[0]] != 0.0, user[U_CABLE_BROKEN[1]] != 0.0)
        else:
            broken = (False, False)
        force, params = self.muscle_law.force, self.muscle
        f0 = force(params, c0, p0, tuple(float(act[j]) for j in idx.pma_hysteresis[0]))
        f1 = force(params, c1, p1, tuple(float(act[j]) for j in idx.pma_hysteresis[1]))
        if broken[0]:
            f0 = 0.0
        if broken[1]:
            f1 = 0.0
        return (float(d.time), knee, float(d.qvel[idx.knee_dof]), float(d.qpos[idx.hip_qpos]), f0, f1, p0, p1)

    @property
    def hysteresis_states(self) -> np.ndarray:
        """The physical muscle's Maxwell-slip states per PMA, shape (2, 3) in [-1, 1]
        (:mod:`hurex_mj.physics.mckibben`); shape (2, 0) with eq 10."""
        act, states = self.data.act, self.indices.pma_hysteresis
        return np.array([[act[j] for j in states[0]], [act[j] for j in states[1]]]).reshape(2, len(states[0]))

    @property
    def duties(self) -> np.ndarray:
        """The duties being applied (after clipping)."""
        return self.physics.duties()

    @property
    def air_used_per_pma(self) -> np.ndarray:
        """Air drawn from the supply by each PMA since reset, kg (net of back-flow)."""
        return self.physics.air_in_kg()

    @property
    def air_used(self) -> float:
        """Air drawn from the supply since reset, kg."""
        act, (a0, a1) = self.data.act, self.indices.pma_air_in
        return float(act[a0]) + float(act[a1])

    @property
    def air_exhausted_per_pma(self) -> np.ndarray:
        """Air vented to atmosphere by each PMA since reset, kg."""
        return self.physics.air_out_kg()

    @property
    def air_exhausted(self) -> float:
        return float(self.air_exhausted_per_pma.sum())

    @property
    def hip_trajectory(self) -> Trajectory:
        return self._callbacks.hip

