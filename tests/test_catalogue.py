"""The catalogue model (admit_course.robot.catalogue): the URDF's inertial data perturbed, seeded,
physically valid, against the URDF's own model and PyBullet's."""
import numpy as np
import pybullet as p
import pytest

from admit_course.estimation.observer import MomentumObserver
from admit_course.robot.baxter import Baxter
from admit_course.robot.catalogue import (Perturbation, catalogue_model, catalogue_model_for, model_mismatch,
                                          perturb_link, perturb_robot)
from admit_course.robot.dynamics import build_model
from admit_course.robot.urdf import ARM_JOINTS, parse_urdf

ROBOT = parse_urdf()


@pytest.fixture(scope="module")
def plant():
    b = Baxter(arm="right", active=ARM_JOINTS)
    yield b
    b.close()


def _moments(I):
    return np.linalg.eigvalsh(I)


def test_zero_perturbation_reproduces_the_urdf_exactly(plant):
    cat = perturb_robot(ROBOT, mass=0.0, com=0.0, inertia=0.0, seed=3)
    for name, L in ROBOT.links.items():
        C = cat.links[name]
        assert C.mass == L.mass and np.array_equal(C.com, L.com) and np.array_equal(C.inertia, L.inertia), name
    model = catalogue_model_for(plant, Perturbation(0.0, 0.0, 0.0))
    for attr in ("mass", "com", "inertia", "fixed", "axes"):
        assert np.array_equal(getattr(model, attr), getattr(plant.model, attr)), attr


def test_perturbation_stays_within_its_bounds_and_is_physically_valid():
    bounds = Perturbation(mass=0.2, com=0.02, inertia=0.3, seed=5)
    cat = perturb_robot(ROBOT, bounds)
    changed = 0
    for name, L in ROBOT.links.items():
        C = cat.links[name]
        if L.mass == 0:
            assert C is L
            continue
        s = C.mass / L.mass
        assert abs(s - 1) <= bounds.mass + 1e-12, name
        assert np.abs(C.com - L.com).max() <= bounds.com + 1e-15, name
        assert np.abs(C.inertia - C.inertia.T).max() <= 1e-14 * np.abs(C.inertia).max()   # as symmetric as the URDF's
        w = _moments(C.inertia)
        assert w.min() >= -1e-15 * max(1.0, w.max()), name                   # positive semi-definite
        if _moments(L.inertia).min() > 0:
            assert w.min() > 0, name                                           # definite where the URDF's is
        assert w[2] <= w[0] + w[1] + 1e-15, name                              # triangle inequality
        # each principal moment within the mass scaling times the shape bound (moments are sums of two L's)
        w0 = _moments(L.inertia)
        assert np.all(w <= s * (1 + bounds.inertia) * w0 + 1e-15) and np.all(w >= s * (1 - bounds.inertia) * w0 - 1e-15)
        changed += s != 1
    assert changed >= 50      # every link with mass is drawn


def test_seeded_reproducible_and_seeds_differ():
    a, b, c = (perturb_robot(ROBOT, seed=s) for s in (7, 7, 8))
    n = "right_lower_forearm"
    assert a.links[n].mass == b.links[n].mass and np.array_equal(a.links[n].inertia, b.links[n].inertia)
    assert a.links[n].mass != c.links[n].mass


def test_perturb_link_matches_a_point_mass_body_built_by_hand():
    # four point masses on the axes: second moments known in closed form
    from admit_course.robot.urdf import Link
    m, a, b, c = 2.0, 0.1, 0.2, 0.3
    L = np.array([m * a**2 / 2, m * b**2 / 2, m * c**2 / 2])          # ∫x² dm, ∫y² dm, ∫z² dm of ±a, ±b, ±c pairs
    I = np.diag([L[1] + L[2], L[0] + L[2], L[0] + L[1]])
    link = Link("box", m, np.zeros(3), I)
    out = perturb_link(link, 0.1, [0.01, 0, 0], [0.2, 0.2, 0.2])      # the same shape, 10 % heavier, 20 % wider
    np.testing.assert_allclose(out.inertia, 1.1 * 1.2 * I, rtol=1e-13)
    assert out.mass == pytest.approx(2.2) and out.com[0] == pytest.approx(0.01)
    # one second moment changed: the principal frame is the axes', ordered by ascending moment (z, y, x here)
    out = perturb_link(link, 0.0, [0, 0, 0], [0.0, 0.0, 0.5])          # the smallest moment's frame axis is z ...
    L2 = L * np.array([1.0, 1.0, 1.0])
    L2[np.argsort(np.diag(I))[2]] *= 1.5                               # ... the largest moment's, x: L_x grows
    np.testing.assert_allclose(out.inertia, np.diag([L2[1] + L2[2], L2[0] + L2[2], L2[0] + L2[1]]), rtol=1e-13)


def test_bad_perturbations_are_refused():
    with pytest.raises(ValueError, match="mass must be >= 0"):
        Perturbation(mass=-0.1)
    with pytest.raises(ValueError, match="mass must be < 1"):
        Perturbation(mass=1.0)
    with pytest.raises(ValueError, match="com must be a finite number"):
        Perturbation(com=float("nan"))
    with pytest.raises(ValueError, match="seed"):
        Perturbation(seed=-1)
    with pytest.raises(ValueError, match="unknown key"):
        Perturbation.from_config({"mass": 0.1, "masses": 0.1})
    with pytest.raises(TypeError, match="not both"):
        perturb_robot(ROBOT, Perturbation(), mass=0.1)


def test_catalogue_differs_from_pybullet_by_the_expected_amount(plant):
    """The URDF's model equals PyBullet's (test_dynamics); the catalogue's differs from it by a few
    per cent in gravity and inertia at the ±10 % / ±1 cm default, and more at ±20 % / ±2 cm."""
    rng = np.random.default_rng(0)
    qs = [rng.uniform(np.maximum(plant.lower, -2), np.minimum(plant.upper, 2)) for _ in range(4)]
    for q in qs:   # the reference itself is PyBullet's
        G_pb = np.asarray(p.calculateInverseDynamics(plant.body, list(q), [0.0] * 7, [0.0] * 7,
                                                     physicsClientId=plant._client))
        np.testing.assert_allclose(plant.model.G(q), G_pb, atol=1e-8)
    small = model_mismatch(catalogue_model_for(plant), plant.model, qs)
    large = model_mismatch(catalogue_model_for(plant, mass=0.2, com=0.02, inertia=0.2), plant.model, qs)
    assert 0.005 < small["gravity_rel_max"] < 0.15, small
    assert 0.005 < small["mass_matrix_rel_max"] < 0.15, small
    assert small["body_mass_rel_max"] <= 0.10 + 1e-12
    assert large["gravity_rel_max"] > small["gravity_rel_max"]


def test_an_observer_runs_on_the_catalogue_model(plant):
    model = catalogue_model_for(plant, seed=2)
    obs = MomentumObserver.from_bandwidth(model, plant.dt, 30.0, backend="numpy")
    q = np.array([0.0, -0.3, 0.0, 1.0, 0.0, 0.5, 0.0])
    obs.reset(q, np.zeros(7))
    for _ in range(300):   # held still with the *true* gravity torque: the observer reads the model's error
        tau_hat = obs.update(q, np.zeros(7), plant.model.G(q))
    np.testing.assert_allclose(tau_hat, plant.model.G(q) - model.G(q), rtol=0.05, atol=1e-3)   # eq. (4): τ − G_model
    # and the built model is build_model's on the perturbed URDF
    again = build_model(perturb_robot(ROBOT, seed=2), plant.urdf_active, plant.frozen)
    np.testing.assert_array_equal(again.inertia, catalogue_model(ROBOT, plant.urdf_active, plant.frozen, seed=2).inertia)
