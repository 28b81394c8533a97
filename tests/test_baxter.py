"""The plant: construction, bad input, torque clipping, external force ground truth, render."""
import numpy as np
import pybullet as p
import pytest

from admit_course.checks import ArgumentError
from admit_course.robot.baxter import DEFAULT_POSTURE, Baxter, ExternalForce, JointFriction, Payload, SimulationDiverged


def test_default_is_the_papers_experiment(baxter):
    assert baxter.arm == "right" and baxter.active == ("e1", "w0")
    assert baxter.dt == 1e-3
    assert baxter.posture == pytest.approx(DEFAULT_POSTURE)
    assert list(baxter.effort) == [50.0, 15.0]


def test_vertical_force_gives_no_e1_torque_and_clear_w0_torque(baxter):
    baxter.reset()
    baxter.clear_forces()
    baxter.add_force(ExternalForce((0.0, 0.0, -10.0)))
    tau = baxter.external_torque()
    assert abs(tau[0]) < 1e-9  # e1 moves the forearm in a horizontal plane
    assert abs(tau[1]) > 1.0  # w0 feels it
    # ground truth against the nominal model's Jacobian, eq. (4) sign: τ_ext = −Jᵀ F
    J = baxter.model.jacobian(baxter.q, "right_gripper")
    assert np.allclose(tau, -J.T @ [0, 0, -10.0], atol=1e-10)
    baxter.clear_forces()


def test_external_force_enters_the_dynamics_as_eq4(baxter):
    """One step from rest: M q̈ + C q̇ + G + τ_ext = τ with q̈ from PyBullet's velocity change."""
    q0, dt = np.array([0.6, 0.3]), baxter.dt
    tau = np.array([2.0, -0.5])
    F = ExternalForce((3.0, -2.0, -10.0), link="right_gripper", point=(0.0, 0.01, 0.02))
    baxter.reset(q0)
    baxter.clear_forces()
    baxter.add_force(F)
    tau_ext = baxter.external_torque()
    baxter.step(tau)
    qdd = baxter.qd / dt  # semi-implicit Euler: q̇1 = q̇0 + dt q̈
    lhs = baxter.model.M(q0) @ qdd + baxter.model.G(q0) + tau_ext
    assert np.allclose(lhs, tau, atol=1e-6)
    baxter.clear_forces()
    baxter.reset()


def test_external_torque_and_push_match_the_general_jacobian(baxter):
    """The push's constant terms, computed once per force, give what the general path gives:
    ``external_torque`` = −Jᵀ F with PyBullet's Jacobian of the point (to rounding: the torque is
    the plant's exact model's, compiled), at every step and after the forces change."""
    F = ExternalForce((3.0, -2.0, -10.0), t_start=0.002, link="right_gripper", point=(0.0, 0.01, 0.02))
    baxter.reset(np.array([0.6, 0.3]))
    baxter.clear_forces()
    baxter.add_force(F)
    for k in range(4):
        expected = np.zeros(2) if k < 2 else -baxter._pybullet_jacobian(F.link, F.point).T @ np.asarray(F.force)
        assert np.abs(baxter.external_torque() - expected).max() <= 1e-12
        baxter.step(np.zeros(2))
    G = ExternalForce((0.0, 4.0, 0.0), link="right_gripper", point=(0.03, 0.0, 0.0))
    baxter.clear_forces()
    baxter.add_force(G)
    assert np.abs(baxter.external_torque() + baxter._pybullet_jacobian(G.link, G.point).T @ np.asarray(G.force)).max() <= 1e-12
    baxter.clear_forces()
    baxter.reset()


def test_friction_opposes_the_motion_in_the_step():
    """One step from a velocity: the joints receive τ − τ_f(q̇) (applied torque reported: τ)."""
    fr = JointFriction((0.5, 0.2), (0.3, 0.1), 0.01)
    q0, qd0, dt = np.array([0.6, 0.3]), np.array([0.4, -0.2]), 1e-3
    with Baxter(friction=fr) as b, Baxter() as free:
        b.reset(q0, qd0)
        free.reset(q0, qd0)
        tau = free.model.C(q0, qd0) @ qd0 + free.model.G(q0)
        assert np.array_equal(b.step(tau), tau)
        free.step(tau - fr.torque(qd0))
        assert np.allclose(b.qd, free.qd, rtol=0, atol=1e-12) and np.allclose(b.q, free.q, rtol=0, atol=1e-15)


def test_no_damping_in_the_plant(baxter):
    """Free motion from rest with τ = G(q): q̇ stays 0 (gravity exactly compensated, no friction);
    then with a velocity and τ = C q̇ + G the acceleration is 0 (no damping torque)."""
    q0, qd0 = np.array([0.8, -0.4]), np.array([0.5, -0.7])
    baxter.reset(q0, qd0)
    baxter.step(baxter.model.C(q0, qd0) @ qd0 + baxter.model.G(q0))
    assert np.allclose(baxter.qd, qd0, atol=1e-6)  # damping 0.7 would change q̇ by ~0.7*0.5/M*dt
    baxter.reset()


def test_clipping_is_reported(baxter):
    baxter.reset()
    applied = baxter.step([100.0, -100.0])
    assert list(applied) == [50.0, -15.0]
    assert baxter.clip_count == 1
    baxter.reset()


def test_posture_reports_all_seven_joints(baxter):
    baxter.reset([0.7, -0.2])
    post = baxter.posture
    assert set(post) == {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}
    assert post["e1"] == pytest.approx(0.7) and post["w0"] == pytest.approx(-0.2)
    assert post["w1"] == DEFAULT_POSTURE["w1"]
    baxter.reset()


def test_frozen_joints_do_not_move(baxter):
    """Everything but e1, w0 is fixed in the URDF PyBullet loaded (no motors needed)."""
    n = p.getNumJoints(baxter.body, physicsClientId=baxter._client)
    movable = [i for i in range(n) if p.getJointInfo(baxter.body, i, physicsClientId=baxter._client)[2] != p.JOINT_FIXED]
    assert sorted(movable) == sorted(baxter.joint_indices)


def test_render_returns_an_rgb_image(baxter):
    img = baxter.render(64, 48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not a blank image


def test_payload_changes_the_plant_not_the_nominal_model(baxter):
    with Baxter(payload=Payload(mass=1.0)) as b:
        q = b.q
        assert np.array_equal(b.model.G(q), baxter.model.G(q))  # nominal model: no payload
        dG = b.true_model.G(q) - b.model.G(q)
        J = b.model.jacobian(q, "right_gripper")
        assert np.allclose(dG, -J.T @ (1.0 * b.model.gravity), atol=1e-9)  # a point mass at the gripper
        G_pb = p.calculateInverseDynamics(b.body, list(q), [0.0, 0.0], [0.0, 0.0], physicsClientId=b._client)
        assert np.allclose(G_pb, b.true_model.G(q), atol=1e-8)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(active=("e1", "xx")), "unknown joint names"),
        (dict(active=("e1", "e1")), "repeated joint names"),
        (dict(active=("w0", "e1")), "base to tip"),
        (dict(active=()), "at least one"),
        (dict(arm="middle"), "arm must be"),
        (dict(dt=0.0), "Baxter dt must be a finite number > 0, got 0.0"),
        (dict(dt=-1e-3), "Baxter dt must be a finite number > 0"),
        (dict(dt="0.001"), r"Baxter dt must be a finite number > 0, got '0.001' \(str\)"),
        (dict(max_speed="50"), r"Baxter max_speed must be a finite number \(or inf\) > 0, got '50' \(str\)"),
        (dict(max_speed=0.0), r"Baxter max_speed must be a finite number \(or inf\) > 0, got 0.0"),
        (dict(max_speed=float("nan")), r"Baxter max_speed must be a finite number \(or inf\) > 0, got nan"),
        (dict(posture={"s0": None}), r"posture\['s0'\] \(rad\) must be a finite number, got None"),
        (dict(posture={"s0": "0.1"}), r"posture\['s0'\] \(rad\) must be a finite number, got '0.1' \(str\)"),
        (dict(other_arm={"e1": "1"}), r"other_arm\['e1'\] \(rad\) must be a finite number, got '1'"),
        (dict(posture={"e1": 3.0}), r"posture\['e1'\]"),
        (dict(posture={"elbow": 0.0}), "unknown joint names in posture"),
        (dict(other_arm={"s1": -5.0}), r"other_arm\['s1'\]"),
    ],
)
def test_bad_construction_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Baxter(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(payload=1.0), r"payload must be a Payload \(mass, link, offset, inertia\), got 1.0 \(float\)"),
        (dict(friction=(1, 2)), r"friction must be a JointFriction \(viscous, coulomb, v_s\), got \(1, 2\) \(tuple\)"),
        (dict(posture=[0.0] * 7), "posture must be a dict of joint angles"),
    ],
)
def test_wrong_type_of_construction_argument_is_named(kwargs, match):
    with pytest.raises(TypeError, match=match):
        Baxter(**kwargs)


def test_infinite_speed_bound_is_no_bound():
    with Baxter(max_speed=float("inf")) as b:
        assert b.max_speed == float("inf")


@pytest.mark.parametrize("link, chain", [
    ("head", r"\['head_pan'\], all frozen"),
    ("right_upper_shoulder", r"\['right_s0'\], all frozen"),    # before e1: only the frozen s0 moves it
    ("left_gripper", r"\['left_w2', .*'left_s0'\], all frozen"),  # the other arm
    ("pedestal", r"it is fixed to the base \(no joint between them\)"),
])
def test_a_link_no_active_joint_moves_is_refused(baxter, link, chain):
    """A payload or a push there would change nothing the active joints feel: refused, naming the
    link, the joints that would move it and the active joints."""
    active = r"and the active joints are \['right_e1', 'right_w0'\]"
    with pytest.raises(ValueError, match=rf"^Payload.link '{link}' is moved by no active joint: .*{chain}, {active}; "
                                         r"a payload there would change nothing"):
        Baxter(payload=Payload(mass=20.0, link=link))
    with pytest.raises(ValueError, match=rf"^ExternalForce.link '{link}' is moved by no active joint: .*{chain}, "
                                         rf"{active}; a force there gives no joint torque"):
        baxter.add_force(ExternalForce((0.0, 200.0, 0.0), link=link))
    assert baxter.forces == []


def test_links_the_active_joints_move_are_accepted():
    """``right_lower_elbow`` is e1's child link (e1 moves it), the added ``payload`` link moves with
    its parent; with s0 active the upper shoulder moves too."""
    with Baxter(payload=Payload(mass=1.0, link="right_lower_elbow")) as b:
        b.add_force(ExternalForce((0.0, 10.0, 0.0), link="right_lower_elbow", point=(0.1, 0.0, 0.0)))
        b.add_force(ExternalForce((0.0, 0.0, -10.0), link="payload"))
        assert abs(b.external_torque()[0]) > 0.1
    with Baxter(active=("s0",), payload=Payload(mass=1.0, link="right_upper_shoulder")) as b:
        b.add_force(ExternalForce((0.0, 10.0, 0.0), link="right_upper_shoulder", point=(0.1, 0.0, 0.0)))
        assert b.external_torque()[0] != 0.0


def test_partial_posture_keeps_the_other_default_joints():
    with Baxter(posture={"e1": 0.5}) as b:
        assert b.posture == pytest.approx(DEFAULT_POSTURE | {"e1": 0.5})


def test_bad_payload_and_point():
    with pytest.raises(ValueError, match="Payload.inertia must be a finite number > 0, got -1.0"):
        Payload(inertia=-1.0)
    with pytest.raises(ValueError, match=r"Payload.inertia must be a finite number > 0, got None \(NoneType\)"):
        Payload(inertia=None)
    with pytest.raises(ValueError, match=r"Payload.mass must be a finite number > 0, got '1' \(str\)"):
        Payload(mass="1")
    with pytest.raises(ValueError, match=r"Payload.offset must be 3 finite numbers \(m\), got '000'"):
        Payload(offset="000")
    with pytest.raises(TypeError, match=r"Payload.link must be a URDF link name \(a str\), got None"):
        Payload(link=None)
    with pytest.raises(ValueError, match="Payload.offset must be 3 finite"):
        Payload(offset=(0.0, np.nan, 0.0))
    with pytest.raises(ValueError, match="point must be 3 finite"):
        ExternalForce((0.0, 0.0, 1.0), point=(np.nan, 0.0, 0.0))


def test_reset_outside_the_limits_raises(baxter):
    with pytest.raises(ValueError, match=r"reset: q\['e1'\] = 3.5 is outside the joint limits"):
        baxter.reset([3.5, 0.0])


def test_bad_torque_raises(baxter):
    with pytest.raises(ArgumentError, match=r"^tau must have shape \(2,\), got \(3,\) for active joints \('e1', 'w0'\)$"):
        baxter.step([1.0, 2.0, 3.0])
    with pytest.raises(ArgumentError, match=r"^tau contains non-finite values: \[nan +0\.\] for active joints"):
        baxter.step([np.nan, 0.0])
    with pytest.raises(ArgumentError, match=r"tau must have shape \(2,\), got \(\)"):
        baxter.step(np.float64(1.0))
    with pytest.raises(ArgumentError, match=r"qd must have shape \(2,\), got \(1,\)"):
        baxter.reset(qd=[0.0])


def test_bad_force_raises(baxter):
    with pytest.raises(ValueError, match="force must be 3 finite"):
        ExternalForce((0.0, np.nan, 1.0))
    with pytest.raises(ValueError, match=r"ExternalForce.force must be 3 finite numbers \(N\), got \('0', '0', '1'\)"):
        ExternalForce(force=("0", "0", "1"))
    with pytest.raises(ValueError, match=r"ExternalForce.point must be 3 finite numbers \(m\), got 'abc'"):
        ExternalForce((0.0, 0.0, 1.0), point="abc")
    with pytest.raises(ValueError, match=r"ExternalForce.t_start must be a finite number, got '1' \(str\)"):
        ExternalForce((0.0, 0.0, 1.0), t_start="1")
    with pytest.raises(ValueError, match=r"ExternalForce.t_end must be a finite number \(or inf\), got None"):
        ExternalForce((0.0, 0.0, 1.0), t_end=None)
    with pytest.raises(TypeError, match=r"ExternalForce.link must be a URDF link name \(a str\), got 3 \(int\)"):
        ExternalForce((0.0, 0.0, 1.0), link=3)
    with pytest.raises(TypeError, match=r"force must be an ExternalForce, got \(0, 0, 1\)"):
        baxter.add_force((0, 0, 1))
    with pytest.raises(ValueError, match="t_end > t_start"):
        ExternalForce((0.0, 0.0, 1.0), t_start=2.0, t_end=1.0)
    with pytest.raises(ValueError, match="unknown link"):
        baxter.add_force(ExternalForce((0.0, 0.0, 1.0), link="no_link"))


def test_bad_method_arguments_are_named(baxter):
    with pytest.raises(ValueError, match=r"render width \(px\) must be an integer >= 1, got '10' \(str\)"):
        baxter.render(width="10")
    with pytest.raises(ValueError, match=r"render height \(px\) must be an integer >= 1, got 0"):
        baxter.render(64, 0)
    with pytest.raises(ValueError, match=r"external_torque t \(s\) must be a finite number, got '1' \(str\)"):
        baxter.external_torque("1")
    with pytest.raises(ValueError, match=r"limit_contacts: q must have shape \(2,\) or \(N, 2\) for active joints "
                                         r"\('e1', 'w0'\), got \(3,\)"):
        baxter.limit_contacts([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"got \(5, 3\)"):
        baxter.limit_contacts(np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"q contains non-finite values"):
        baxter.limit_contacts([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"limit_contacts: q must be finite angles \(rad\) of shape \(N, 2\)"):
        baxter.limit_contacts(np.array([[0.0, np.nan]]))
    at = baxter.limit_contacts(np.array([[baxter.lower[0], 0.0], [0.5, baxter.upper[1]]]))
    assert at.tolist() == [[True, False], [False, True]]


def test_divergence_stops_with_step_and_time():
    with Baxter(max_speed=0.5) as b:
        with pytest.raises(SimulationDiverged, match=r"step \d+ \(t = [0-9.]+ s\)"):
            for _ in range(2000):
                b.step([0.0, 15.0])


def test_joint_limits_are_hard_stops(baxter):
    """Driving e1 below its lower limit (−0.05 rad) stops it there (documented behaviour)."""
    baxter.reset([0.0, 0.1])
    for _ in range(1500):
        q, qd = baxter.q, baxter.qd
        baxter.step(baxter.model.G(q) + 100.0 * (np.array([-0.4, 0.1]) - q) - 10.0 * qd)
    assert baxter.q[0] == pytest.approx(baxter.lower[0], abs=5e-3)
    baxter.reset()
