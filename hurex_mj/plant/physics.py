"""KneePhysics: the dm_control Physics of the knee, with named ground-truth accessors.

:class:`~hurex_mj.plant.twin.KneeTwin` and the dm_env environment read the state through
these accessors; the addresses behind them are resolved by name once
(:func:`hurex_mj.plant.model.resolve_indices`), never hard-coded. Units: rad, rad/s,
Pa absolute, kg.

Cable tensions are not offered here: MuJoCo's ``actuator_force`` is only right after a
step with the twin's callbacks; :attr:`KneeTwin.cable_forces` derives them from the state.
"""

from __future__ import annotations

import functools

import numpy as np
from dm_control import mjcf

from hurex_mj.plant.model import KneeIndices, resolve_indices


class KneePhysics(mjcf.Physics):
    """dm_control Physics of the knee with named accessors (ground truth)."""

    @functools.cached_property
    def indices(self) -> KneeIndices:
        """Addresses of the named joints, actuators and states of this model."""
        return resolve_indices(self.model.ptr)

    def knee_angle(self) -> float:
        """theta_k, rad (+ = flexion)."""
        return float(self.data.ptr.qpos[self.indices.knee_qpos])

    def knee_velocity(self) -> float:
        """theta_k-dot, rad/s."""
        return float(self.data.ptr.qvel[self.indices.knee_dof])

    def hip_angle(self) -> float:
        """theta_h, rad (+ = extension)."""
        return float(self.data.ptr.qpos[self.indices.hip_qpos])

    def hip_velocity(self) -> float:
        """theta_h-dot, rad/s."""
        return float(self.data.ptr.qvel[self.indices.hip_dof])

    def pressures_pa(self) -> np.ndarray:
        """PMA pressures (flexor, extensor), Pa absolute."""
        act = self.data.ptr.act
        return np.array([act[k] for k in self.indices.pma_pressure])

    def air_in_kg(self) -> np.ndarray:
        """Air drawn from the supply by each PMA since reset, kg (net of back-flow)."""
        act = self.data.ptr.act
        return np.array([act[k] for k in self.indices.pma_air_in])

    def air_out_kg(self) -> np.ndarray:
        """Air vented to atmosphere by each PMA since reset, kg."""
        act = self.data.ptr.act
        return np.array([act[k] for k in self.indices.pma_air_out])

    def duties(self) -> np.ndarray:
        """The valve duties being applied (ctrl of the two PMA actuators)."""
        ctrl = self.data.ptr.ctrl
        return np.array([ctrl[a] for a in self.indices.pma_actuators])
