"""The plant's true external torque from its exact model, compiled, against PyBullet's own Jacobian.

``Baxter.external_torque`` (what the runner logs as ``tau_ext``) is ``−Jᵀ F`` with ``J`` from the
compiled kinematics of the plant's exact model (:class:`~admit_course.robot._fast_rigid_body.PointForce`
on ``Baxter.true_model``: the simulated URDF with the payload). It must equal PyBullet's
``calculateJacobian`` of the same point to 1e-12 (rounding), and a run logged through it must be the
run logged through PyBullet's Jacobian: every signal bit for bit, ``tau_ext`` to 1e-12.
"""
import numpy as np
import pytest

from admit_course.experiments import load_config
from admit_course.robot.baxter import Baxter, ExternalForce, Payload
from admit_course.robot._fast_rigid_body import PointForce

ARM = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def pybullet_torque(plant, force) -> np.ndarray:
    """``−Jᵀ F`` with PyBullet's own Jacobian of the force's point at the plant's state."""
    return -plant._pybullet_jacobian(force.link, force.point).T @ np.asarray(force.force)


def _pybullet_into(self, t, out):
    """The runner's hot path computed with PyBullet's Jacobian (the reference)."""
    for f in self.forces:
        if f.active(t):
            out += pybullet_torque(self, f)


@pytest.mark.parametrize("active, payload, links", [
    (("e1", "w0"), None, ("right_gripper", "right_wrist", "right_lower_forearm")),
    (("e1", "w0"), Payload(1.0, offset=(0.0, 0.0, 0.05)), ("right_gripper", "payload")),
    (ARM, Payload(0.7, offset=(0.01, -0.02, 0.05)), ("right_gripper", "right_lower_forearm", "right_upper_elbow",
                                                     "right_upper_shoulder", "payload")),
], ids=["2-joint", "2-joint-payload", "7-joint-payload"])
def test_compiled_true_torque_equals_pybullet_jacobian(active, payload, links):
    rng = np.random.default_rng(3)
    with Baxter(active=active, payload=payload) as plant:
        for link in links:
            force = ExternalForce(tuple(rng.normal(0.0, 10.0, 3)), link=link, point=tuple(rng.normal(0.0, 0.05, 3)))
            plant.clear_forces()
            plant.add_force(force)
            for _ in range(10):
                plant.reset(rng.uniform(plant.lower, plant.upper), rng.normal(0.0, 1.0, plant.n))
                tau = plant.external_torque()
                ref = pybullet_torque(plant, force)
                assert np.abs(ref).max() > 1e-3                 # the point is moved by the joints: a real test
                assert np.abs(tau - ref).max() <= 1e-12, (link, tau, ref)
                # the readable form: the model's Jacobian of the point (RigidBodyModel.jacobian)
                J = plant.true_model.jacobian(plant.q, link, force.point)
                assert np.abs(tau + J.T @ np.asarray(force.force)).max() <= 1e-12


def test_true_torque_uses_the_exact_model_not_the_nominal():
    """With a payload the exact model differs from the nominal one; a force on the payload link
    (which the nominal model has not) has its torque all the same."""
    with Baxter(payload=Payload(1.0, offset=(0.0, 0.0, 0.1))) as plant:
        assert "payload" not in plant.model.link_body and "payload" in plant.true_model.link_body
        with pytest.raises(ValueError, match="unknown link 'payload'"):
            PointForce(plant.model, "payload", (0.0, 0.0, 0.0), (0.0, 0.0, -1.0))
        f = ExternalForce((0.0, 5.0, 0.0), link="payload")
        plant.add_force(f)
        assert np.abs(plant.external_torque() - pybullet_torque(plant, f)).max() <= 1e-12


def test_a_wrong_jacobian_is_caught():
    """The comparison can fail: the torque of a point 1 mm away differs by far more than 1e-12."""
    with Baxter() as plant:
        f = ExternalForce((0.0, 3.0, -10.0), point=(0.0, 0.0, 0.0))
        g = ExternalForce(f.force, point=(0.001, 0.0, 0.0))
        plant.add_force(f)
        tau = plant.external_torque()
        plant.clear_forces()
        plant.add_force(g)
        assert np.abs(tau - pybullet_torque(plant, g)).max() > 1e-6


def _same_run(a, b):
    assert sorted(a.signals) == sorted(b.signals)
    for key in a.signals:
        if key == "tau_ext":
            assert np.abs(a[key] - b[key]).max() <= 1e-12
        else:
            assert np.array_equal(a[key], b[key]), key
    assert np.abs(a["tau_ext"]).max() > 0.1   # the push acts in the run


def _both(monkeypatch, run):
    fast = run()
    with monkeypatch.context() as m:
        m.setattr(Baxter, "_external_torque_into", _pybullet_into)
        ref = run()
    _same_run(fast, ref)


def test_capstone_loop_signals_unchanged(monkeypatch):
    """Experiment C's whole loop (observer, admittance, proposed controller, payload, friction,
    tare) with the push from 0.1 s: the same run with the log's true torque from PyBullet."""
    from admit_course.experiments import admittance as X

    cfg = load_config("admittance")
    case = X.Case(payload=True, friction=True, tare=True)
    force = X.make_force(cfg)
    force = ExternalForce(force.force, t_start=0.1, link=force.link, point=force.point)
    _both(monkeypatch, lambda: X.run_case(cfg, case, duration=0.4, forces=[force]))


def test_tracking_stress_signals_unchanged(monkeypatch):
    """Experiment B's stress run (the push of ``[stress]``, started early)."""
    from admit_course.experiments import tracking as T

    cfg = load_config("tracking")
    cfg["stress"] = dict(cfg["stress"], t_start=0.1, t_end=0.3)
    _both(monkeypatch, lambda: T.run_one("proposed", cfg, scenario="stress", duration=0.4)[0])


def test_seven_joint_loop_signals_unchanged(monkeypatch):
    """The whole arm with a payload and a push on the forearm (the 7-joint capstone's plant), under
    computed torque on the nominal model with a momentum observer."""
    from admit_course.control.classic import ComputedTorque
    from admit_course.estimation.observer import MomentumObserver
    from admit_course.loop.simulate import simulate
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel

    with Baxter(arm="left", active=ARM, payload=Payload(1.0, link="left_gripper")) as plant:
        model = FastRigidBodyModel(plant.model)
        q0 = plant.q.copy()

        class Hold:
            def __call__(self, t):
                return q0, np.zeros(7), np.zeros(7)

        force = ExternalForce((10.0, 0.0, 10.0), t_start=0.05, link="left_lower_forearm", point=(0.0, 0.05, 0.1))

        def run():
            obs = MomentumObserver.from_bandwidth(model, plant.dt, 50.0)
            return simulate(plant, ComputedTorque(model, kp=100.0, kd=20.0), Hold(), 0.2, observer=obs,
                            forces=[force])

        _both(monkeypatch, run)
