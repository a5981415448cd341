"""The twin's parameter vector: every constant the callback bodies read, made in one place.

Both backends run :mod:`hurex_mj.plant.bodies` on this vector (:mod:`hurex_mj.plant.layout`
names its words): the Python backend as a list of floats, the native one from the model's
custom numeric, where :class:`hurex_mj.plant.native.callbacks.NativeCallbacks` writes it.
The hip drive's gains are computed here and nowhere else.
"""

from __future__ import annotations

from typing import Any, Sequence

from hurex_mj.physics.muscle_laws import law_code, resolve_muscle
from hurex_mj.physics.params import TwinParams
from hurex_mj.plant import layout
from hurex_mj.plant.model import KneeIndices
from hurex_mj.plant.valves import ValveBank

#: Bandwidth of the hip drive's residual PD loop, rad/s. The feed-forward is exact up to
#: one step's lag in the actuator force, so the PD only removes drift; with a 1 ms Euler
#: step kv dt = 0.4 keeps it well inside the explicit stability limit (kv dt < 2).
HIP_DRIVE_BANDWIDTH = 200.0
HIP_DRIVE_DAMPING_RATIO = 1.0
#: The hip drive's PD gains, 1/s^2 and 1/s (critically damped at the bandwidth).
HIP_KP = HIP_DRIVE_BANDWIDTH ** 2
HIP_KV = 2.0 * HIP_DRIVE_DAMPING_RATIO * HIP_DRIVE_BANDWIDTH

_ADDRESSES = ("flexor_actuator", "extensor_actuator", "flexor_actadr", "extensor_actadr", "hip_qpos", "knee_qpos",
              "hip_dof", "knee_dof", "hip_actuator", "knee_mass_diag", "hip_mass_diag", "hip_knee_mass")


def valve_words(valves: ValveBank) -> dict[str, float] | None:
    """The valve bank's words of the parameter vector from its record, or None when it has
    none (then only the Python backend can run it)."""
    if not layout.describes(valves, "areas"):
        return None
    try:
        areas, leaks = valves.native_record()
    except AttributeError:  # a wrapper around a bank without a compiled form
        return None
    return {"flexor_area": areas[0], "extensor_area": areas[1], "flexor_leak": leaks[0], "extensor_leak": leaks[1]}


def _probed_valve_words(valves: ValveBank) -> dict[str, float]:
    """A bank without a record: its full-open inlet and always-open exhaust areas, m^2 (what a
    stuck-valve fault word scales)."""
    full = [float(valves.areas(k, 1.0)[0]) for k in (0, 1)]
    leak = [float(valves.areas(k, 0.0)[1]) for k in (0, 1)]
    return {"flexor_area": full[0], "extensor_area": full[1], "flexor_leak": leak[0], "extensor_leak": leak[1]}


def parameter_words(params: TwinParams, valves: ValveBank, hip: Any, knee_loads: Sequence[Any],
                    indices: KneeIndices | None = None, force_min: float = -1.0e5,
                    muscle: Any = "eq10") -> list[float]:
    """The twin's parameter vector; `muscle` is what
    :func:`hurex_mj.physics.muscle_laws.resolve_muscle` takes (a law's name, its parameters, or both).

    Without `indices` (before compiling) the addresses are placeholders: the length is
    what the model must make room for.
    """
    law, law_params = resolve_muscle(muscle)
    air = params.pneumatics()
    header: dict[str, float] = {
        "supply_pa": air.supply_pa, "atmosphere_pa": air.atmosphere_pa, "gamma": air.gamma,
        "gas_constant": air.gas_constant, "temperature": air.temperature, "discharge": air.discharge,
        "critical_ratio": air.critical_ratio, "choked": air.choked, "unchoked": air.unchoked,
        "contraction_at_zero_angle": air.contraction_at_zero_angle, "timestep": float(params.timestep),
        "hip_kp": HIP_KP, "hip_kv": HIP_KV,
        "flexor_coef": -params.pulley_radius, "extensor_coef": params.pulley_radius, "force_min": force_min,
        "muscle": law_code(law), "pressure_offset": layout.ACT_HYSTERESIS + law.states,
        **(valve_words(valves) or _probed_valve_words(valves))}
    if indices is None:
        header.update(dict.fromkeys(_ADDRESSES, -1.0))
    else:
        header.update({
            "flexor_actuator": indices.pma_actuators[0], "extensor_actuator": indices.pma_actuators[1],
            "flexor_actadr": indices.pma_act_adr[0], "extensor_actadr": indices.pma_act_adr[1],
            "hip_qpos": indices.hip_qpos, "knee_qpos": indices.knee_qpos, "hip_dof": indices.hip_dof,
            "knee_dof": indices.knee_dof, "hip_actuator": indices.hip_actuator,
            "knee_mass_diag": indices.knee_mass_diag, "hip_mass_diag": indices.hip_mass_diag,
            "hip_knee_mass": indices.hip_knee_mass})
    return layout.parameter_vector(header, law.words(law_params), layout.hip_record(hip), layout.load_records(knee_loads))


__all__ = ["parameter_words", "valve_words", "HIP_DRIVE_BANDWIDTH", "HIP_DRIVE_DAMPING_RATIO", "HIP_KP", "HIP_KV"]
