"""Tests of the shipped real Kinect v2 recordings (data/kinect/) through the loader and the front end."""
from pathlib import Path

import numpy as np
import pytest

from admit_course.teleop.skeleton import KINECT_TICK, load_recording
from admit_course.teleop.pipeline import teleop_reference, teleop_trajectory
from admit_course.robot.urdf import ARM_JOINTS, joint_limits

KINECT = Path(__file__).resolve().parents[1] / "data" / "kinect"
#: file -> (frames, duration in s) as documented in data/kinect/README.md
SHIPPED = {"Ges01_wavehand.csv": (154, 5.167), "Ges06_chickenwing.csv": (160, 5.334)}


def test_shipped_folder_is_complete():
    for name in (*SHIPPED, "LICENSE-MIT.txt", "README.md"):
        assert (KINECT / name).is_file(), name
    assert "MIT License" in (KINECT / "LICENSE-MIT.txt").read_text()
    readme = (KINECT / "README.md").read_text()
    for name, (frames, duration) in SHIPPED.items():
        assert name in readme and f"| {frames} | {duration:.3f} s |" in readme


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_recording_loads(name):
    path = KINECT / name
    frames, duration = SHIPPED[name]
    rec = load_recording(path)
    assert rec.meta["format"] == "kinect_csv"
    assert len(rec) == frames
    assert rec.t[0] == 0 and rec.t[-1] == pytest.approx(duration, abs=5e-4)
    # timestamps are the first field, in 100 ns ticks
    ticks = [int(line.split(",", 1)[0]) for line in path.read_text().splitlines() if line.strip()]
    np.testing.assert_allclose(rec.t, (np.array(ticks) - ticks[0]) * KINECT_TICK, atol=1e-9)
    assert np.all(np.isfinite(rec.positions)) and rec.positions.shape == (frames, 25, 3)
    dt = np.diff(rec.t)
    assert np.all(dt > 0.02) and np.all(dt < 0.07)  # ~33 ms, at most one frame dropped in a row
    assert 2.3 < np.median(rec.joint("SpineMid")[:, 2]) < 2.9


@pytest.mark.parametrize("arm", ["right", "left"])
@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_front_end_gives_targets_within_limits(name, arm):
    path = KINECT / name
    traj = teleop_trajectory(path, arm, rate=200.0)
    lim = joint_limits(arm)
    for a in (traj.q, traj.qd, traj.qdd):
        assert np.all(np.isfinite(a))
    for j, joint in enumerate(ARM_JOINTS):
        lo, hi = lim[joint]
        assert np.all(traj.q[:, j] >= lo) and np.all(traj.q[:, j] <= hi), joint
    assert traj.report["duration"] == pytest.approx(SHIPPED[name][1], abs=0.01)

    ref, report = teleop_reference(path, arm, ("e1", "w0"), rate=200.0)
    assert ref.q.shape == (traj.t.size, 2) and report["active"] == ["e1", "w0"]
    assert np.all(np.isfinite(ref.q)) and np.all(np.isfinite(ref.qd)) and np.all(np.isfinite(ref.qdd))
    np.testing.assert_array_equal(ref.q, traj.q[:, [ARM_JOINTS.index("e1"), ARM_JOINTS.index("w0")]])


def test_chicken_wing_moves_the_elbows():
    """The chicken-wing gesture flexes both elbows over most of e1's range (> 2 rad peak to peak)."""
    for arm in ("right", "left"):
        ref, _ = teleop_reference(KINECT / "Ges06_chickenwing.csv", arm, ("e1", "w0"), rate=200.0)
        assert np.ptp(ref.q[:, 0]) > 2.0
