"""The command line under signals and closed pipes (issues 24 and 26): Ctrl-C at any moment is
one line and exit 130, SIGTERM takes the same clean path with exit 143, and a reader of the
output that goes away (``| head``) ends the command quietly.

Each test runs ``hurex-mj`` in a subprocess, sends a real signal once a marker shows the
command is where the test wants it (no fixed sleeps), and reads its exit status and stderr.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from hurex_mj.cli.common import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_TERMINATED

ENV = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
#: Longest wait for a marker or an exit, s (a shared, loaded machine).
PATIENCE_S = 120.0


def hurex(*argv: str, python_flags: tuple[str, ...] = (), **popen) -> subprocess.Popen:
    """``python -m hurex_mj ARGV`` from a folder outside any source checkout (the installed package runs)."""
    return subprocess.Popen([sys.executable, *python_flags, "-m", "hurex_mj", *argv], env=ENV, text=True,
                            cwd=tempfile.gettempdir(), **popen)


def wait_for_line(stream, marker) -> list[str]:
    """Read `stream` line by line until one satisfies `marker`; returns the lines read."""
    lines = []
    deadline = time.monotonic() + PATIENCE_S
    for line in stream:
        lines.append(line)
        if marker(line):
            return lines
        assert time.monotonic() < deadline, "".join(lines[-20:])
    raise AssertionError("the marker never came:\n" + "".join(lines[-20:]))


def wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + PATIENCE_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def finish(process: subprocess.Popen) -> tuple[int, str]:
    err = process.stderr.read() if process.stderr else ""
    return process.wait(timeout=PATIENCE_S), err


@pytest.mark.parametrize("command", [["scenarios"], ["params"], ["schema"]])
def test_a_reader_that_goes_away_ends_the_command_quietly(command):
    """`hurex-mj scenarios | head -1`: no BrokenPipeError traceback, no "internal error",
    the exit status of a writer stopped by SIGPIPE (the pipe is closed before anything is
    read, so every write fails, whatever the buffering)."""
    process = hurex(*command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()
    status, err = finish(process)
    assert err == ""
    assert status == EXIT_BROKEN_PIPE


def test_ctrl_c_while_the_modules_load_is_one_line_and_130(tmp_path):
    """Ctrl-C once MuJoCo is imported, while the rest of the command tree still loads (the
    import log of ``-X importtime`` is the marker): one line, exit 130, no traceback."""
    process = hurex("run", "nominal_sine", "--duration", "0.5", "--no-figures", "--out", str(tmp_path),
                    python_flags=("-X", "importtime"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_line(process.stderr, lambda line: line.rstrip().endswith("| mujoco") or line.rstrip().endswith(" mujoco"))
    process.send_signal(signal.SIGINT)
    status, err = finish(process)
    assert "Traceback" not in err and "ArgumentError" not in err, err
    assert status == EXIT_INTERRUPTED
    assert err.strip().splitlines()[-1] == "hurex-mj: interrupted while starting; nothing was written"


def test_sigterm_of_a_run_is_one_line_and_143_and_leaves_no_partial_folder(tmp_path):
    out = tmp_path / "out"
    process = hurex("run", "nominal_sine", "--controller", "pid", "--no-figures", "--out", str(out),
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_line(process.stderr, lambda line: line.startswith("running nominal_sine"))
    process.send_signal(signal.SIGTERM)
    status, err = finish(process)
    assert "Traceback" not in err, err
    assert status == EXIT_TERMINATED
    assert err.strip().splitlines()[-1].startswith("hurex-mj: terminated (SIGTERM)")
    assert [p.name for p in out.rglob("*") if p.is_file() or p.name.endswith(".partial")] == []  # no half-written run


def test_sigterm_of_video_keeps_the_frames_and_leaves_no_temporary_file(tmp_path):
    """SIGTERM while ``hurex-mj video`` encodes: the encoder is closed as for Ctrl-C, the
    frames so far are kept as ``v_partial.mp4``, no hidden ``.tmp-<pid>-v.mp4`` and no
    ffmpeg error remain; exit 143."""
    pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg (the video extra) is not installed")
    from hurex_mj.video.scene import gl_available

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no OpenGL context: {why}")
    out = tmp_path / "v.mp4"
    process = hurex("video", "gait_walking", "--size", "160x120", "--out", str(out),
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    temporary = lambda: [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]  # noqa: E731
    wait_for(lambda: any(p.stat().st_size > 0 for p in temporary()), "the encoder's first bytes")
    process.send_signal(signal.SIGTERM)
    status, err = finish(process)
    assert "Traceback" not in err and "ffmpeg" not in err.lower(), err
    assert status == EXIT_TERMINATED
    assert temporary() == []
    kept = tmp_path / "v_partial.mp4"
    assert kept.exists() and kept.stat().st_size > 0
    assert not out.exists()


def test_sigterm_of_paper_stops_the_workers_runs_as_ctrl_c_does(tmp_path):
    """SIGTERM reaches the main process only (Ctrl-C reaches the whole process group): it is
    forwarded to the worker processes as their Ctrl-C, so the runs in flight stop and leave
    nothing half-written, instead of running on unseen."""
    out, err_file = tmp_path / "out", tmp_path / "stderr.txt"
    with err_file.open("w") as stderr:  # a file, not a pipe: a worker left running must not hold up the test
        process = hurex("paper", "--scenario", "nominal_sine", "--workers", "2", "--no-figures", "--no-gain-study",
                        "--out", str(out), stdout=subprocess.DEVNULL, stderr=stderr)
    in_flight = [out / "nominal_sine" / "pid.partial", out / "nominal_sine" / "ff_pid.partial"]
    wait_for(lambda: all(p.is_dir() for p in in_flight), "both workers' runs to start")
    process.send_signal(signal.SIGTERM)
    status, err = process.wait(timeout=PATIENCE_S), err_file.read_text()
    assert "Traceback" not in err, err
    assert status == EXIT_TERMINATED
    assert sorted(p.name for p in (out / "nominal_sine").iterdir()) == []  # interrupted, not finished unseen
