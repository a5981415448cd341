"""Angle conventions: the ONE place that converts anatomical (gait-lab) angles to the twin's.

The twin (paper eq 1, ``G sin(theta_k + theta_h)``) turns both hinges about +y:

| twin angle | meaning | 0 | + |
|---|---|---|---|
| theta_h (hip qpos) | thigh rotation about +y | thigh vertical | hip **extension**: the knee moves backward (-x) |
| theta_k (knee qpos) | shank relative to thigh, about +y | knee straight | knee **flexion**: the foot swings backward |
| theta_h + theta_k | shank angle from hanging | shank vertical | shank points backward |

Gait laboratories report sagittal angles as **hip flexion** (thigh forward of vertical,
positive) and **knee flexion** (0 = straight, positive bent). With the twin's axes

    theta_k = + knee_flexion          theta_h = - hip_flexion

(a rotation by +alpha about +y carries the thigh's downward axis (0, 0, -1) to
(-sin alpha, 0, -cos alpha): positive theta_h moves the knee to -x, behind the hip, which
is extension). Both maps are linear with no offset, so they also convert the
coefficients of a Fourier series (see :mod:`hurex_mj.tasks.gait`). The geometric meaning is
checked against the MuJoCo model in ``tests/core/test_conventions.py``.

All functions accept floats or numpy arrays; ``degrees=True`` (the default) takes
anatomical angles in degrees (as gait data are published) and returns twin angles in
rad; ``degrees=False`` takes them in rad.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

#: theta_h = HIP_SIGN * hip_flexion.
HIP_SIGN = -1.0
#: theta_k = KNEE_SIGN * knee_flexion.
KNEE_SIGN = 1.0

_DEG = math.pi / 180.0


def _scale(degrees: bool) -> float:
    return _DEG if degrees else 1.0


def hip_from_flexion(hip_flexion: ArrayLike, degrees: bool = True):
    """Twin hip angle theta_h, rad, from anatomical hip flexion (deg, or rad if not `degrees`)."""
    value = HIP_SIGN * _scale(degrees) * np.asarray(hip_flexion, float)
    return float(value) if value.ndim == 0 else value


def knee_from_flexion(knee_flexion: ArrayLike, degrees: bool = True):
    """Twin knee angle theta_k, rad, from anatomical knee flexion (deg, or rad if not `degrees`)."""
    value = KNEE_SIGN * _scale(degrees) * np.asarray(knee_flexion, float)
    return float(value) if value.ndim == 0 else value


def twin_angles(hip_flexion: ArrayLike, knee_flexion: ArrayLike, degrees: bool = True):
    """(theta_h, theta_k) in rad from anatomical (hip flexion, knee flexion)."""
    return hip_from_flexion(hip_flexion, degrees), knee_from_flexion(knee_flexion, degrees)


def hip_flexion_from_twin(theta_h: ArrayLike, degrees: bool = True):
    """Anatomical hip flexion (deg, or rad if not `degrees`) from the twin's theta_h (rad)."""
    value = np.asarray(theta_h, float) / (HIP_SIGN * _scale(degrees))
    return float(value) if value.ndim == 0 else value


def knee_flexion_from_twin(theta_k: ArrayLike, degrees: bool = True):
    """Anatomical knee flexion (deg, or rad if not `degrees`) from the twin's theta_k (rad)."""
    value = np.asarray(theta_k, float) / (KNEE_SIGN * _scale(degrees))
    return float(value) if value.ndim == 0 else value


def anatomical_angles(theta_h: ArrayLike, theta_k: ArrayLike, degrees: bool = True):
    """(hip flexion, knee flexion) (deg, or rad if not `degrees`) from the twin's (theta_h, theta_k)."""
    return hip_flexion_from_twin(theta_h, degrees), knee_flexion_from_twin(theta_k, degrees)


def hanging_knee(theta_h: float) -> float:
    """The knee angle, rad, at which the shank hangs vertically for hip angle `theta_h` rad."""
    return -theta_h


__all__ = ["HIP_SIGN", "KNEE_SIGN", "hip_from_flexion", "knee_from_flexion", "twin_angles",
           "hip_flexion_from_twin", "knee_flexion_from_twin", "anatomical_angles", "hanging_knee"]
