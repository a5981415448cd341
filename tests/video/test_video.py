"""Offscreen videos (hurex_mj.video, hurex_mj.cli.video): frame count and size read back from the file, the
GIF/WebP writers and the MP4 fallback, time-gated frames, the decoration maths, option
errors, and the `hurex-mj video` entry point.

Every test that renders needs an OpenGL context (MUJOCO_GL=egl, set in conftest.py); where
none can be made they are skipped with the reason.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hurex_mj import cli, video
from hurex_mj.controllers.base import ReferenceSample
from hurex_mj.core.units import PMA_REST_LENGTH_M
from hurex_mj.plant.twin import KneeTwin
from hurex_mj.video import geometry, look, scene

SMALL = (160, 120)


@pytest.fixture(scope="module")
def gl():
    ok, why = video.gl_available()
    if not ok:
        print(why)
        pytest.skip(why)
    return True


class HoldController:
    """Constant duties: flexor in, extensor out (the knee flexes)."""

    name = "hold"

    def __init__(self, sample_time: float = 0.01) -> None:
        self.sample_time = sample_time
        self.calls = 0

    def reset(self) -> None:
        self.calls = 0

    def step(self, t, measurement, reference):
        self.calls += 1
        return (0.2, -0.2)


class ConstantReference:
    def __init__(self, angle: float = 0.0) -> None:
        self.angle = angle

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(angle=self.angle)


def mp4_frames(path) -> tuple[int, tuple[int, int]]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    count = 0
    for frame in reader:
        assert len(frame) == width * height * 3
        count += 1
    return count, (width, height)


def pillow_frames(path) -> tuple[int, tuple[int, int]]:
    from PIL import Image

    with Image.open(path) as image:
        return int(getattr(image, "n_frames", 1)), image.size


# ---- the clock ----------------------------------------------------------------------------

def test_frame_clock_counts_from_time_zero():
    assert video.frames_due(0.0, 30) == 1
    assert video.frames_due(0.0333, 30) == 1
    assert video.frames_due(1.0 / 30.0 - 1e-9, 30) == 2          # float sums of timesteps
    assert video.frames_due(0.1 * 3, 10) == 4                   # 0.30000000000000004
    # a recorded run of T s holds frames_due(T, fps) frames: floor(T * fps) + 1
    assert video.frames_due(1.0, 10) == 11
    assert video.frames_due(6.0, 30) == 181
    assert video.frames_due(-1.0, 30) == 0


# ---- videos read back ----------------------------------------------------------------------

def test_mp4_has_the_expected_frames_and_size(gl, tmp_path, clean_callbacks):
    twin = KneeTwin()
    info = video.record_run(twin, HoldController(), ConstantReference(0.1), 1.0, tmp_path / "run.mp4",
                            fps=10, size=SMALL, labels={"scenario": "test", "controller": "hold"})
    assert info.path == tmp_path / "run.mp4" and info.path.stat().st_size > 0
    assert (info.format, info.frames, info.size, info.fps, info.fallback) == ("mp4", 11, SMALL, 10.0, None)
    assert mp4_frames(info.path) == (11, SMALL)
    assert info.simulated == pytest.approx(1.0) and info.duration == pytest.approx(1.1)
    assert info.render_fps > 0 and info.render_seconds > 0
    # the run itself is the runner's: one row per tick, 1 s at 100 Hz
    assert len(info.log.time) == 101 and info.log.time[-1] == pytest.approx(1.0)
    assert info.log.knee[-1] > info.log.knee[0]  # flexor in, extensor out: the knee flexed


def test_gif_and_webp_on_request(gl, tmp_path, clean_callbacks):
    for suffix in ("gif", "webp"):
        info = video.record_run(KneeTwin(), HoldController(), ConstantReference(), 1.0, tmp_path / f"run.{suffix}",
                                fps=10, size=SMALL)
        assert (info.format, info.frames) == (suffix, 11)
        assert pillow_frames(info.path) == (11, SMALL)


def test_mp4_falls_back_to_gif_without_ffmpeg(gl, tmp_path, monkeypatch, clean_callbacks):
    import imageio_ffmpeg

    def missing():
        raise RuntimeError("no ffmpeg exe could be found")

    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", missing)
    with pytest.warns(RuntimeWarning, match="GIF"):
        info = video.record_run(KneeTwin(), HoldController(), ConstantReference(), 0.5, tmp_path / "run.mp4",
                                fps=10, size=SMALL)
    assert info.format == "gif" and info.path == tmp_path / "run.gif" and "ffmpeg" in info.fallback
    assert pillow_frames(info.path) == (6, SMALL)
    assert not (tmp_path / "run.mp4").exists()
    with pytest.raises(RuntimeError, match="ffmpeg"):
        video.record_run(KneeTwin(), HoldController(), ConstantReference(), 0.5, tmp_path / "strict.mp4",
                         fps=10, size=SMALL, fallback=False)


def test_frame_count_does_not_depend_on_the_physics_timestep(gl, tmp_path, clean_callbacks):
    counts = []
    for timestep in (0.001, 0.0005):
        twin = KneeTwin(timestep=timestep)
        info = video.record_run(twin, HoldController(), ConstantReference(), 0.5, tmp_path / f"dt{timestep}.mp4",
                                fps=30, size=SMALL)
        counts.append((info.frames, mp4_frames(info.path)[0]))
    assert counts == [(16, 16), (16, 16)]  # floor(0.5 * 30) + 1


def test_frame_rate_above_the_tick_rate_repeats_frames(gl, tmp_path, clean_callbacks):
    controller = HoldController(sample_time=0.05)  # 20 Hz ticks, 30 fps video
    info = video.record_run(KneeTwin(), controller, ConstantReference(), 1.0, tmp_path / "slow.mp4",
                            fps=30, size=SMALL)
    assert info.frames == 31 and mp4_frames(info.path)[0] == 31
    assert info.duration == pytest.approx(31 / 30)


def test_recorder_is_time_gated(gl, tmp_path, clean_callbacks):
    twin = KneeTwin()
    twin.reset()
    # (with the overlay the clock makes every frame differ: GIF and WebP merge identical ones)
    with video.VideoRecorder(twin, tmp_path / "gated.webp", fps=20, size=SMALL) as recorder:
        added = []
        with twin.callbacks():
            for _ in range(30):  # 0.3 s in 10 ms steps, offered 31 states
                added.append(recorder.capture(twin, 0.0))
                twin.step((0.0, 0.0), 0.01)
            added.append(recorder.capture(twin, 0.0))
    assert sum(added) == recorder.frames == 7  # t = 0, 0.05, ..., 0.30
    assert added[0] == 1 and added[1] == 0 and added[5] == 1
    assert pillow_frames(tmp_path / "gated.webp")[0] == 7


# ---- what a frame shows ---------------------------------------------------------------------

def test_decoration_maths_by_hand():
    # length follows contraction, clipped to 0-25 % of the 0.3 m rest length
    assert video.pma_length(0.0) == pytest.approx(0.3)
    assert video.pma_length(0.03) == pytest.approx(0.27)
    assert video.pma_length(0.075) == pytest.approx(0.225)
    assert video.pma_length(0.2) == pytest.approx(0.225)
    assert video.pma_length(-0.01) == pytest.approx(0.3)
    # width bulges: x1 at 0 %, x1.5 at 25 %
    assert video.pma_radius(0.0, 0.02) == pytest.approx(0.02)
    assert video.pma_radius(0.0375, 0.02) == pytest.approx(0.025)
    assert video.pma_radius(0.075, 0.02) == pytest.approx(0.03)
    # colour: pale at 0 bar, saturated red at 6 bar, linear between, clipped outside
    assert video.pressure_rgba(0.0) == pytest.approx(look.PMA_RGBA_EMPTY)
    assert video.pressure_rgba(6.0) == pytest.approx(look.PMA_RGBA_FULL)
    assert video.pressure_rgba(3.0) == pytest.approx(tuple((a + b) / 2 for a, b in
                                                           zip(look.PMA_RGBA_EMPTY, look.PMA_RGBA_FULL)))
    assert video.pressure_rgba(9.0) == pytest.approx(look.PMA_RGBA_FULL)
    assert video.pressure_rgba(-1.0) == pytest.approx(look.PMA_RGBA_EMPTY)
    assert video.pressure_rgba(float("nan")) == pytest.approx(look.PMA_RGBA_EMPTY)
    red, green, blue, _ = look.PMA_RGBA_FULL
    assert red > 0.8 and green < 0.1 and blue < 0.1
    # the tangent from a point straight above the rim's edge is the edge itself
    r = 0.02
    assert video.tangent_angle((-r, 0.3), r, -1) == pytest.approx(-math.pi / 2)
    assert video.tangent_angle((r, 0.3), r, +1) == pytest.approx(math.pi / 2)
    # wrapped arc from the edge to the anchor: A - theta (flexor), A + theta (extensor)
    a = 1.5 + geometry.CABLE_WRAP_MARGIN_RAD
    for knee in (-1.5, 0.0, 0.5, 1.5):
        assert video.cable_anchor_angle(knee, -1, 1.5) - (-math.pi / 2) == pytest.approx(a - knee)
        assert math.pi / 2 - video.cable_anchor_angle(knee, +1, 1.5) == pytest.approx(a + knee)
        assert min(a - knee, a + knee) > 0  # both stay wrapped


def test_pma_and_ghost_poses_on_the_twin(clean_callbacks):
    twin = KneeTwin()
    twin.reset(knee=0.0)
    c0 = twin.params.initial_contraction + twin.params.pulley_radius * math.pi / 4  # eq 14 at theta_k = 0
    assert twin.contractions == pytest.approx([c0, c0])
    for k, x in ((0, -0.085), (1, 0.085)):  # flexor behind, extensor in front
        top, end, radius = video.pma_segment(twin, k)
        assert top == pytest.approx([x, 0.0, 0.95 - 0.04])             # thigh at z 0.95, mount 4 cm below
        assert end == pytest.approx([x, 0.0, 0.95 - 0.04 - (PMA_REST_LENGTH_M - c0)])
        assert radius == pytest.approx(0.02 * (1 + 0.5 * c0 / 0.075))
    twin.reset(knee=0.5)
    flexor, extensor = (video.pma_segment(twin, k) for k in (0, 1))
    length = [float(np.linalg.norm(e - t)) for t, e, _ in (flexor, extensor)]
    assert length == pytest.approx([PMA_REST_LENGTH_M - c0 - 0.01, PMA_REST_LENGTH_M - c0 + 0.01])  # r * 0.5
    # cable: from the PMA end to the rim, lying on the rim (radius r + cable radius)
    for k in (0, 1):
        path = video.cable_path(twin, k)
        assert path[0] == pytest.approx(video.pma_segment(twin, k)[1])
        centre = twin.data.geom_xpos[mujoco.mj_name2id(twin.model, mujoco.mjtObj.mjOBJ_GEOM, "pulley_disc")]
        for p in path[1:]:
            assert math.hypot(p[0] - centre[0], p[2] - centre[2]) == pytest.approx(0.02 + look.CABLE_RADIUS_M)
    # ghost at the reference: equal to the shank when the reference is the knee angle,
    # the foot swung backward (-x) for more flexion
    shank = mujoco.mj_name2id(twin.model, mujoco.mjtObj.mjOBJ_BODY, "shank")
    pos, mat = video.ghost_pose(twin, 0.5)
    assert mat == pytest.approx(twin.data.xmat[shank].reshape(3, 3))
    pos, mat = video.ghost_pose(twin, 0.8)
    assert pos == pytest.approx(twin.data.xpos[shank])
    assert mat @ np.array([0, 0, -1.0]) == pytest.approx([-math.sin(0.8), 0.0, -math.cos(0.8)])


def test_static_pma_visuals_are_replaced_by_live_ones(gl, clean_callbacks):
    twin = KneeTwin()
    twin.reset()
    static = {mujoco.mj_name2id(twin.model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in
              ("flexor_pma_visual", "extensor_pma_visual")}
    with video.FrameRenderer(twin.model, size=SMALL, overlay=False) as maker:
        frame = maker.render(twin, 0.2)
        scene = maker.renderer.scene
        model_geoms = {scene.geoms[i].objid for i in range(scene.ngeom)
                       if scene.geoms[i].objtype == mujoco.mjtObj.mjOBJ_GEOM}
        decor = [scene.geoms[i] for i in range(scene.ngeom) if scene.geoms[i].objtype != mujoco.mjtObj.mjOBJ_GEOM]
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert not static & model_geoms
    cylinders = [g for g in decor if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER and g.size[0] > 0.019]
    assert len(cylinders) >= 2
    ghosts = [g for g in decor if g.rgba[3] == pytest.approx(look.GHOST_RGBA[3])]
    assert len(ghosts) >= 2 and all(g.transparent for g in ghosts)


def test_projection_matches_the_rendered_image(gl, clean_callbacks):
    twin = KneeTwin()
    twin.reset()
    point = np.array([0.15, 0.0, 0.75])
    with mujoco.Renderer(twin.model, height=240, width=320) as renderer:
        renderer.update_scene(twin.data, camera="side")
        scene._add_geom(renderer.scene, mujoco.mjtGeom.mjGEOM_SPHERE, (0.015, 0, 0), point, np.eye(3),
                        (1.0, 0.0, 1.0, 1.0)).emission = 1.0
        image = renderer.render()
        expected = video.project(renderer.scene, point[None], (320, 240))[0]
    r, g, b = (image[..., k].astype(int) for k in range(3))
    ys, xs = np.nonzero((r > 200) & (b > 200) & (g < 80))
    assert len(xs) > 10
    assert (xs.mean(), ys.mean()) == pytest.approx(tuple(expected), abs=1.5)


def test_frame_screenshot_has_overlay_text(gl, tmp_path, clean_callbacks):
    twin = KneeTwin()
    twin.reset(knee=0.4, pressures_bar=(4.0, 1.0))
    with video.FrameRenderer(twin.model, size=(640, 480), overlay=False) as bare:
        plain = bare.render(twin, 0.3)
    with video.FrameRenderer(twin.model, size=(640, 480), labels={"scenario": "s", "controller": "c"},
                             duration=10.0) as maker:
        frame = maker.render(twin, 0.3, elapsed=1.0)
    assert frame.shape == plain.shape == (480, 640, 3)
    # the text panel (top left) is shaded and written on; the middle of the leg is untouched
    assert frame[5:60, 5:200].mean() != pytest.approx(plain[5:60, 5:200].mean(), abs=1.0)
    assert np.array_equal(frame[300:340, 300:340], plain[300:340, 300:340])


@pytest.mark.parametrize("camera", ["side", "three_quarter", "knee_closeup", "device_side", "device_closeup"])
def test_every_camera_renders(gl, camera, clean_callbacks):
    twin = KneeTwin()
    twin.reset(knee=0.3)
    with video.FrameRenderer(twin.model, camera=camera, size=SMALL) as maker:
        frame = maker.render(twin, 0.2)
    assert frame.shape == (120, 160, 3) and frame.std() > 5


# ---- options --------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    ({"fps": 0}, r"fps = 0 is outside the allowed range \[1, 120\]"),
    ({"fps": 0.5}, r"fps = 0.5 is outside the allowed range \[1, 120\]"),
    ({"fps": -5}, "fps = -5 is outside"),
    ({"fps": 121}, "fps = 121 is outside"),
    ({"fps": float("nan")}, "fps = nan is outside"),
    ({"size": (1282, 720)}, "1282x720 is outside the allowed range 16x16 to 1280x720"),
    ({"size": (640, 722)}, "outside the allowed range"),
    ({"size": (161, 120)}, "even width and height"),
    ({"size": (8, 8)}, "outside the allowed range"),
    ({"camera": "top"}, "camera = 'top' is not one of"),
    ({"quality": "ultra"}, "quality = 'ultra'"),
])
def test_bad_options_raise(kwargs, message, tmp_path, clean_callbacks):
    twin = KneeTwin()
    with pytest.raises(ValueError, match=message):
        video.VideoRecorder(twin, tmp_path / "bad.mp4", **kwargs)
    assert not (tmp_path / "bad.mp4").exists()


def test_bad_extension_and_gif_rate(tmp_path, clean_callbacks):
    twin = KneeTwin()
    with pytest.raises(ValueError, match=r"unsupported video extension '\.avi'; allowed: \.mp4, \.gif, \.webp"):
        video.VideoRecorder(twin, tmp_path / "bad.avi")
    with pytest.raises(ValueError, match=r"allowed range for GIF \[1, 50\]"):
        video.VideoRecorder(twin, tmp_path / "bad.gif", fps=60)
    with pytest.raises(ValueError, match="WIDTHxHEIGHT"):
        video.parse_size("640by480")
    assert video.parse_size("640x480") == (640, 480)


def test_odd_size_is_fine_for_gif(gl, tmp_path, clean_callbacks):
    info = video.record_run(KneeTwin(), HoldController(), ConstantReference(), 0.2, tmp_path / "odd.gif",
                            fps=10, size=(161, 121))
    assert pillow_frames(info.path) == (3, (161, 121))


# ---- speed and the command line -------------------------------------------------------------

def test_benchmark_reports_frames_per_second(gl, clean_callbacks):
    results = video.benchmark_render(size=SMALL, frames=2)
    assert set(results) == {"fast", "high"}
    assert all(r["render"] > 0 and r["frame"] > 0 for r in results.values())
    assert "frames/s" in video.benchmark_text(results, SMALL)


def test_main_renders_a_scenario(gl, tmp_path, capsys, clean_callbacks):
    from hurex_mj.sim import scenario

    try:
        scenario.load_scenario("nominal_sine")
    except Exception as exc:  # noqa: BLE001 - the scenario/controller packages are separate work
        pytest.skip(f"nominal_sine scenario not loadable here: {exc}")
    out = tmp_path / "ns.mp4"
    code = cli.main(["video", "nominal_sine", "--duration", "0.5", "--fps", "10", "--size", "160x120", "--out", str(out)])
    assert code == 0
    assert mp4_frames(out) == (6, SMALL)
    assert "6 frames" in capsys.readouterr().out


def test_main_reports_bad_options(gl, tmp_path, capsys, clean_callbacks):
    assert cli.main(["video", "nominal_sine", "--out", str(tmp_path / "x.avi"), "--duration", "0.1"]) == 2
    assert "unsupported video extension" in capsys.readouterr().err
    assert cli.main(["video", "no_such_scenario", "--out", str(tmp_path / "x.mp4")]) == 2
    assert "not found" in capsys.readouterr().err


def test_an_interrupted_video_leaves_the_earlier_file_and_a_partial_one(gl, tmp_path, monkeypatch):
    """Ctrl-C while rendering over an existing file: the file is the earlier one, byte for
    byte, and what was rendered is kept under a name that says it is partial."""
    import hurex_mj.sim.runner

    out = tmp_path / "clip.gif"
    out.write_bytes(b"the earlier video")
    real_run = hurex_mj.sim.runner.run

    def interrupted(twin, controller, *args, on_tick=None, **kwargs):
        def tick(tw, ref):
            on_tick(tw, ref)
            if tw.time >= 0.2:
                raise KeyboardInterrupt
        return real_run(twin, controller, *args, on_tick=tick, **kwargs)

    monkeypatch.setattr(hurex_mj.sim.runner, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        video.record_scenario("nominal_sine", "pid", out, duration=0.5, size=(64, 48), fps=10.0)
    assert out.read_bytes() == b"the earlier video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.gif", "clip_partial.gif"]


def test_a_video_out_that_is_a_folder_is_a_user_error(tmp_path):
    from hurex_mj.core.fields import InputError

    with pytest.raises(InputError, match="is a folder"):
        video.record_scenario("nominal_sine", "pid", tmp_path, duration=0.1)
