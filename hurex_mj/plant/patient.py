"""A human knee inside the exoskeleton, as a knee load the controllers do not know about.

``PatientKnee`` is a :class:`hurex_mj.plant.callbacks.KneeLoad`: ``KneeTwin(knee_loads=[patient])``.
Its torque (N m, + = flexion, theta in rad with + = flexion, 0 = straight knee) is

    tau = -k (theta - theta_rest) - c theta_dot                  passive tissue, linear range
          + A_ext exp(-theta / s_ext)                            extension end stop (hyperextension)
          - A_flex exp((theta - theta_flex) / s_flex)            flexion end stop
          + spastic catch (velocity-dependent, above a threshold) + torque pulses

| parameter | default | unit | source / status |
|---|---|---|---|
| `stiffness` k | 2.0 | N m/rad | assumption: order of the mid-range passive knee stiffness of relaxed adults (a few N m/rad; cf. Riener & Edrich 1999, J Biomech 32:539) |
| `rest_angle` theta_rest | 0.35 | rad | assumption: relaxed knee rests flexed about 20 deg |
| `damping` c | 0.3 | N m s/rad | assumption: passive knee damping, tenths of N m s/rad |
| `extension_stop_torque` A_ext | 1.0 | N m | assumption: double-exponential end-range form of Riener & Edrich (1999), coefficients not theirs |
| `extension_stop_scale` s_ext | 0.08 | rad | assumption (stiffens within ~5 deg of full extension) |
| `flexion_stop_angle` theta_flex | 2.1 | rad | assumption (about 120 deg) |
| `flexion_stop_torque` A_flex | 1.0 | N m | assumption |
| `flexion_stop_scale` s_flex | 0.15 | rad | assumption |
| `spasticity` | None | - | :class:`hurex_mj.plant.disturbances.Spasticity`: velocity-dependent resistance above a threshold speed, the clinical definition of spasticity (Lance 1980) |
| `pulses` | () | - | :class:`hurex_mj.plant.disturbances.TorquePulse` s: voluntary or involuntary (spasm) torques |

Every number is a stated assumption; scenarios set them explicitly. The model is frozen
and stateless; its ``torque`` evaluates its record (:mod:`hurex_mj.plant.records`), the
code the compiled callbacks run inside MuJoCo's step.

:meth:`PatientKnee.cable_torque_needed` is the cable torque that holds the knee still
against the patient and gravity; :func:`beyond_device` names a patient that needs more
than the device can hold (the twin adds it to a PhysicallyImpossibleState, the scenario
loader refuses such a patient on the reference's path before a run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

from hurex_mj.core.fields import Field, check_declared, declare
from hurex_mj.physics.params import TwinParams
from hurex_mj.physics.statics import cable_torque_limits
from hurex_mj.plant import layout
from hurex_mj.plant.disturbances import Spasticity, TorquePulse
from hurex_mj.plant.records import RecordedLoad, own_record, patient_passive_torque

_ASSUMED = "assumption (module docstring)"


@dataclass(frozen=True)
class PatientKnee(RecordedLoad):
    """Passive knee tissue, end stops, an optional spastic catch and torque pulses (see module doc)."""

    stiffness: float = declare(2.0, Field("N m/rad", 0.0, 500.0, _ASSUMED), "passive tissue stiffness k")
    rest_angle: float = declare(0.35, Field("rad", -0.5, 2.5, _ASSUMED), "relaxed rest angle (flexion)")
    damping: float = declare(0.3, Field("N m s/rad", 0.0, 50.0, _ASSUMED), "passive damping c")
    extension_stop_torque: float = declare(1.0, Field("N m", 0.0, 100.0, _ASSUMED), "A_ext, hyperextension stop")
    extension_stop_scale: float = declare(0.08, Field("rad", 0.0, 1.0, _ASSUMED, low_open=True),
                                          "s_ext, how fast the extension stop stiffens")
    flexion_stop_angle: float = declare(2.1, Field("rad", 0.5, 3.0, _ASSUMED), "theta_flex, where the flexion stop acts")
    flexion_stop_torque: float = declare(1.0, Field("N m", 0.0, 100.0, _ASSUMED), "A_flex, flexion stop")
    flexion_stop_scale: float = declare(0.15, Field("rad", 0.0, 1.0, _ASSUMED, low_open=True),
                                        "s_flex, how fast the flexion stop stiffens")
    spasticity: Spasticity | None = None
    pulses: tuple[TorquePulse, ...] = ()

    def __post_init__(self) -> None:
        check_declared(self)
        object.__setattr__(self, "pulses", tuple(self.pulses))

    def passive_torque(self, knee: float, knee_velocity: float) -> float:
        """Tissue torque without spasticity or pulses, N m."""
        return patient_passive_torque(own_record(self), 1, knee, knee_velocity)

    def cable_torque_needed(self, plant: TwinParams, knee: float, hip: float) -> float:
        """The cable torque that holds the knee still at `knee` rad (hip at `hip` rad) against
        gravity and this patient's passive torque, N m (+ = flexion)."""
        return plant.gravity_coefficient * math.sin(knee + hip) - self.passive_torque(knee, 0.0)

    def native_record(self) -> tuple[float, ...]:
        """This load's record (:mod:`hurex_mj.plant.records`), which ``torque`` evaluates."""
        spastic = self.spasticity
        record = [layout.LOAD_PATIENT, self.stiffness, self.rest_angle, self.damping, self.extension_stop_torque,
                  self.extension_stop_scale, self.flexion_stop_angle, self.flexion_stop_torque,
                  self.flexion_stop_scale, 0.0 if spastic is None else 1.0,
                  0.0 if spastic is None else spastic.gain, 0.0 if spastic is None else spastic.threshold,
                  len(self.pulses)]
        for pulse in self.pulses:
            record.extend(layout.pulse_record(pulse.start, pulse.duration, pulse.peak, pulse.shape))
        return tuple(record)


def beyond_device(loads: Iterable[Any], plant: TwinParams, knee: float, hip: float) -> str:
    """A sentence naming the first :class:`PatientKnee` of `loads` that needs more cable torque
    at `knee` rad (taken inside the device's knee_limit) than the device can hold there with
    a PMA at the supply pressure (:func:`~hurex_mj.physics.statics.cable_torque_limits`);
    "" when none does or the state is not finite."""
    if not (math.isfinite(knee) and math.isfinite(hip)):
        return ""
    angle = min(max(knee, -plant.knee_limit), plant.knee_limit)
    low, high = cable_torque_limits(plant, angle)
    for load in loads:
        if isinstance(load, PatientKnee):
            needed = load.cable_torque_needed(plant, angle, hip)
            if not low <= needed <= high:
                return (f"the patient knee load (PatientKnee stiffness = {load.stiffness:g} N m/rad, rest_angle = "
                        f"{load.rest_angle:g} rad) with gravity needs {needed:.1f} N m from the cables at the knee "
                        f"angle of {math.degrees(angle):.0f} deg, beyond the {low:.1f} to {high:.1f} N m the device "
                        "can hold there (a PMA at the supply pressure): lower stiffness or move rest_angle")
    return ""

