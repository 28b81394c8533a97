"""The compiled nominal model (admit_course.robot._fast_rigid_body): the Python RigidBodyModel's
algorithm, equal to it to 1e-12 on random states and to PyBullet's own dynamics; the momentum
observer takes it in place of the Python model."""
import numpy as np
import pybullet as p
import pytest

from admit_course.robot._fast_rigid_body import FastRigidBodyModel, pack_model
from admit_course.robot.baxter import Baxter, Payload
from admit_course.robot.dynamics import RigidBodyModel
from admit_course.robot.urdf import ARM_JOINTS

TOL = 1e-12


@pytest.fixture(scope="module")
def arm():
    b = Baxter(arm="left", active=ARM_JOINTS, payload=Payload(1.0, "left_gripper", (0.0, 0.0, 0.05), 0.002))
    yield b
    b.close()


@pytest.fixture(scope="module")
def fast(arm):
    return FastRigidBodyModel(arm.model)


def _states(b, n=25, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(b.lower, b.upper), rng.uniform(-2, 2, b.n), rng.uniform(-3, 3, b.n)


def _close(a, b, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.abs(a - b).max() <= tol * max(1.0, np.abs(b).max()), np.abs(a - b).max()


def test_equal_to_the_python_model_on_random_states(arm, fast):
    m = arm.model
    for q, qd, qdd in _states(arm):
        M, C, G = fast.terms(q, qd)
        _close(M, m.M(q))
        _close(C, m.C(q, qd))
        _close(G, m.G(q))
        _close(fast.M(q), m.M(q))
        _close(fast.G(q), m.G(q))
        _close(fast.C(q, qd), m.C(q, qd))
        _close(fast.dM(q), m.dM(q))
        _close(fast.Mdot(q, qd), m.Mdot(q, qd))
        _close(fast.inverse_dynamics(q, qd, qdd), m.inverse_dynamics(q, qd, qdd))


def test_the_payload_model_and_other_joint_sets(arm):
    # the plant's true model (URDF with the payload link), and fewer joints of the other arm
    for model in (arm.true_model,):
        f = FastRigidBodyModel(model)
        for q, qd, _ in _states(arm, 5, seed=3):
            for a, b in zip(f.terms(q, qd), model.terms(q, qd)):
                _close(a, b)
    for active in (("e1", "w0"), ("s1", "e0", "e1"), ("s0", "w2")):
        with Baxter(arm="right", active=active) as b:
            f = FastRigidBodyModel(b.model)
            for q, qd, _ in _states(b, 5, seed=4):
                for x, y in zip(f.terms(q, qd), b.model.terms(q, qd)):
                    _close(x, y)


def test_joint_axes_off_z_take_the_rodrigues_branch(arm):
    # every Baxter joint turns about its frame's z axis; tilt them to exercise the general rotation
    m = arm.model
    rng = np.random.default_rng(7)
    axes = rng.normal(size=(m.n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    tilted = RigidBodyModel(m.joint_names, m.fixed, axes, m.mass, m.com, m.inertia, m.link_body, m.gravity)
    f = FastRigidBodyModel(tilted)
    for q, qd, _ in _states(arm, 8, seed=5):
        for a, b in zip(f.terms(q, qd), tilted.terms(q, qd)):
            _close(a, b)
        _close(f.dM(q), tilted.dM(q))


def test_kernel_layout_for_the_observer(arm, fast):
    n = arm.n
    q, qd, _ = next(_states(arm, 1, seed=9))
    out = np.full(2 * n * n + n, np.nan)
    fast.kernel.terms_into(q, qd, out)
    M, C, G = arm.model.terms(q, qd)
    _close(out[: n * n], M.ravel())
    _close(out[n * n: 2 * n * n], C.ravel())
    _close(out[2 * n * n:], G)
    _close(fast.kernel.mass(q), M)
    _close(fast.kernel.gravity(q), G)
    q_ro = q.copy()
    q_ro.setflags(write=False)           # the plant's state is read-only
    fast.kernel.terms_into(q_ro, qd, out)
    _close(out[2 * n * n:], G)


def test_against_pybullet_mass_matrix_and_inverse_dynamics():
    with Baxter(arm="left", active=ARM_JOINTS) as b:
        f = FastRigidBodyModel(b.model)
        z = np.zeros(b.n)

        def pb(fn, *v):
            return np.asarray(fn(b.body, *[list(map(float, x)) for x in v], physicsClientId=b._client))

        for q, qd, qdd in _states(b, 10, seed=1):
            assert np.abs(f.M(q) - pb(p.calculateMassMatrix, q)).max() <= 1e-8
            assert np.abs(f.G(q) - pb(p.calculateInverseDynamics, q, z, z)).max() <= 1e-8
            assert np.abs(f.C(q, qd) @ qd + f.G(q) - pb(p.calculateInverseDynamics, q, qd, z)).max() <= 1e-8
            assert np.abs(f.inverse_dynamics(q, qd, qdd) - pb(p.calculateInverseDynamics, q, qd, qdd)).max() <= 1e-8


def test_mdot_is_c_plus_ct(fast, arm):
    for q, qd, _ in _states(arm, 5, seed=2):
        C = fast.C(q, qd)
        _close(fast.Mdot(q, qd), C + C.T, 1e-12)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_observer_gives_the_same_estimates_with_either_model(arm, fast, backend):
    from admit_course.estimation.observer import MomentumObserver

    obs = {name: MomentumObserver.from_bandwidth(m, 1e-3, 150.0, discretization="euler", backend=backend)
           for name, m in (("python", arm.model), ("fast", fast))}
    rng = np.random.default_rng(11)
    q, qd = arm.q.copy(), np.zeros(arm.n)
    for o in obs.values():
        o.reset(q, qd)
    for _ in range(60):
        q = q + 1e-3 * qd
        qd = qd + 1e-3 * rng.normal(size=arm.n)
        tau = rng.normal(size=arm.n)
        a, b = obs["python"].update(q, qd, tau), obs["fast"].update(q, qd, tau)
        _close(b, a, 1e-12)


@pytest.mark.parametrize("discretization", ["foh", "euler"])
def test_the_observer_step_in_one_call_equals_its_two_calls(arm, fast, discretization):
    """On the compiled model the observer takes the model's terms and its step in one compiled
    call: the same estimates, bit for bit, as the model's ``terms_into`` then the step (the
    observer's path on any other compiled model), and a non-finite input is still named."""
    from admit_course.estimation.observer import MomentumObserver, ObserverError

    class Other:                         # the same kernel, not recognised as the rigid-body model's
        def __init__(self, kernel):
            self.kernel = kernel

        def terms_into(self, q, qd, out):
            self.kernel.terms_into(q, qd, out)

    obs = {how: MomentumObserver.from_bandwidth(fast, 1e-3, 150.0, discretization=discretization) for how in "ab"}
    rng = np.random.default_rng(12)
    q, qd = arm.q.copy(), np.zeros(arm.n)
    for o in obs.values():
        o.reset(q, qd)
    assert obs["a"]._rigid is not None
    obs["b"]._rigid, obs["b"]._kernel = None, Other(fast.kernel)
    for _ in range(60):
        q = q + 1e-3 * qd
        qd = qd + 1e-3 * rng.normal(size=arm.n)
        tau = rng.normal(size=arm.n)
        np.testing.assert_array_equal(obs["a"].update(q, qd, tau), obs["b"].update(q, qd, tau))
    with pytest.raises(ObserverError, match="qd contains non-finite values"):
        obs["a"].update(q, np.full(arm.n, np.nan), tau)


def test_argument_checks(arm, fast):
    with pytest.raises(ValueError, match="q"):
        fast.M(np.zeros(3))
    with pytest.raises(ValueError, match="qd"):
        fast.terms(np.zeros(7), np.array([0.0] * 6 + [np.nan]))
    with pytest.raises(TypeError, match="RigidBodyModel"):
        FastRigidBodyModel(fast)
    assert fast.n == 7 and fast.joint_names == arm.model.joint_names
    assert pack_model(arm.model).shape == (47 * 7 + 3,)
    # the kinematic helpers are the Python model's
    q = arm.q
    np.testing.assert_array_equal(fast.jacobian(q, "left_gripper"), arm.model.jacobian(q, "left_gripper"))
    np.testing.assert_array_equal(fast.link_pose(q, "left_wrist"), arm.model.link_pose(q, "left_wrist"))
