"""The 3D scene: cameras, the offscreen renderer and its qualities, decorations, projection of points to pixels.

Cameras: the scene's ``side`` (default), ``three_quarter`` and ``knee_closeup``, and
``device_side`` / ``device_closeup``, the mirrored sagittal views from the device's side
where the pulley and the cable wrap face the camera (see :data:`VIRTUAL_CAMERAS`).

Scene quality: ``"fast"`` (default) renders without shadows, reflections or multisample
anti-aliasing, about 5x faster than ``"high"`` (the scene's own settings) on llvmpipe;
``hurex-mj video --benchmark`` (:func:`hurex_mj.video.render_speed.benchmark_render`) measures it.

Headless rendering needs ``MUJOCO_GL=egl`` in the environment before MuJoCo is first
imported (MuJoCo picks its GL backend on import); the ``hurex-mj`` command sets it, the
Makefile exports it, and library users set it themselves.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any, Sequence

import mujoco
import numpy as np

from hurex_mj.video.geometry import DeviceGeometry, cable_path, ghost_pose, pma_segment, resolve_geometry
from hurex_mj.video.look import CABLE_RADIUS_M, CABLE_RGBA, FITTING_RGBA, GHOST_RGBA, pressure_rgba

if TYPE_CHECKING:
    from hurex_mj.plant.twin import KneeTwin

#: Cameras of the video besides the scene's own (side, three_quarter, knee_closeup): the
#: mirrored sagittal views from the device's side of the leg (+y), where the frame, the
#: pulley and the cable wrap face the camera (+x, forward, is then to the left). The gait
#: trainer's post stands between them and the knee, so it is drawn see-through. Free
#: cameras framed like `side` / `knee_closeup` (distance given for a 40 deg fovy, scaled
#: to the model's).
VIRTUAL_CAMERAS: dict[str, dict[str, Any]] = {
    "device_side": {"lookat": (0.0, 0.0, 0.6), "distance_at_fovy40": 2.0, "azimuth": -90.0, "elevation": 0.0,
                    "see_through": ("trainer_post",)},
    "device_closeup": {"lookat": (0.0, 0.0, 0.55), "distance_at_fovy40": 0.8 * math.tan(math.radians(17.5))
                       / math.tan(math.radians(20.0)), "azimuth": -90.0, "elevation": 0.0,
                       "see_through": ("trainer_post",)},
}
#: Scene qualities: "fast" without shadows, reflections or multisampling; "high" the scene's settings.
QUALITIES = ("fast", "high")


# ---- cameras and the renderer ----

def camera_names(model: mujoco.MjModel) -> list[str]:
    """The cameras a video can use: the model's named cameras and VIRTUAL_CAMERAS."""
    return [model.camera(i).name for i in range(model.ncam) if model.camera(i).name] + list(VIRTUAL_CAMERAS)


def make_camera(model: mujoco.MjModel, name: str) -> str | mujoco.MjvCamera:
    """What Renderer.update_scene takes for camera `name` (a model camera's name, or a free
    MjvCamera for a virtual one)."""
    spec = VIRTUAL_CAMERAS.get(name)
    if spec is None:
        return name
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = spec["lookat"]
    fovy = float(model.vis.global_.fovy)
    camera.distance = spec["distance_at_fovy40"] * math.tan(math.radians(20.0)) / math.tan(math.radians(fovy / 2.0))
    camera.azimuth = spec["azimuth"]
    camera.elevation = spec["elevation"]
    return camera


def see_through_geoms(model: mujoco.MjModel, camera: str) -> tuple[int, ...]:
    """Ids of the geoms camera `camera` draws see-through (VIRTUAL_CAMERAS' ``see_through``)."""
    names = VIRTUAL_CAMERAS.get(camera, {}).get("see_through", ())
    return tuple(i for i in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names) if i >= 0)


def make_renderer(model: mujoco.MjModel, size: tuple[int, int], quality: str) -> mujoco.Renderer:
    """A Renderer of `size` (width, height) px; "fast" without multisampling (set on the
    model only while the GL context is made), shadows or reflections."""
    width, height = size
    samples = model.vis.quality.offsamples
    if quality == "fast":
        model.vis.quality.offsamples = 0
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    finally:
        model.vis.quality.offsamples = samples
    if quality == "fast":
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer


def gl_available() -> tuple[bool, str]:
    """Whether an offscreen OpenGL context can be made here, and why not."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as exc:  # noqa: BLE001 - any failure means no context
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        return False, f"cannot create an OpenGL context (MUJOCO_GL={backend}): {type(exc).__name__}: {exc}"
    return True, ""


# ---- decorations: user geoms appended to the scene after update_scene ----

def fade(scene: mujoco.MjvScene, geom_ids: Sequence[int], alpha: float) -> None:
    """Lower the opacity of the scene's copies of model geoms `geom_ids` to at most `alpha`."""
    for k in range(scene.ngeom):
        geom = scene.geoms[k]
        if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in geom_ids:
            geom.rgba[3] = min(float(geom.rgba[3]), alpha)
            geom.transparent = 1


def _add_geom(scene: mujoco.MjvScene, gtype: int, size, pos, mat, rgba) -> mujoco.MjvGeom | None:
    """Append a decoration geom (None when the scene is full)."""
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, int(gtype), np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    if rgba[3] < 1.0:
        geom.transparent = 1
    scene.ngeom += 1
    return geom


def _add_connector(scene: mujoco.MjvScene, gtype: int, width: float, start, end, rgba) -> None:
    """Append a cylinder or capsule of radius `width` from `start` to `end` (world, m)."""
    geom = _add_geom(scene, gtype, np.zeros(3), np.zeros(3), np.eye(3), rgba)
    if geom is not None:
        mujoco.mjv_connector(geom, int(gtype), float(width), np.asarray(start, float), np.asarray(end, float))


def add_decorations(scene: mujoco.MjvScene, twin: KneeTwin, reference_angle: float,
                    geometry: DeviceGeometry | None = None) -> None:
    """Append the live PMAs, the cables, the pulley's index mark and the reference ghost to
    `scene` (after update_scene)."""
    g = geometry or resolve_geometry(twin.model)
    model = twin.model
    pressures = twin.pressures_bar
    for i in (0, 1):
        top, end, radius = pma_segment(twin, i, g)
        _add_connector(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, radius, top, end, pressure_rgba(float(pressures[i])))
        axis = (end - top) / max(np.linalg.norm(end - top), 1e-9)
        for point in (top, end):  # end fittings
            _add_connector(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, g.pma_radius[i] * 1.15,
                           point - 0.008 * axis, point + 0.008 * axis, FITTING_RGBA)
        points = cable_path(twin, i, g)
        for a, b in zip(points, points[1:]):
            if np.linalg.norm(b - a) > 1e-6:
                _add_connector(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, CABLE_RADIUS_M, a, b, CABLE_RGBA)
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (2.4 * CABLE_RADIUS_M, 0, 0), points[-1], np.eye(3),
                  FITTING_RGBA)
    # An index mark across the pulley, fixed to the shank, so its rotation shows.
    shank_mat = np.array(twin.data.xmat[g.shank]).reshape(3, 3)
    centre = np.array(twin.data.geom_xpos[g.pulley_geom])
    r = g.pulley_radius
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (0.12 * r, g.pulley_half_width + 0.0008, 0.45 * r),
              centre + shank_mat @ np.array([0.0, 0.0, -0.5 * r]), shank_mat, FITTING_RGBA)
    pos, mat = ghost_pose(twin, reference_angle, g)
    for geom_id in g.ghost_geoms:
        local = np.empty(9)
        mujoco.mju_quat2Mat(local, model.geom_quat[geom_id])
        world_pos = pos + mat @ model.geom_pos[geom_id]
        world_mat = mat @ local.reshape(3, 3)
        _add_geom(scene, int(model.geom_type[geom_id]), model.geom_size[geom_id], world_pos, world_mat, GHOST_RGBA)


# ---- projection (for labels next to 3D objects) ----

def project(scene: mujoco.MjvScene, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Pixel (x, y) of world points (n, 3) in the last rendered view of `scene` (perspective
    camera; x right, y down from the top-left corner). Points behind the camera give NaN."""
    # The scene holds a stereo pair (eyes +-ipd/2 apart); a mono image is rendered from
    # their mean, as mjr_render does.
    cam, other = scene.camera[0], scene.camera[1]
    width, height = size
    pos = 0.5 * (np.array(cam.pos, float) + np.array(other.pos, float))
    forward = 0.5 * (np.array(cam.forward, float) + np.array(other.forward, float))
    forward /= np.linalg.norm(forward)
    up = 0.5 * (np.array(cam.up, float) + np.array(other.up, float))
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)
    v = np.atleast_2d(np.asarray(points, float)) - pos
    zc, xc, yc = v @ forward, v @ right, v @ up
    near, top, bottom = cam.frustum_near, cam.frustum_top, cam.frustum_bottom
    half_width = 0.5 * (width / height) * (top - bottom)
    left = cam.frustum_center - half_width
    with np.errstate(divide="ignore", invalid="ignore"):
        xn, yn = near * xc / zc, near * yc / zc
        px = (xn - left) / (2.0 * half_width) * width
        py = (top - yn) / (top - bottom) * height
    out = np.column_stack([px, py])
    out[zc <= 0] = np.nan
    return out
