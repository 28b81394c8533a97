"""Tests of admit_course.teleop.operator: the synthetic operator (arm model, Kinect-like noise)."""
import numpy as np
import pytest

from admit_course.teleop.operator import (
    PAPER_NOISE, ArmModel, KinectNoise, elbow_reciprocation, in_workspace, static_pose, synthesize,
)
from admit_course.teleop.skeleton import INFERRED, JOINT_INDEX, NOT_TRACKED, TRACKED


def test_segment_lengths_and_placement():
    t, q = elbow_reciprocation(duration=2.0)
    m = ArmModel()
    rec = synthesize(t, q, m)
    P = rec.positions
    seg = lambda a, b: np.linalg.norm(P[:, JOINT_INDEX[b]] - P[:, JOINT_INDEX[a]], axis=1)  # noqa: E731
    np.testing.assert_allclose(seg("ShoulderRight", "ElbowRight"), m.upper_arm)
    np.testing.assert_allclose(seg("ElbowRight", "WristRight"), m.forearm)
    np.testing.assert_allclose(seg("WristRight", "HandTipRight"), m.hand_tip)
    np.testing.assert_allclose(seg("WristRight", "ThumbRight"), m.thumb)
    assert np.all(rec.states == TRACKED)
    assert np.median(P[:, JOINT_INDEX["SpineShoulder"], 2]) == pytest.approx(m.distance)


def test_noise_is_seeded_and_marks_states():
    t, q = static_pose(duration=20.0)
    noise = KinectNoise(pos_std=0.004, p_inferred=0.05, p_untracked=0.02, p_drop=0.05, t_std=0.002, seed=3)
    a, b = synthesize(t, q, noise=noise), synthesize(t, q, noise=noise)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert 0.9 * t.size < len(a) < t.size  # ~5 % of the frames dropped
    hand = JOINT_INDEX["ThumbRight"]
    assert (a.states[:, hand] == INFERRED).mean() == pytest.approx(0.05, abs=0.02)
    unt = a.states[:, hand] == NOT_TRACKED
    assert unt.any() and np.all(np.isnan(a.positions[unt, hand]))
    assert np.all(a.states[:, JOINT_INDEX["Head"]] == TRACKED)
    c = synthesize(t, q, noise=KinectNoise(pos_std=0.004, seed=4))
    assert not np.allclose(c.positions, synthesize(t, q, noise=KinectNoise(pos_std=0.004, seed=5)).positions)
    assert repr(PAPER_NOISE).startswith("KinectNoise(pos_std=0.004")


def test_left_arm_moves_the_left_joints():
    t, q = elbow_reciprocation(duration=2.0)
    rec = synthesize(t, q, arm="left")
    assert np.ptp(rec.joint("WristLeft"), axis=0).max() > 0.1
    assert np.ptp(rec.joint("WristRight"), axis=0).max() == 0


def test_bad_input():
    t, q = static_pose(duration=0.2)
    with pytest.raises(ValueError, match=r"ArmModel.forearm must be a positive length"):
        ArmModel(forearm=-0.1)
    with pytest.raises(ValueError, match=r"thumb_angle must be in"):
        ArmModel(thumb_angle=0.0)
    with pytest.raises(ValueError, match=r"KinectNoise.p_drop must be in \[0, 1\)"):
        KinectNoise(p_drop=1.0)
    with pytest.raises(ValueError, match=r"p_inferred \+ p_untracked must be < 1, got 1.2"):
        KinectNoise(p_inferred=0.6, p_untracked=0.6)  # was silently 40 % untracked, not 60 %
    with pytest.raises(ValueError, match=r"KinectNoise.pos_std must be >= 0"):
        KinectNoise(pos_std=-1.0)
    with pytest.raises(ValueError, match=r"q must have shape \(6, 7\)"):
        synthesize(t, q[:, :6])
    bad = q.copy()
    bad[2, 3] = np.pi  # a straight arm: outside the model's workspace (degenerate planes)
    with pytest.raises(ValueError, match="frame 2: angles .* outside the arm model's WORKSPACE"):
        synthesize(t, bad)
    with pytest.raises(ValueError, match="arm must be 'right' or 'left'"):
        synthesize(t, q, arm="both")
    with pytest.raises(ValueError, match=r"sway_std must be a finite length >= 0 m, got -0.01"):
        synthesize(t, q, sway_std=-0.01)  # was silently no sway
    assert in_workspace(q).all() and not in_workspace(bad).all()
