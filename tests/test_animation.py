"""Tests of admit_course.teleop.animation: the GIF of a run, the skeleton panel, bad input, the size cap."""
import importlib.util
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from admit_course.teleop.animation import GIF_MAX_FPS, _nearest, animation_writers, write_teleop_animation
from admit_course.teleop.skeleton import load_recording

REPO = Path(__file__).resolve().parents[1]
CHICKEN = REPO / "data" / "kinect" / "Ges06_chickenwing.csv"
SIZE = (96, 72)  # small frames: fast to render and to write
HAS_FFMPEG = importlib.util.find_spec("imageio_ffmpeg") is not None


def _run(duration=1.0, dt=0.01):
    """Synthetic log of the active joints e1, w0: a second of smooth motion."""
    t = np.arange(round(duration / dt) + 1) * dt
    q = np.c_[0.4 + 0.6 * np.sin(np.pi * t), 0.1 + 0.8 * t]
    return t, q


class _NoRender:
    """A plant that must not be rendered: bad input has to be refused before any image."""

    n, arm = 2, "right"

    def render(self, *args, **kwargs):
        raise AssertionError("render() called although the input is invalid")


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_gif_is_written(baxter, tmp_path):
    t, q = _run()
    path = tmp_path / "run.gif"
    info = write_teleop_animation(path, baxter, t, q, fps=5, size=SIZE)
    assert info == {"path": str(path), "frames": 6, "fps": 5.0, "bytes": path.stat().st_size, "size": SIZE}
    assert info["bytes"] > 0 and _leftovers(tmp_path) == []
    frames = iio.imread(path, index=None)
    assert frames.shape == (6, SIZE[1], SIZE[0], 3)
    meta = iio.immeta(path)
    assert meta["loop"] == 0 and meta["duration"] == 200  # ms per frame at 5 fps
    assert not np.array_equal(frames[0], frames[-1])  # the arm moved


def test_frames_follow_the_log_and_still_robot_keeps_every_frame(baxter, tmp_path):
    """A robot at rest still gives one frame per 1/fps (the time caption changes); the frame
    count is floor(duration * fps) + 1 from the log's first to its last time."""
    t = 2.0 + np.arange(76) * 0.01  # 0.75 s starting at t = 2 s
    q = np.tile([0.5, 0.1], (t.size, 1))
    info = write_teleop_animation(tmp_path / "still.gif", baxter, t, q, fps=4, size=SIZE)
    assert info["frames"] == 4
    assert iio.imread(tmp_path / "still.gif", index=None).shape[0] == 4


def test_skeleton_panel(baxter, tmp_path):
    t, q = _run()
    rec = load_recording(CHICKEN)
    robot = write_teleop_animation(tmp_path / "robot.gif", baxter, t, q, fps=5, size=SIZE)
    both = write_teleop_animation(tmp_path / "both.gif", baxter, t, q, skeleton=rec, fps=5, size=SIZE)
    panel_w = round(0.75 * SIZE[1])
    assert both["size"] == (SIZE[0] + panel_w, SIZE[1]) and both["frames"] == robot["frames"] == 6
    a = iio.imread(tmp_path / "robot.gif", index=None)
    b = iio.imread(tmp_path / "both.gif", index=None)
    assert b.shape == (6, SIZE[1], SIZE[0] + panel_w, 3)
    panel = b[:, :, SIZE[0]:].astype(int)
    assert np.all((panel < 200).any(axis=-1).mean(axis=(1, 2)) > 0.01)  # something is drawn on every frame
    red = (panel[..., 0] > 150) & (panel[..., 1] < 100) & (panel[..., 2] < 100)
    assert np.all(red.sum(axis=(1, 2)) > 5)  # the highlighted arm
    # the robot-only frame has the caption on the robot image instead: the left halves differ at the top only
    strip = max(10, round(0.08 * SIZE[1]))
    diff = np.abs(a.astype(int) - b[:, :, :SIZE[0]].astype(int)).max(axis=-1)
    assert diff[:, :strip].max() > 100 and np.mean(diff[:, strip:] > 60) < 0.01
    # a path works as well as a Recording, and the offset picks other recording frames
    same = write_teleop_animation(tmp_path / "path.gif", baxter, t, q, skeleton=CHICKEN, fps=5, size=SIZE)
    assert same["bytes"] == both["bytes"]
    write_teleop_animation(tmp_path / "late.gif", baxter, t, q, skeleton=rec, skeleton_offset=2.0, fps=5, size=SIZE)
    late = iio.imread(tmp_path / "late.gif", index=None)
    assert not np.array_equal(late[:, :, SIZE[0]:], b[:, :, SIZE[0]:])


def test_nearest_sample():
    times = np.array([0.0, 0.1, 0.3])
    np.testing.assert_array_equal(_nearest(times, np.array([-1.0, 0.04, 0.06, 0.21, 0.3, 9.0])), [0, 0, 1, 2, 2, 2])
    np.testing.assert_array_equal(_nearest(np.array([5.0]), np.array([0.0, 7.0])), [0, 0])


@pytest.mark.parametrize("kwargs, match", [
    ({"fps": 0}, "fps must be a finite number > 0"),
    ({"fps": -2.0}, "fps must be a finite number > 0"),
    ({"fps": float("nan")}, "fps must be a finite number > 0"),
    ({"fps": GIF_MAX_FPS + 1}, "fps = 51 is above 50"),
    ({"t": []}, "t must be a non-empty 1-D array"),
    ({"t": np.zeros((3, 2))}, "t must be a non-empty 1-D array"),
    ({"q": np.zeros((50, 2))}, r"q must have shape \(len\(t\), n\) = \(101, 2\).*got \(50, 2\)"),
    ({"q": np.zeros((101, 3))}, r"q must have shape .* got \(101, 3\)"),
    ({"q": np.full((101, 2), np.nan)}, "q contains non-finite values"),
    ({"t": np.r_[0.0, np.zeros(100)]}, "t must be strictly increasing"),
    ({"size": (0, 72)}, "size must be"),
    ({"size": (96.5, 72)}, "size must be"),
    ({"max_bytes": 0}, "max_bytes must be a positive integer"),
    ({"skeleton": 42}, "skeleton must be None, a recording path or a Recording"),
    ({"arm": "middle"}, "arm must be 'right' or 'left'"),
    ({"camera": {"width": 10}}, "camera must not set width"),
    ({"camera": {"zoom": 2}}, "camera takes distance, yaw, pitch and target only"),
    ({"path": "run.png"}, r"no animation writer for the suffix '\.png'"),
    ({"path": "run"}, "no animation writer for the suffix ''"),
    ({"path": "missing/run.gif"}, "the folder .*missing.* does not exist"),
])
def test_bad_input_is_refused_before_rendering(tmp_path, kwargs, match):
    t, q = _run()
    args = {"path": tmp_path / "run.gif", "t": t, "q": q}
    args.update(kwargs)
    if isinstance(args["path"], str):
        args["path"] = tmp_path / args["path"]
    with pytest.raises(ValueError, match=match):
        write_teleop_animation(args.pop("path"), _NoRender(), args.pop("t"), args.pop("q"), **args)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(HAS_FFMPEG, reason="the imageio-ffmpeg plugin is installed: .mp4 is writable")
def test_mp4_needs_ffmpeg(tmp_path):
    assert animation_writers() == (".gif",)
    t, q = _run()
    with pytest.raises(ValueError, match=r"suffix '\.mp4'.*imageio-ffmpeg"):
        write_teleop_animation(tmp_path / "run.mp4", _NoRender(), t, q)


@pytest.mark.skipif(not HAS_FFMPEG, reason="needs the imageio-ffmpeg plugin")
def test_mp4_with_ffmpeg(baxter, tmp_path):
    t, q = _run()
    info = write_teleop_animation(tmp_path / "run.mp4", baxter, t, q, fps=5, size=(95, 71))
    assert info["frames"] == 6 and info["size"] == (96, 72) and info["bytes"] > 0


def test_too_large_file_is_removed(baxter, tmp_path):
    t, q = _run(duration=0.4)
    path = tmp_path / "run.gif"
    with pytest.raises(ValueError, match=r"would be \d+ bytes, more than max_bytes = 1000"):
        write_teleop_animation(path, baxter, t, q, fps=5, size=SIZE, max_bytes=1000)
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary one is left
    path.write_bytes(b"previous")  # an existing file at path is left as it was
    with pytest.raises(ValueError, match="max_bytes"):
        write_teleop_animation(path, baxter, t, q, fps=5, size=SIZE, max_bytes=1000)
    assert path.read_bytes() == b"previous" and _leftovers(tmp_path) == []
    info = write_teleop_animation(path, baxter, t, q, fps=5, size=SIZE, max_bytes=None)
    assert info["bytes"] > 1000 and iio.imread(path, index=None).shape[0] == 3


def test_the_capstone_camera_projects_its_target_to_the_image_centre():
    from admit_course.teleop.animation import camera_matrices, project

    view, proj = camera_matrices(960, 540)
    np.testing.assert_allclose(project([(0.4, -0.3, 0.3)], view, proj, 960, 540)[0], [480.0, 270.0], atol=1e-6)
    left, right = project([(0.4, -0.3, 0.3), (0.4, -0.2, 0.3)], view, proj, 960, 540)
    assert not np.allclose(left, right)
