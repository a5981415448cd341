"""Where the device is drawn: its geometry resolved once, the world poses of the PMAs, cables and reference ghost."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import mujoco
import numpy as np

from hurex_mj.video.look import CABLE_RADIUS_M, pma_length, pma_radius

if TYPE_CHECKING:
    from hurex_mj.plant.twin import KneeTwin

#: Wrapped arc of each cable on the pulley at theta_k = 0 beyond the knee limit, rad (so
#: both cables stay wrapped over the whole range of motion).
CABLE_WRAP_MARGIN_RAD = 0.1
#: Largest arc one cable segment on the pulley spans, rad.
ARC_STEP_RAD = 0.2


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about +y by `angle` rad (the knee and hip hinge axis)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rim_point(psi: float, radius: float) -> np.ndarray:
    """Point of a pulley rim in the thigh's sagittal (x, z) plane relative to its centre:
    psi = 0 at the bottom, +pi/2 in front (+x), -pi/2 behind."""
    return np.array([radius * math.sin(psi), 0.0, -radius * math.cos(psi)])


def tangent_angle(point_xz: Sequence[float], radius: float, side: int) -> float:
    """Rim angle psi (see :func:`rim_point`) where a line from an outside point touches the
    pulley: `side` -1 for the tangent behind (flexor), +1 in front (extensor).

    `point_xz` is the point's (x, z) relative to the pulley centre, in the thigh frame.
    """
    x, z = float(point_xz[0]), float(point_xz[1])
    d = math.hypot(x, z)
    if d <= radius:
        return side * math.pi / 2.0
    beta = math.atan2(x, -z)  # the point itself is at d * (sin beta, -cos beta)
    return beta - side * math.acos(radius / d)


def cable_anchor_angle(knee: float, side: int, knee_limit: float) -> float:
    """Rim angle psi (see :func:`rim_point`) of a cable's anchor on the pulley at knee angle
    theta_k, rad; `side` -1 flexor, +1 extensor.

    The anchor is fixed to the shank, so it turns by -theta_k with it. A cable leaving the
    rim at psi = side * pi/2 (a vertical cable) winds from there round the bottom to its
    anchor over ``A - theta_k`` (flexor) or ``A + theta_k`` (extensor) rad, with
    ``A = knee_limit + CABLE_WRAP_MARGIN_RAD``: the flexor cable unwinds (shortens) by r per
    rad of flexion and the extensor cable winds on, like the model's tendons, and both stay
    wrapped over the whole range of motion.
    """
    a = knee_limit + CABLE_WRAP_MARGIN_RAD
    return -side * (a - math.pi / 2.0) - knee


@dataclass(frozen=True)
class DeviceGeometry:
    """The model's ids and dimensions the decorations need (lengths in m, angles in rad)."""

    thigh: int                                 # body id
    shank: int                                 # body id
    pma_top: tuple[np.ndarray, np.ndarray]     # thigh frame, upper mount of each PMA
    pma_down: tuple[np.ndarray, np.ndarray]    # thigh frame, unit vector mount -> lower end
    pma_radius: tuple[float, float]
    pulley_geom: int
    pulley_radius: float
    pulley_half_width: float
    ghost_geoms: tuple[int, ...]               # the shank's geoms, drawn again as the ghost
    knee_limit: float


def resolve_geometry(model: mujoco.MjModel) -> DeviceGeometry:
    """The :class:`DeviceGeometry` of a HuREx knee scene; ValueError naming a missing geom."""
    def gid(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if i < 0:
            raise ValueError(f"the model has no geom {name!r}; the video needs the HuREx knee scene")
        return i

    thigh = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "thigh")
    shank = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "shank")
    tops, downs, radii = [], [], []
    for name in ("flexor_pma_visual", "extensor_pma_visual"):
        g = gid(name)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        axis = mat.reshape(3, 3)[:, 2]
        half = float(model.geom_size[g][1])
        tops.append(np.array(model.geom_pos[g]) + half * axis)
        downs.append(-axis)
        radii.append(float(model.geom_size[g][0]))
    pulley = gid("pulley_disc")
    knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "knee")
    limit = float(max(abs(model.jnt_range[knee][0]), abs(model.jnt_range[knee][1])))
    ghosts = tuple(i for i in range(model.ngeom) if model.geom_bodyid[i] == shank)
    return DeviceGeometry(thigh, shank, (tops[0], tops[1]), (downs[0], downs[1]), (radii[0], radii[1]), pulley,
                          float(model.geom_size[pulley][0]), float(model.geom_size[pulley][1]), ghosts, limit)


def pma_segment(twin: KneeTwin, index: int,
                geometry: DeviceGeometry | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """World (mount, lower end, radius) of PMA `index` (0 flexor, 1 extensor) as drawn."""
    g = geometry or resolve_geometry(twin.model)
    xpos = np.array(twin.data.xpos[g.thigh])
    xmat = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    contraction = float(twin.contractions[index])
    top_local = g.pma_top[index]
    end_local = top_local + pma_length(contraction) * g.pma_down[index]
    return xpos + xmat @ top_local, xpos + xmat @ end_local, pma_radius(contraction, g.pma_radius[index])


def cable_path(twin: KneeTwin, index: int, geometry: DeviceGeometry | None = None) -> list[np.ndarray]:
    """World points of cable `index`: PMA end, tangent on the pulley, wrap, anchor (last).

    The cable's centre line runs at the rim radius plus the cable radius (it lies on the
    rim), in a groove a quarter of the pulley's width to the flexor (-y) or extensor (+y) side.
    """
    g = geometry or resolve_geometry(twin.model)
    side = -1 if index == 0 else 1
    _, end, _ = pma_segment(twin, index, g)
    xmat = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    centre = np.array(twin.data.geom_xpos[g.pulley_geom])
    groove = xmat @ np.array([0.0, side * 0.5 * g.pulley_half_width, 0.0])
    rel = xmat.T @ (end - centre)
    psi_t = tangent_angle((rel[0], rel[2]), g.pulley_radius, side)
    anchor = cable_anchor_angle(twin.knee, side, g.knee_limit)
    # From the tangent point the cable winds (psi growing for the flexor, falling for the
    # extensor) down round the bottom to the anchor.
    arc = max((anchor - psi_t) * -side, 0.0)
    n = max(1, int(math.ceil(arc / ARC_STEP_RAD)))
    points = [end]
    for k in range(n + 1):
        psi = psi_t - side * arc * k / n
        points.append(centre + groove + xmat @ rim_point(psi, g.pulley_radius + CABLE_RADIUS_M))
    return points


def ghost_pose(twin: KneeTwin, reference_angle: float,
               geometry: DeviceGeometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World (position, rotation matrix) of the shank frame at the reference knee angle."""
    g = geometry or resolve_geometry(twin.model)
    # From the thigh's pose (the same kinematics the scene draws), so the ghost is at the
    # reference relative to the drawn thigh even if qpos moved since the last kinematics.
    thigh = np.array(twin.data.xmat[g.thigh]).reshape(3, 3)
    offset = np.empty(9)
    mujoco.mju_quat2Mat(offset, twin.model.body_quat[g.shank])
    return np.array(twin.data.xpos[g.shank]), thigh @ offset.reshape(3, 3) @ rot_y(reference_angle)
