"""The nominal model (admit_course.robot.dynamics) against PyBullet's own dynamics and finite differences."""
import numpy as np
import pybullet as p
import pytest

from admit_course.checks import ArgumentError
from admit_course.robot.baxter import Baxter

CASES = [("right", ("e1", "w0")), ("left", ("e1", "w0")), ("right", ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{len(c[1])}")
def plant(request):
    arm, active = request.param
    b = Baxter(arm=arm, active=active)
    yield b
    b.close()


def _random_states(b, k=5, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        q = rng.uniform(np.maximum(b.lower, -2.5), np.minimum(b.upper, 2.5))
        qd = rng.uniform(-2, 2, b.n)
        yield q, qd, rng.uniform(-3, 3, b.n)


def _pb(b, fn, *vecs):
    return np.asarray(fn(b.body, *[list(map(float, v)) for v in vecs], physicsClientId=b._client))


def test_mass_matrix_matches_pybullet(plant):
    for q, _, _ in _random_states(plant):
        M_pb = _pb(plant, p.calculateMassMatrix, q)
        assert np.abs(plant.model.M(q) - M_pb).max() <= 1e-8
        assert np.allclose(plant.model.M(q), plant.model.M(q).T, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(plant.model.M(q)) > 0)


def test_gravity_matches_pybullet_inverse_dynamics(plant):
    z = np.zeros(plant.n)
    for q, _, _ in _random_states(plant):
        G_pb = _pb(plant, p.calculateInverseDynamics, q, z, z)
        assert np.abs(plant.model.G(q) - G_pb).max() <= 1e-8


def test_coriolis_times_qd_matches_pybullet_inverse_dynamics(plant):
    z = np.zeros(plant.n)
    for q, qd, qdd in _random_states(plant, seed=1):
        h_pb = _pb(plant, p.calculateInverseDynamics, q, qd, z)  # C q̇ + G
        assert np.abs(plant.model.C(q, qd) @ qd + plant.model.G(q) - h_pb).max() <= 1e-8
        tau_pb = _pb(plant, p.calculateInverseDynamics, q, qd, qdd)
        assert np.abs(plant.model.inverse_dynamics(q, qd, qdd) - tau_pb).max() <= 1e-8


def test_mdot_equals_c_plus_ct_by_finite_differences(plant):
    h = 1e-6
    for q, qd, _ in _random_states(plant, seed=2):
        Mdot_fd = (plant.model.M(q + h * qd) - plant.model.M(q - h * qd)) / (2 * h)  # d/dt M(q(t))
        C = plant.model.C(q, qd)
        assert np.abs(Mdot_fd - (C + C.T)).max() <= 1e-6  # eq. (8)
        S = Mdot_fd - 2 * C
        assert np.abs(S + S.T).max() <= 1e-6  # Ṁ − 2C skew-symmetric


def test_jacobian_matches_finite_differences_and_pybullet(plant):
    h = 1e-6
    link = f"{plant.arm}_gripper"
    pt = np.array([0.01, -0.02, 0.03])
    for q, _, _ in _random_states(plant, k=3, seed=3):
        J = plant.model.jacobian(q, link, pt)
        J_fd = np.zeros_like(J)
        for i in range(plant.n):
            dq = np.zeros(plant.n)
            dq[i] = h
            pos = lambda qq: plant.model.link_pose(qq, link) @ np.r_[pt, 1.0]  # noqa: E731
            J_fd[:, i] = (pos(q + dq) - pos(q - dq))[:3] / (2 * h)
        assert np.abs(J - J_fd).max() <= 1e-8
        plant.reset(q)
        assert np.abs(J - plant._pybullet_jacobian(link, pt)).max() <= 1e-9
    plant.reset()


def test_model_rejects_bad_input(plant):
    with pytest.raises(ArgumentError, match=rf"^q must have shape \({plant.n},\), got \({plant.n + 1},\)$"):
        plant.model.M(np.zeros(plant.n + 1))
    with pytest.raises(ArgumentError, match=r"^q contains non-finite values: \[nan"):
        plant.model.G(np.full(plant.n, np.nan))
    with pytest.raises(ArgumentError, match=rf"^qd must have shape \({plant.n},\), got \(1,\)$"):
        plant.model.C(np.zeros(plant.n), [0.0])
    with pytest.raises(ValueError, match="unknown link"):
        plant.model.jacobian(np.zeros(plant.n), "no_such_link")
