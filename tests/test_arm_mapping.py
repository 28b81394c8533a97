"""Tests of admit_course.teleop.arm_mapping against the URDF's forward kinematics."""
import numpy as np
import pytest

from admit_course.teleop.arm_mapping import (
    MAPPING, baxter_axes, clip_to_limits, from_baxter, mapping_table, mount_yaw, to_baxter, to_baxter_rates,
)
from admit_course.teleop.geometry import arm_angles_points, mirror
from admit_course.robot.urdf import ARM_JOINTS, joint_limits

REFLECT_Y = np.diag([1.0, -1.0, 1.0])


def _random_baxter(rng, lim):
    q = np.array([rng.uniform(*lim[j]) for j in ARM_JOINTS])
    q[1] = rng.uniform(-1.3, 1.0)  # keep the upper arm off the vertical (shoulder yaw defined)
    q[3] = rng.uniform(0.2, 2.5)  # elbow bent (shoulder roll defined)
    return q


@pytest.mark.parametrize("arm", ["right", "left"])
def test_proximal_rows_exact_against_urdf_fk(arm):
    """Points along Baxter's own upper arm (e0 axis) and forearm (w0 axis), with the trunk axis
    down and the other shoulder across (robot y), give human angles that map back to the same
    s0, s1, e0, e1 (URDF rpy values are printed to 4-5 digits: agreement to 1e-9)."""
    rng = np.random.default_rng(0)
    across = np.array([0, 1.0, 0]) * (1 if arm == "right" else -1)
    lim = joint_limits(arm)
    for _ in range(100):
        qb = _random_baxter(rng, lim)
        ax = baxter_axes(qb, arm)
        E = ax["s1"][0]
        P = {"E": E, "O": E - [0, 0, 0.5], "D": E + 0.4 * across, "A": E + 0.3 * ax["e0"][1]}
        P["B"] = P["A"] + 0.25 * ax["w0"][1]
        P["I"], P["K"] = P["B"] + [0.05, 0.02, 0.03], P["B"] + [0.1, -0.05, 0.08]
        if arm == "left":  # geometry convention: the left arm is computed on the mirror image
            P = {k: mirror(v) for k, v in P.items()}
        q, valid, _ = arm_angles_points(P)
        assert valid[:4].all()
        back = to_baxter(q, arm)
        err = np.angle(np.exp(1j * (back[:4] - qb[:4])))
        assert np.max(np.abs(err)) < 1e-9


def test_mirror_rule_left_arm_is_the_reflected_right_arm():
    """The same human angles drive the left arm to the mirror image (about the robot's x-z
    plane) of the right arm: every joint origin reflects (checks the sign of all 7 rows)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        qh = rng.uniform(-1, 1, 7) + [0, 1.5, 0, 2.0, 0, 0, 0]
        R, L = baxter_axes(to_baxter(qh, "right"), "right"), baxter_axes(to_baxter(qh, "left"), "left")
        for j in ARM_JOINTS:
            np.testing.assert_allclose(L[j][0], REFLECT_Y @ R[j][0], atol=1e-9)
            # axes are lines (pseudo-vectors flip): parallel up to sign
            assert abs(abs(L[j][1] @ (REFLECT_Y @ R[j][1])) - 1) < 1e-9


def test_mount_yaw_and_table():
    assert mount_yaw("right") == pytest.approx(-0.7854) and mount_yaw("left") == pytest.approx(0.7854)
    tab = mapping_table("left")
    assert [r["baxter"] for r in tab] == list(ARM_JOINTS)
    assert tab[0]["gain"] == -1 and tab[0]["offset"] == pytest.approx(np.pi / 2 - 0.7854)
    assert tab[3] == {"baxter": "e1", "human": "elbow_pitch", "gain": -1.0, "offset": pytest.approx(np.pi)}
    assert set(m[0] for m in MAPPING.values()) == {
        "shoulder_yaw", "shoulder_pitch", "shoulder_roll", "elbow_pitch", "elbow_roll", "wrist_yaw", "wrist_pitch"}


@pytest.mark.parametrize("arm", ["right", "left"])
def test_inverse_and_rates(arm):
    rng = np.random.default_rng(2)
    qh = rng.normal(size=(10, 7))
    np.testing.assert_allclose(from_baxter(to_baxter(qh, arm), arm), qh, atol=1e-12)
    # rates are the derivative of the affine map (finite difference)
    d = rng.normal(size=7)
    np.testing.assert_allclose((to_baxter(qh[0] + 1e-6 * d, arm) - to_baxter(qh[0], arm)) / 1e-6,
                               to_baxter_rates(d, arm), atol=1e-6)


def test_paper_posture_elbow():
    """Horizontal arm 45 degrees forward of sideways, palm plane: s0 = 0, s1 = 0, e1 = pi - q4."""
    qh = np.array([np.pi / 2 - 0.7854, np.pi / 2, np.pi / 2, np.pi - 0.3, 0.1, 0, 0])
    qb = to_baxter(qh, "right")
    np.testing.assert_allclose(qb[:5], [0, 0, np.pi / 2, 0.3, 0.1], atol=1e-12)


def test_clipping_is_reported():
    lim = joint_limits("right")
    q = np.zeros((5, 7))
    q[1, 3] = -0.5  # e1 below its lower limit -0.05
    q[2, 1] = 2.0  # s1 above 1.047
    out, mask, rep = clip_to_limits(q, "right", margin=0.01)
    assert rep.clipped["e1"] == 1 and rep.clipped["s1"] == 1 and rep.total == 2
    assert out[1, 3] == pytest.approx(lim["e1"][0] + 0.01) and out[2, 1] == pytest.approx(lim["s1"][1] - 0.01)
    assert mask.sum() == 2 and rep.max_excess["s1"] == pytest.approx(2.0 - (lim["s1"][1] - 0.01))
    assert "e1: 1 samples" in rep.summary() and "s1: 1 samples" in rep.summary()
    _, _, rep0 = clip_to_limits(np.zeros((2, 7)) + [0, 0, 0, 0.5, 0, 0, 0], "right")
    assert rep0.total == 0 and "no target outside" in rep0.summary()


def test_bad_input():
    with pytest.raises(ValueError, match="arm must be 'right' or 'left'"):
        to_baxter(np.zeros(7), "both")
    with pytest.raises(ValueError, match=r"q_human must have 7 angles in its last axis .*got shape \(6,\)"):
        to_baxter(np.zeros(6))
    with pytest.raises(ValueError, match=r"q_baxter must have 7 joints .* got \(3, 2\)"):
        clip_to_limits(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="leaves no room"):
        clip_to_limits(np.zeros(7), margin=2.0)
    with pytest.raises(ValueError, match=r"margin must be a finite angle >= 0 rad, got -0.1"):
        clip_to_limits(np.zeros(7), margin=-0.1)
    q = np.zeros((4, 7))
    q[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"joint w0 is not finite at sample \(2,\)"):
        clip_to_limits(q)
    assert np.isnan(to_baxter(np.full(7, np.nan))).all()  # NaN stays marked, never replaced
