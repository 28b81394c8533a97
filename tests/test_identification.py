"""The least-squares regressor of the dynamics (admit_course.estimation.identification): Y π equals
the inverse dynamics, matches a central difference in π, and a fit on one trajectory predicts another."""
import numpy as np
import pytest

from admit_course.estimation.identification import (friction_regressor, identify_dynamics, inertial_parameters,
                                                    inertial_regressor, with_parameters)
from admit_course.robot.baxter import Baxter, JointFriction, Payload
from admit_course.robot.catalogue import catalogue_model_for
from admit_course.robot.urdf import ARM_JOINTS


@pytest.fixture(scope="module")
def plant():
    b = Baxter(arm="right", active=ARM_JOINTS, payload=Payload(1.0, "right_gripper", (0.0, 0.0, 0.05), 0.002))
    yield b
    b.close()


def _trajectory(t, phase=0.0):
    w = 2 * np.pi * np.array([0.3, 0.45, 0.35, 0.5, 0.6, 0.4, 0.55])
    a = np.array([0.3, 0.3, 0.4, 0.3, 0.5, 0.4, 0.5])
    q0 = np.array([0.0, -0.3, 0.3, 0.8, -0.5, 0.6, 0.0])
    s = w * t[:, None] + phase
    return q0 + a * np.sin(s), a * w * np.cos(s), -a * w**2 * np.sin(s)


def test_parameters_round_trip(plant):
    back = with_parameters(plant.model, inertial_parameters(plant.model))
    np.testing.assert_allclose(back.mass, plant.model.mass, rtol=1e-14)
    np.testing.assert_allclose(back.com, plant.model.com, atol=1e-14)
    np.testing.assert_allclose(back.inertia, plant.model.inertia, atol=1e-12)
    with pytest.raises(ValueError, match="mass .* must be > 0"):
        with_parameters(plant.model, np.zeros((7, 10)))


def test_regressor_times_parameters_is_the_inverse_dynamics_and_a_central_difference(plant):
    t = np.linspace(0, 2, 4)
    q, qd, qdd = _trajectory(t)
    model = plant.true_model
    Y = inertial_regressor(plant.model, q, qd, qdd)            # built around another model: linear in π
    pi = inertial_parameters(model).ravel()
    tau = np.array([model.inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd)])
    np.testing.assert_allclose(np.einsum("knp,p->kn", Y, pi), tau, atol=1e-8 * np.abs(tau).max())
    i, h = 25, 1e-4                                            # one column by a central difference in π
    p_plus, p_minus = pi.copy(), pi.copy()
    p_plus[i] += h
    p_minus[i] -= h
    d = (np.array([with_parameters(model, p_plus).inverse_dynamics(*x) for x in zip(q, qd, qdd)])
         - np.array([with_parameters(model, p_minus).inverse_dynamics(*x) for x in zip(q, qd, qdd)])) / (2 * h)
    np.testing.assert_allclose(Y[:, :, i], d, atol=1e-7)


def test_friction_regressor():
    F = friction_regressor(np.array([[0.5, -0.02]]), v_s=0.01)
    np.testing.assert_allclose(F[0] @ [0.7, 0.7, 0.3, 0.1], [0.7 * 0.5 + 0.3 * np.tanh(50), -0.7 * 0.02 - 0.1 * np.tanh(2)])


def test_fit_on_one_trajectory_predicts_another(plant):
    """Plant: URDF + 1 kg payload + friction; prior: the catalogue (±10 %); identified on one
    trajectory, the torque of another is explained far better than by the prior."""
    fr = JointFriction((0.7,) * 7, (0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1), 0.01)
    prior = catalogue_model_for(plant, seed=4)
    t = np.arange(0, 6, 0.001)
    q, qd, qdd = _trajectory(t)
    tau = np.array([plant.true_model.inverse_dynamics(a, b, c) for a, b, c in zip(q[::5], qd[::5], qdd[::5])])
    tau += fr.torque(qd[::5])
    fit = identify_dynamics(prior, t[::5], q[::5], qd[::5], tau, v_s=0.02, cutoff_hz=20.0, stride=8)
    t2 = np.arange(0, 3, 0.05)
    q2, qd2, qdd2 = _trajectory(t2, phase=1.3)
    true2 = np.array([plant.true_model.inverse_dynamics(*x) for x in zip(q2, qd2, qdd2)]) + fr.torque(qd2)
    prior2 = np.array([prior.inverse_dynamics(*x) for x in zip(q2, qd2, qdd2)])
    fit2 = np.array([fit.model.inverse_dynamics(*x) for x in zip(q2, qd2, qdd2)]) + fit.friction.torque(qd2)
    e_prior = np.sqrt(np.mean((prior2 - true2) ** 2))
    e_fit = np.sqrt(np.mean((fit2 - true2) ** 2))
    assert e_fit < 0.2 * e_prior, (e_fit, e_prior)
    assert fit.rank > 20 and fit.samples > 50
