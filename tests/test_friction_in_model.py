"""admit_course.estimation.friction_in_model: the observer whose model includes joint friction
(fed tau - F(q-dot)) against the same observer with the friction subtracted after it."""
import doctest

import numpy as np
import pytest

from admit_course.estimation import friction_in_model
from admit_course.estimation.friction_in_model import ObserverWithFriction
from admit_course.estimation.observer import MomentumObserver
from admit_course.robot._fast_rigid_body import FastRigidBodyModel
from admit_course.robot.baxter import Baxter, JointFriction

DT = 1e-3


@pytest.fixture(scope="module")
def model():
    with Baxter() as b:                               # e1, w0
        return FastRigidBodyModel(b.model)


def _observer(model):
    return MomentumObserver.from_bandwidth(model, DT, 150.0, discretization="euler")


def _motion(steps=600, seed=0):
    """A motion that reverses both joints at t = 0.3 s, and an applied torque."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * DT
    qd = np.outer(np.cos(np.pi * t / 0.6), [0.5, -0.8])
    q = np.array([0.3, -0.2]) + np.cumsum(qd, axis=0) * DT
    tau = np.array([2.0, 0.5]) + 0.1 * rng.standard_normal((steps, 2))
    return t, q, qd, tau


def _estimates(obs, q, qd, tau):
    obs.reset(q[0], qd[0])
    return np.array([obs.update(a, b, c) for a, b, c in zip(q, qd, tau)])


def test_without_friction_it_is_the_observer(model):
    t, q, qd, tau = _motion()
    zero = JointFriction((0.0, 0.0), (0.0, 0.0), 0.01)
    np.testing.assert_array_equal(_estimates(ObserverWithFriction(_observer(model), zero), q, qd, tau),
                                  _estimates(_observer(model), q, qd, tau))


def test_the_friction_passes_through_the_observers_dynamics(model):
    """The observer is affine in its torque input along a given (q, q-dot): feeding tau - F equals the
    estimate on tau less the observer's response to F alone, est(F) - est(0); the Coulomb step at the
    reversal reaches that response only after the observer's lag, so subtracting F after the observer
    leaves a transient the size of the step."""
    t, q, qd, tau = _motion()
    fr = JointFriction((0.7, 0.7), (0.3, 0.1), 0.01)
    F = fr.torque(qd)
    inside = _estimates(ObserverWithFriction(_observer(model), fr), q, qd, tau)
    response = _estimates(_observer(model), q, qd, F) - _estimates(_observer(model), q, qd, np.zeros_like(F))
    np.testing.assert_allclose(inside, _estimates(_observer(model), q, qd, tau) - response, atol=1e-9)
    after = _estimates(_observer(model), q, qd, tau) - F
    k = int(np.argmin(np.abs(t - 0.3)))
    near = slice(k - 5, k + 20)                      # the reversal: F's Coulomb part steps by 2 F_c
    gap = np.abs(inside - after)
    assert gap[near].max(axis=0).min() > 0.5 * 2 * np.array([0.3, 0.1]).min()
    assert gap[-50:].max() < 0.05 * gap[near].max()   # once the observer has caught up, they agree


def test_bad_input_is_named(model):
    fr = JointFriction((0.7, 0.7), (0.3, 0.1), 0.01)
    with pytest.raises(TypeError, match="observer must be an observer"):
        ObserverWithFriction(object(), fr)
    with pytest.raises(TypeError, match="friction must be a JointFriction"):
        ObserverWithFriction(_observer(model), (0.7, 0.3))
    obs = ObserverWithFriction(_observer(model), JointFriction((0.7,) * 3, (0.3,) * 3, 0.01))
    with pytest.raises(ValueError, match="friction model has 3 joints, the observer 2"):
        obs.reset(np.zeros(2), np.zeros(2))
    assert ObserverWithFriction(_observer(model), fr).dt == DT


def test_module_doctest():
    assert doctest.testmod(friction_in_model).failed == 0


def test_compiled_torque_less_friction_is_the_readable_one_bit_for_bit():
    """The compiled ``tau - F(q-dot)`` (backend "numba") equals ``tau - JointFriction.torque(q-dot)``
    bit for bit, on random frictions, torques and velocities from far inside to far outside ``v_s``."""
    from admit_course.estimation._fast_friction import _torque_less_friction

    rng = np.random.default_rng(3)
    for _ in range(500):
        n = int(rng.integers(1, 8))
        fr = JointFriction(tuple(rng.uniform(0, 3, n)), tuple(rng.uniform(0, 5, n)), float(rng.uniform(1e-3, 0.1)))
        qd = rng.normal(0, 10 ** rng.uniform(-4, 1), n)
        tau = rng.normal(0, 30, n)
        got = _torque_less_friction(tau, qd, np.tanh(qd / fr.v_s), np.array(fr.viscous), np.array(fr.coulomb))
        np.testing.assert_array_equal(got, tau - fr.torque(qd))
    assert _torque_less_friction(np.array([np.nan]), np.zeros(1), np.zeros(1), np.ones(1), np.ones(1)) is None


def test_both_backends_give_the_same_estimates(model):
    t, q, qd, tau = _motion()
    fr = JointFriction((0.7, 0.7), (0.3, 0.1), 0.01)
    est = {b: _estimates(ObserverWithFriction(_observer(model), fr, backend=b), q, qd, tau) for b in ("numba", "numpy")}
    np.testing.assert_array_equal(est["numba"], est["numpy"])
    # a non-finite torque takes the readable path, and the observer names it
    obs = ObserverWithFriction(_observer(model), fr)
    obs.reset(q[0], qd[0])
    with pytest.raises(ValueError, match="tau"):
        obs.update(q[1], qd[1], np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="backend must be 'numba' or 'numpy'"):
        ObserverWithFriction(_observer(model), fr, backend="C")
