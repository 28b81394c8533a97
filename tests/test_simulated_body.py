"""The body PyBullet simulates holds only the links the active joints move and the chain that
holds them. The rest of Baxter is fixed to the fixed base, with no contacts simulated: it can
neither move nor load the arm, so the joints' motion is the same bit for bit with or without it,
and PyBullet's step no longer computes its kinematics."""
import tempfile
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from admit_course.robot.baxter import Baxter, ExternalForce, Payload
from admit_course.robot.urdf import baxter_urdf_path, parse_urdf, specialise_urdf


def _trajectory(urdf: Path, joints: list[str], push_link: str, steps: int = 3000) -> tuple[np.ndarray, int]:
    """Joint positions and velocities under random torques and a push, and the body's joint count."""
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(urdf), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(1e-3, physicsClientId=cid)
        p.setPhysicsEngineParameter(numSubSteps=0, physicsClientId=cid)
        index, link = {}, {}
        for i in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, i, physicsClientId=cid)
            index[info[1].decode()], link[info[12].decode()] = i, i
        ji = [index[n] for n in joints]
        p.setJointMotorControlArray(body, ji, p.VELOCITY_CONTROL, forces=[0.0] * len(ji), physicsClientId=cid)
        taus = np.random.default_rng(0).normal(0.0, 5.0, (steps, len(ji)))
        out = []
        for k in range(steps):
            p.setJointMotorControlArray(body, ji, p.TORQUE_CONTROL, forces=taus[k].tolist(), physicsClientId=cid)
            if steps // 3 <= k < 2 * steps // 3:
                p.applyExternalForce(body, link[push_link], [0.0, 10.0, -5.0], [0.6, -0.4, 0.9], p.WORLD_FRAME,
                                     physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
            states = p.getJointStates(body, ji, physicsClientId=cid)
            out.append([s[0] for s in states] + [s[1] for s in states])
        return np.array(out), p.getNumJoints(body, physicsClientId=cid)
    finally:
        p.disconnect(cid)


@pytest.mark.parametrize("active", [("e1", "w0"), ("s0", "s1", "e0", "e1", "w0", "w1", "w2")], ids=["2-joint", "7-joint"])
def test_the_arm_moves_the_same_bit_for_bit_without_the_rest_of_baxter(tmp_path, active):
    with Baxter(active=active) as plant:
        frozen, keep = plant.frozen, {link for link in plant._moved_links if link in parse_urdf().links}
        joints, body_joints = plant.urdf_active, p.getNumJoints(plant.body, physicsClientId=plant._client)
    whole, pruned = tmp_path / "whole.urdf", tmp_path / "pruned.urdf"
    specialise_urdf(baxter_urdf_path(), whole, frozen, strip_visuals=True)
    specialise_urdf(baxter_urdf_path(), pruned, frozen, strip_visuals=True, keep_links=keep)
    a, n_whole = _trajectory(whole, joints, "right_gripper")
    b, n_pruned = _trajectory(pruned, joints, "right_gripper")
    assert n_whole == 56 and n_pruned == body_joints < 25          # what the plant simulates
    assert np.abs(a[-1] - a[0]).max() > 0.1                         # the arm moved
    assert np.array_equal(a, b)


def test_links_left_out_are_still_known_and_refused_as_before():
    """A force on a link no active joint moves is refused with the same message as when the link
    was in the body; PyBullet's Jacobian of such a link is zero, as it was; an unknown link is
    unknown; ``keep_links`` naming no link of the URDF is an error."""
    with Baxter(active=("e1", "w0"), payload=Payload(1.0, offset=(0.0, 0.0, 0.05))) as plant:
        with pytest.raises(ValueError, match="'left_gripper' is moved by no active joint"):
            plant.add_force(ExternalForce((1.0, 0.0, 0.0), link="left_gripper"))
        with pytest.raises(ValueError, match="unknown link 'no_such_link'"):
            plant.add_force(ExternalForce((1.0, 0.0, 0.0), link="no_such_link"))
        plant.add_force(ExternalForce((1.0, 0.0, 0.0), link="payload"))      # the payload is simulated
        assert np.array_equal(plant._pybullet_jacobian("head", [0.0, 0.0, 0.0]), np.zeros((3, 2)))
        assert np.abs(plant._pybullet_jacobian("right_gripper", [0.0, 0.0, 0.0])).max() > 0.01
    with tempfile.TemporaryDirectory() as d, pytest.raises(ValueError, match="not links of the URDF"):
        specialise_urdf(baxter_urdf_path(), Path(d) / "x.urdf", {}, keep_links={"right_gripper", "no_such_link"})
