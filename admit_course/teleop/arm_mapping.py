"""Human arm angles -> Baxter joint targets ``s0 s1 e0 e1 w0 w1 w2`` (either arm).

The paper feeds the seven human angles ``q_d1 ... q_d7`` to Baxter's seven joints in order
(§II-B, §IV). The human angles (:mod:`admit_course.teleop.geometry`) and Baxter's joints have different
zeros and senses; this module fixes them with a table of signs and offsets (:data:`MAPPING`),
``q_baxter[j] = sign_j * sigma_j(arm) * q_human[i_j] + offset_j(arm)``:

======  ===============  ====  ==================  ==============================================
Baxter  human angle      sign  offset (right arm)  why
======  ===============  ====  ==================  ==============================================
s0      shoulder_yaw      +σ   -σ(π/2 - 0.7854)    the URDF yaws each arm mount by ∓0.7854 rad (π/4
                                                   rounded): s0 = 0 points the arm 45° forward of
                                                   sideways
s1      shoulder_pitch    -1   +π/2                s1 = 0 is horizontal, s1 < 0 raises the arm
e0      shoulder_roll     +σ   0                   e0 = 0 bends the elbow downwards (towards the
                                                   hip side of plane OEA), as roll 0
e1      elbow_pitch       -1   +π                  e1 = 0 is a straight arm (∠EAB = π)
w0      elbow_roll        +σ   0                   forearm roll
w1      wrist_yaw         +1   0                   wrist bend out of the palm plane
w2      wrist_pitch       +σ   0                   joint-to-joint, as in [1]
======  ===============  ====  ==================  ==============================================

with ``σ = +1`` for the right arm and ``-1`` for the left: Baxter's left arm is the right arm
yawed, not mirrored, so the mirror image of a right-arm motion is ``(-s0, s1, -e0, e1, -w0, w1,
-w2)``, and the human angles are anatomical (the same for mirrored poses).

The first four rows are exact: the upper-arm and forearm directions of Baxter (the ``e0`` and
``w0`` joint axes, from the URDF's forward kinematics, :func:`baxter_axes`) equal the human's,
which ``tests/test_arm_mapping.py`` checks. The wrist rows are the paper's joint-to-joint
assignment (Baxter's roll–pitch–roll wrist is not a human wrist).

Targets outside the URDF joint limits are clipped, and every clipping is reported
(:class:`MappingReport`), never silent.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from admit_course.teleop.geometry import ANGLE_NAMES
from admit_course.robot.urdf import ARM_JOINTS, Robot, joint_limits, parse_urdf

__all__ = ["MAPPING", "MappingReport", "arm_sign", "to_baxter", "to_baxter_rates", "from_baxter",
           "clip_to_limits", "baxter_axes", "mount_yaw", "mapping_table"]

#: Baxter joint -> (human angle, sign, right-arm offset rad, mirrored with the arm?)
MAPPING = {
    # sideways is -pi/2 from forward; the URDF's arm mount is yawed by rpy="0 0 -0.7854"
    "s0": ("shoulder_yaw", +1.0, -(np.pi / 2 - 0.7854), True),
    "s1": ("shoulder_pitch", -1.0, np.pi / 2, False),
    "e0": ("shoulder_roll", +1.0, 0.0, True),
    "e1": ("elbow_pitch", -1.0, np.pi, False),
    "w0": ("elbow_roll", +1.0, 0.0, True),
    "w1": ("wrist_yaw", +1.0, 0.0, False),
    "w2": ("wrist_pitch", +1.0, 0.0, True),
}


def arm_sign(arm: str) -> float:
    """``σ``: +1 for the right arm, -1 for the left."""
    if arm not in ("right", "left"):
        raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
    return 1.0 if arm == "right" else -1.0


def _coeffs(arm: str) -> tuple[np.ndarray, np.ndarray]:
    s = arm_sign(arm)
    gain = np.array([MAPPING[j][1] * (s if MAPPING[j][3] else 1.0) for j in ARM_JOINTS])
    off = np.array([MAPPING[j][2] * (s if MAPPING[j][3] else 1.0) for j in ARM_JOINTS])
    return gain, off


def mapping_table(arm: str = "right") -> list[dict]:
    """The table above as rows ``{"baxter", "human", "gain", "offset"}`` for ``arm``."""
    gain, off = _coeffs(arm)
    return [{"baxter": j, "human": MAPPING[j][0], "gain": float(g), "offset": float(o)}
            for j, g, o in zip(ARM_JOINTS, gain, off)]


def _check(q, name="q_human") -> np.ndarray:
    q = np.asarray(q, float)
    if q.shape[-1:] != (7,):
        raise ValueError(f"{name} must have 7 angles in its last axis ({', '.join(ANGLE_NAMES)}), got shape {q.shape}")
    return q


def to_baxter(q_human, arm: str = "right") -> np.ndarray:
    """Baxter joint targets ``(..., 7)`` (rad, ``s0 ... w2``) from human angles ``(..., 7)``.

    Not clipped (see :func:`clip_to_limits`); NaN propagates (invalid angles stay marked).
    """
    gain, off = _coeffs(arm)
    q = _check(q_human)
    i = [ANGLE_NAMES.index(MAPPING[j][0]) for j in ARM_JOINTS]
    return gain * q[..., i] + off


def to_baxter_rates(qd_human, arm: str = "right") -> np.ndarray:
    """Joint velocities / accelerations: the linear part of :func:`to_baxter` (no offsets)."""
    gain, _ = _coeffs(arm)
    q = _check(qd_human, "qd_human")
    i = [ANGLE_NAMES.index(MAPPING[j][0]) for j in ARM_JOINTS]
    return gain * q[..., i]


def from_baxter(q_baxter, arm: str = "right") -> np.ndarray:
    """Inverse of :func:`to_baxter`: human angles ``(..., 7)`` from Baxter joints ``(..., 7)``."""
    gain, off = _coeffs(arm)
    qb = _check(q_baxter, "q_baxter")
    out = np.empty_like(qb)
    for k, j in enumerate(ARM_JOINTS):
        out[..., ANGLE_NAMES.index(MAPPING[j][0])] = (qb[..., k] - off[k]) / gain[k]
    return out


@dataclass
class MappingReport:
    """Clipping to joint limits: how many samples of each joint were clipped, and by how much."""

    arm: str
    limits: dict[str, tuple[float, float]]
    clipped: dict[str, int] = field(default_factory=dict)  #: joint -> number of clipped samples
    max_excess: dict[str, float] = field(default_factory=dict)  #: joint -> largest |q - limit|, rad
    margin: float = 0.0

    @property
    def total(self) -> int:
        return int(sum(self.clipped.values()))

    def summary(self) -> str:
        if not self.total:
            return f"{self.arm} arm: no target outside the joint limits"
        parts = [f"{j}: {n} samples (up to {self.max_excess[j]:.3f} rad)" for j, n in self.clipped.items() if n]
        return f"{self.arm} arm: clipped to the joint limits: " + "; ".join(parts)


def clip_to_limits(q_baxter, arm: str = "right", margin: float = 0.0, robot: Robot | None = None,
                   joints=ARM_JOINTS) -> tuple[np.ndarray, np.ndarray, MappingReport]:
    """Clip ``(..., len(joints))`` targets to the URDF limits shrunk by ``margin`` (rad).

    Returns
    -------
    q : clipped targets, same shape
    mask : bool, same shape, True where a value was clipped
    report : :class:`MappingReport`

    Raises
    ------
    ValueError
        For a wrong shape, a negative or non-finite ``margin``, or a non-finite target (a NaN
        would pass ``np.clip`` unclipped and unreported; bridge invalid angles first).
    """
    lim = joint_limits(arm, robot or _default_robot())
    q = np.asarray(q_baxter, float)
    if q.shape[-1:] != (len(joints),):
        raise ValueError(f"q_baxter must have {len(joints)} joints ({', '.join(joints)}) in its last axis, got {q.shape}")
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite angle >= 0 rad, got {margin}")
    if not np.all(np.isfinite(q)):
        *k, j = np.argwhere(~np.isfinite(q))[0]
        raise ValueError(f"q_baxter: joint {joints[j]} is not finite at sample {tuple(int(i) for i in k)} "
                         "(bridge invalid angles before clipping)")
    lo = np.array([lim[j][0] + margin for j in joints])
    hi = np.array([lim[j][1] - margin for j in joints])
    if np.any(lo >= hi):
        raise ValueError(f"margin {margin} rad leaves no room inside the joint limits")
    out = np.clip(q, lo, hi)
    mask = (q < lo) | (q > hi)
    rep = MappingReport(arm, {j: lim[j] for j in joints}, margin=margin)
    excess = np.maximum(lo - q, q - hi)
    for k, j in enumerate(joints):
        rep.clipped[j] = int(mask[..., k].sum())
        rep.max_excess[j] = float(np.max(excess[..., k], initial=0.0)) if rep.clipped[j] else 0.0
    return out, mask, rep


@lru_cache(maxsize=1)
def _default_robot() -> Robot:
    return parse_urdf()


def mount_yaw(arm: str = "right", robot: Robot | None = None) -> float:
    """Yaw (rad) of the URDF arm mount about the torso's z axis (-0.7854 right, +0.7854 left)."""
    arm_sign(arm)
    R = (robot or _default_robot()).joints[f"{arm}_torso_arm_mount"].origin
    return float(np.arctan2(R[1, 0], R[0, 0]))


def baxter_axes(q_baxter, arm: str = "right", robot: Robot | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Forward kinematics from the URDF (no PyBullet): for each arm joint, its origin (m) and
    unit axis in the robot base frame (x forward, y left, z up), for the 7 joint angles (rad).

    ``baxter_axes(q)["e0"][1]`` is the upper-arm direction, ``["w0"][1]`` the forearm's.
    """
    robot = robot or _default_robot()
    arm_sign(arm)
    q = np.asarray(q_baxter, float)
    if q.shape != (7,):
        raise ValueError(f"q_baxter must have shape (7,), got {q.shape}")
    T = robot.joints["torso_t0"].origin @ robot.joints[f"{arm}_torso_arm_mount"].origin
    out = {}
    for name, qi in zip(ARM_JOINTS, q):
        j = robot.joints[f"{arm}_{name}"]
        T = T @ j.origin
        out[name] = (T[:3, 3].copy(), T[:3, :3] @ j.axis)
        R = np.eye(4)
        R[:3, :3] = Rotation.from_rotvec(j.axis * qi).as_matrix()
        T = T @ R
    return out
