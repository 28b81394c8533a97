"""Tests of admit_course.teleop.geometry (eqs. (1)-(3d)) and its inverse, admit_course.teleop.operator."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from admit_course.teleop.geometry import (
    ANGLE_NAMES, ARM_POINTS, DegenerateGeometry, arm_angles, arm_angles_frame, plane_angle,
    vector, vector_angle, wrist_frame, wrist_k,
)
from admit_course.teleop.operator import WORKSPACE, ArmModel, KinectNoise, static_pose, synthesize
from admit_course.teleop.skeleton import INFERRED, JOINT_INDEX, NOT_TRACKED

KINECT = Path(__file__).resolve().parents[2] / "shared" / "kinect"
LO = np.array([WORKSPACE[n][0] for n in ANGLE_NAMES])
HI = np.array([WORKSPACE[n][1] for n in ANGLE_NAMES])


def wrap(x):
    return np.angle(np.exp(1j * np.asarray(x)))


def one_frame(q, arm="right", model=None):
    rec = synthesize(np.zeros(1), np.asarray(q, float)[None], model=model, arm=arm)
    return rec.positions[0]


# ----------------------------------------------------------------------------- primitives
def test_vector_eq1():
    np.testing.assert_array_equal(vector([1, 2, 3], [4, 6, 8]), [3, 4, 5])


def test_vector_angle_matches_eq2_arccos():
    rng = np.random.default_rng(0)
    v1, v2 = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    cos = np.sum(v1 * v2, axis=1) / (np.linalg.norm(v1, axis=1) * np.linalg.norm(v2, axis=1))  # eq. (2)
    np.testing.assert_allclose(vector_angle(v1, v2), np.arccos(cos), atol=1e-12)
    # near 0, arccos(eq. 2) loses half the digits; the atan2 form does not
    assert vector_angle([1, 0, 0], [1, 1e-9, 0]) == pytest.approx(1e-9, rel=1e-6)
    with pytest.raises(DegenerateGeometry, match="zero-length"):
        vector_angle([0, 0, 0], [1, 0, 0])


@given(st.floats(-3.1, 3.1), st.floats(0.3, 2.8), st.integers(0, 10_000))
@settings(max_examples=60, deadline=None)
def test_plane_angle_is_the_rotation_about_the_axis(theta, tilt, seed):
    """Rotating ``a`` by ``theta`` about ``axis`` (scipy) gives a plane at exactly ``theta``."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    perp = np.cross(axis, rng.normal(size=3))
    perp /= np.linalg.norm(perp)
    a = np.cos(tilt) * axis + np.sin(tilt) * perp
    b = Rotation.from_rotvec(theta * axis).apply(a) + rng.normal() * axis  # slide b along the axis
    assert plane_angle(axis, a, b) == pytest.approx(theta, abs=1e-12)
    assert plane_angle(-axis, a, b) == pytest.approx(-theta, abs=1e-12)  # the axis orients the sign


def test_plane_angle_degenerate():
    with pytest.raises(DegenerateGeometry, match="parallel to the axis"):
        plane_angle([0, 0, 1], [0, 0, 2], [1, 0, 0])


@pytest.mark.parametrize("fn, args, match", [
    (vector_angle, ([1.0, np.nan, 0], [1.0, 0, 0]), "vector_angle: v1 has non-finite"),
    (plane_angle, ([0, 0, 1.0], [1.0, 0, 0], [0, np.inf, 0]), "plane_angle: b has non-finite"),
    (wrist_k, ([1.0, 0, 0], [0, 1.0, 0], [np.nan, 0, 1]), "wrist_k: AB has non-finite"),
    (wrist_frame, ([1.0, 0, 0], [0, np.nan, 1]), "wrist_frame: BK has non-finite"),
])
def test_non_finite_vectors_are_named(fn, args, match):
    """The primitives never turn a NaN input into a NaN angle (vector_angle and wrist_k did)."""
    with pytest.raises(ValueError, match=match):
        fn(*args)


def test_wrist_k_closed_form_solves_3b_3d():
    rng = np.random.default_rng(1)
    for _ in range(50):
        BI, BK, AB = rng.normal(size=(3, 3))
        k1, k2 = wrist_k(BI, BK, AB)
        X5 = k1 * BI + k2 * BK  # eq. (3b)
        assert X5 @ AB == pytest.approx(0, abs=1e-12)  # eq. (3c)
        assert np.linalg.norm(X5) == pytest.approx(1, abs=1e-12)  # eq. (3d)
        # independent: the root is Z7 x AB_p / |AB_p| (Z7 from eq. (3a), corrected)
        X7, Y7, Z7 = wrist_frame(BI, BK)
        ABp = AB - (AB @ Z7) * Z7
        np.testing.assert_allclose(X5, np.cross(Z7, ABp) / np.linalg.norm(ABp), atol=1e-12)
    with pytest.raises(DegenerateGeometry, match="no unique solution"):
        wrist_k([1, 0, 0], [2, 0, 0], [0, 1, 0])


def test_wrist_frame_is_right_handed_orthonormal():
    rng = np.random.default_rng(2)
    BI, BK = rng.normal(size=(2, 3))
    X7, Y7, Z7 = wrist_frame(BI, BK)
    R = np.column_stack([X7, Y7, Z7])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(np.cross(X7, Y7), Z7, atol=1e-12)
    with pytest.raises(DegenerateGeometry, match="hand plane undefined"):
        wrist_frame([1.0, 0, 0], [2.0, 0, 0])  # was a silent NaN frame


# ----------------------------------------------------------------------------- round trip
angles = st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(LO, HI)])


@given(angles, st.sampled_from(["right", "left"]), st.floats(-0.6, 0.6), st.floats(1.5, 4.0))
@settings(max_examples=300, deadline=None)
def test_round_trip_exact_over_workspace(q, arm, body_yaw, distance):
    """Noise-free synthetic data: every angle recovered within 1e-9 rad, both arms, any body
    placement the model allows."""
    q = np.array(q)
    model = ArmModel(body_yaw=body_yaw, distance=distance)
    got = arm_angles_frame(one_frame(q, arm, model), arm)
    assert np.max(np.abs(wrap(got - q))) < 1e-9


def test_round_trip_vectorised_many_frames():
    rng = np.random.default_rng(3)
    q = LO + (HI - LO) * rng.random((3000, 7))
    rec = synthesize(np.arange(3000) / 30, q)
    a = arm_angles(rec)
    assert a.valid.all() and not a.issues
    assert np.max(np.abs(wrap(a.q - q))) < 1e-9


def test_mirror_pose_gives_same_angles_on_the_left():
    q = np.array([0.4, 1.2, -0.7, 2.0, 0.5, 0.3, 0.2])
    right, left = one_frame(q, "right"), one_frame(q, "left")
    # the left skeleton is the mirror image of the right one (camera x -> -x, labels swapped)
    np.testing.assert_allclose(left[JOINT_INDEX["ElbowLeft"]] * [-1, 1, 1], right[JOINT_INDEX["ElbowRight"]])
    np.testing.assert_allclose(arm_angles_frame(left, "left"), arm_angles_frame(right, "right"), atol=1e-12)


# ----------------------------------------------------------------------------- signs
def _pose(**kw):
    q = dict(zip(ANGLE_NAMES, [0.0, np.pi / 2, 0.0, 2.0, 0.0, 0.0, 0.2]))
    q.update(kw)
    return np.array([q[n] for n in ANGLE_NAMES])


@pytest.mark.parametrize("arm", ["right", "left"])
def test_signs_mean_anatomical_directions(arm):
    """The signs carry meaning, checked on the camera-frame points (operator faces the sensor:
    forward is camera -z, up is camera +y; the operator's right is camera +x)."""
    side = 1 if arm == "right" else -1
    idx = {c: JOINT_INDEX[j] for c, j in ARM_POINTS[arm].items()}
    # shoulder yaw +: arm swings forward (towards the sensor); -: backwards
    for yaw, sgn in ((0.6, -1), (-0.6, 1)):
        P = one_frame(_pose(shoulder_yaw=yaw), arm)
        assert np.sign(P[idx["A"], 2] - P[idx["E"], 2]) == sgn
        assert np.sign(arm_angles_frame(P, arm)[0]) == np.sign(yaw)
    # yaw 0, pitch pi/2: arm out sideways, perpendicular to the trunk axis EO (E -> hip, which
    # leans 10 degrees medially, so the arm points 10 degrees below the horizontal)
    P = one_frame(_pose(), arm)
    u = P[idx["A"]] - P[idx["E"]]
    w = P[idx["O"]] - P[idx["E"]]
    assert u @ w == pytest.approx(0, abs=1e-12)
    assert u[0] * side > 0.97 * np.linalg.norm(u) and abs(u[2]) < 0.01
    # shoulder pitch > pi/2: the elbow is above the shoulder
    P = one_frame(_pose(shoulder_pitch=2.0), arm)
    assert P[idx["A"], 1] > P[idx["E"], 1]
    # shoulder roll +pi/2 (arm sideways): forearm points forward; -pi/2: backwards; 0: down
    for roll, axis, sgn in ((np.pi / 2, 2, -1), (-np.pi / 2, 2, 1), (0.0, 1, -1)):
        P = one_frame(_pose(shoulder_roll=roll), arm)
        f = P[idx["B"]] - P[idx["A"]]
        assert np.sign(f[axis]) == sgn and abs(f[axis]) > 0.5 * np.linalg.norm(f)
        assert arm_angles_frame(P, arm)[2] == pytest.approx(roll, abs=1e-9)


def test_known_pose_values():
    """Independent check on hand-built points: a right arm straight out sideways (T-pose) with the
    forearm bent 90 degrees forward."""
    pos = one_frame(_pose())  # body, then overwrite the arm by hand
    E = pos[JOINT_INDEX["ShoulderRight"]].copy()
    O = E + [0, -0.5, 0]
    pos[JOINT_INDEX["HipRight"]] = O
    pos[JOINT_INDEX["ShoulderLeft"]] = E + [-0.4, 0, 0]
    A = E + [0.3, 0, 0]
    B = A + [0, 0, -0.25]  # forward
    pos[JOINT_INDEX["ElbowRight"]], pos[JOINT_INDEX["WristRight"]] = A, B
    pos[JOINT_INDEX["HandTipRight"]] = B + [0, 0, -0.18]  # hand straight
    pos[JOINT_INDEX["ThumbRight"]] = B + [-0.05, 0, -0.05]  # thumb medial, horizontal palm
    q = arm_angles_frame(pos)
    # thumb on the shoulder side of plane EAB: elbow roll 0; the forearm lies in the palm plane
    np.testing.assert_allclose(q, [0, np.pi / 2, np.pi / 2, np.pi / 2, 0, 0, 0], atol=1e-12)
    pos[JOINT_INDEX["ThumbRight"]] = B + [0, 0.05, -0.05]  # thumb up ("handshake"), vertical palm
    np.testing.assert_allclose(arm_angles_frame(pos), [0, np.pi / 2, np.pi / 2, np.pi / 2, np.pi / 2, 0, 0], atol=1e-12)
    pos[JOINT_INDEX["HandTipRight"]] = B + 0.18 * np.array([0, np.sin(0.3), -np.cos(0.3)])  # hand bent up, in the palm
    np.testing.assert_allclose(arm_angles_frame(pos)[5:], [0, 0.3], atol=1e-12)  # wrist pitch +0.3
    # forearm tilted 0.2 rad out of the (now vertical) palm plane, towards the palm normal -x:
    pos[JOINT_INDEX["ElbowRight"]] = B - 0.25 * np.array([-np.sin(0.2), 0, -np.cos(0.2)])
    pos[JOINT_INDEX["HandTipRight"]] = B + [0, 0, -0.18]
    assert arm_angles_frame(pos)[5] == pytest.approx(-0.2, abs=1e-12)


# ----------------------------------------------------------------------------- noise
def test_kinect_noise_error_is_bounded():
    """σ = 4 mm isotropic joint jitter (the shipped recordings' PAPER_NOISE): RMS error of the
    raw per-frame angles (no filter); the bounds are ~1.5x the notebook's measured values."""
    t, q = static_pose(duration=20.0)
    q = q.copy()
    rec = synthesize(t, q, noise=KinectNoise(pos_std=0.004, seed=4))
    a = arm_angles(rec)
    rms = np.sqrt(np.nanmean(wrap(a.q - q) ** 2, axis=0))
    bounds = np.array([0.045, 0.035, 0.15, 0.06, 0.27, 0.08, 0.09])
    assert np.all(rms < bounds), dict(zip(ANGLE_NAMES, rms.round(4)))
    assert np.all(rms > 0.005)  # the noise is there


# ----------------------------------------------------------------------------- bad input
def test_straight_arm_is_degenerate():
    pos = one_frame(_pose())
    E, A = pos[JOINT_INDEX["ShoulderRight"]], pos[JOINT_INDEX["ElbowRight"]]
    pos[JOINT_INDEX["WristRight"]] = A + 0.8 * (A - E)
    with pytest.raises(DegenerateGeometry, match=r"shoulder_roll undefined: E, A, B collinear \(straight arm"):
        arm_angles_frame(pos)


def test_degenerate_hand_planes():
    """Thumb on the forearm axis (plane ABI undefined), hand plane undefined (B, I, K
    collinear), or perpendicular to the forearm (X5 of eqs. (3b)-(3d) undefined, while the
    wrist yaw is still -pi/2): named, never NaN."""
    pos = one_frame(_pose())
    B = pos[JOINT_INDEX["WristRight"]]
    f = B - pos[JOINT_INDEX["ElbowRight"]]
    pos[JOINT_INDEX["ThumbRight"]] = B + 0.3 * f + 1e-3 * np.cross(f, [0, 1, 0])
    with pytest.raises(DegenerateGeometry, match=r"elbow_roll undefined: A, B, I collinear \(thumb on the forearm"):
        arm_angles_frame(pos)
    pos = one_frame(_pose())
    B, I = pos[JOINT_INDEX["WristRight"]], pos[JOINT_INDEX["ThumbRight"]]
    pos[JOINT_INDEX["HandTipRight"]] = B + 2.0 * (I - B)
    with pytest.raises(DegenerateGeometry, match=r"wrist_yaw undefined: B, I, K collinear \(hand plane BIK undefined\)"):
        arm_angles_frame(pos)
    pos = one_frame(_pose())
    B = pos[JOINT_INDEX["WristRight"]]
    f = B - pos[JOINT_INDEX["ElbowRight"]]
    e1 = np.cross(f, [0, 1, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(f / np.linalg.norm(f), e1)
    pos[JOINT_INDEX["HandTipRight"]] = B + 0.18 * e1
    pos[JOINT_INDEX["ThumbRight"]] = B + 0.09 * (np.cos(0.7) * e1 + np.sin(0.7) * e2)
    with pytest.raises(DegenerateGeometry, match=r"wrist_pitch undefined: forearm AB perpendicular to the hand plane"):
        arm_angles_frame(pos)
    rec = synthesize(np.zeros(1), _pose()[None])
    rec = replace(rec, positions=pos[None])
    a = arm_angles(rec)
    assert a.valid[0].tolist() == [True] * 6 + [False] and np.isnan(a.q[0, 6])
    assert abs(abs(a.q[0, 5]) - np.pi / 2) < 1e-12


def test_zero_length_vector():
    pos = one_frame(_pose())
    pos[JOINT_INDEX["ElbowRight"]] = pos[JOINT_INDEX["ShoulderRight"]]
    with pytest.raises(DegenerateGeometry, match=r"shoulder_yaw undefined: zero-length vector E->A \(points OEDA = HipRight"):
        arm_angles_frame(pos)


def test_nan_coordinates_named():
    pos = one_frame(_pose())
    pos[JOINT_INDEX["ThumbRight"], 1] = np.nan
    with pytest.raises(DegenerateGeometry, match=r"point I \(ThumbRight\) has non-finite coordinates"):
        arm_angles_frame(pos)
    with pytest.raises(ValueError, match=r"shape \(25, 3\)"):
        arm_angles_frame(pos[:20])
    with pytest.raises(ValueError, match="arm must be 'right' or 'left'"):
        arm_angles_frame(one_frame(_pose()), "middle")


def test_untracked_and_degenerate_frames_in_a_recording():
    t = np.arange(6) / 30
    q = np.repeat(_pose()[None], 6, axis=0)
    rec = synthesize(t, q)
    pos, states = rec.positions.copy(), rec.states.copy()
    j = JOINT_INDEX["ElbowRight"]
    states[2, j], pos[2, j] = NOT_TRACKED, np.nan  # arm untracked in frame 2
    states[3, JOINT_INDEX["ThumbRight"]] = INFERRED
    E, A = pos[4, JOINT_INDEX["ShoulderRight"]], pos[4, j]
    pos[4, JOINT_INDEX["WristRight"]] = A + (A - E)  # straight arm in frame 4
    rec = replace(rec, positions=pos, states=states)
    a = arm_angles(rec)
    assert not a.valid[2].any() and a.valid[[0, 1, 5]].all()  # every angle uses the elbow
    assert np.all(np.isnan(a.q[~a.valid])) and np.all(np.isfinite(a.q[a.valid]))
    assert a.inferred[3].tolist() == [False] * 4 + [True] * 3
    assert not a.valid[4, 2] and not a.valid[4, 4] and a.valid[4, 3]
    assert (2, "shoulder_yaw", "joint ElbowRight not tracked") in a.issues
    assert (4, "elbow_roll", "E, A, B collinear (straight arm: plane EAB undefined)") in a.issues
    with pytest.raises(DegenerateGeometry, match=r"frame 2 \(t = 0.067 s\): shoulder_yaw undefined: joint ElbowRight not tracked"):
        arm_angles(rec, strict=True)


@pytest.mark.parametrize("name", ["Ges01_wavehand.csv", "Ges06_chickenwing.csv"])
@pytest.mark.parametrize("arm", ["right", "left"])
def test_real_recordings_angles_finite(name, arm):
    if not (KINECT / name).is_file():
        pytest.skip("../shared/kinect is absent")
    from admit_course.teleop.skeleton import load_recording

    a = arm_angles(load_recording(KINECT / name), arm)
    assert a.valid.mean() > 0.98
    assert np.all(np.isfinite(a.q[a.valid]))
    assert np.all((a.q[a.valid[:, 1], 1] >= 0) & (a.q[a.valid[:, 1], 1] <= np.pi))
