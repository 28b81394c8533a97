"""Nominal rigid-body model of Baxter's active joints, computed from the URDF alone.

For the active joints ``q`` (the other joints frozen at their posture) the dynamics are
eq. (4) of [1]::

    M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_ext = τ

This module computes ``M``, the Coriolis *matrix* ``C`` (Christoffel symbols of the first
kind, so that ``Ṁ = C + Cᵀ``, eq. (8)) and ``G`` from the URDF's link inertias and joint
transforms, with no call to PyBullet; the tests compare it with PyBullet's own mass matrix
and inverse dynamics.

Method
------
Every link rigidly attached (through fixed or frozen joints) to the child of active joint
``k`` is merged into one composite body ``k`` (mass, centre of mass and inertia by the
parallel-axis theorem), which is exact. With the world axis ``z_k`` and origin ``o_k`` of
joint ``k`` and the body's centre of mass ``c_b`` and world inertia ``I_b``::

    Jv_b[:, k] = z_k × (c_b − o_k),   Jw_b[:, k] = z_k          (k ≤ b, else 0)
    M = Σ_b m_b Jv_bᵀ Jv_b + Jw_bᵀ I_b Jw_b
    G = −Σ_b m_b Jv_bᵀ g,  g = (0, 0, −9.81) m/s²
    C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k     (Christoffel)

with ``∂M/∂q_j`` in closed form from ``∂z_k/∂q_j = z_j × z_k`` (j < k),
``∂c_b/∂q_j = z_j × (c_b − o_j)`` and ``∂I_b/∂q_j = [z_j]× I_b − I_b [z_j]×`` (j ≤ b).

References
----------
.. [1] C. Yang et al., "Force Sensorless Admittance Control for Teleoperation of Uncertain
   Robot Manipulator Using Neural Networks", IEEE Trans. SMC: Systems.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from admit_course.checks import vector
from admit_course.robot.urdf import Robot, fixed_origin

__all__ = ["RigidBodyModel", "build_model", "GRAVITY"]

_I3 = np.eye(3)
_ZERO3 = np.zeros(3)

#: gravity vector in the world frame, m/s^2
GRAVITY = np.array([0.0, 0.0, -9.81])


#: Levi-Civita symbol; ``_cross`` via einsum is ~7x faster than ``np.cross`` on tiny arrays
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Broadcasting cross product over the last axis."""
    return np.einsum("ijk,...j,...k->...i", _EPS, a, b)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation about a unit axis."""
    K = _skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


@dataclass(frozen=True)
class RigidBodyModel:
    """Serial chain of ``n`` revolute active joints with composite bodies.

    Attributes
    ----------
    joint_names : tuple of str
        URDF names of the active joints, base to tip.
    fixed : (n, 4, 4) ndarray
        ``fixed[k]`` maps the frame of body ``k-1`` (the world for ``k = 0``) to the frame of
        joint ``k`` at ``q_k = 0``.
    axes : (n, 3) ndarray
        Joint axes, unit, in their joint frames.
    mass : (n,) ndarray, kg
    com : (n, 3) ndarray, m, composite centre of mass in the body frame.
    inertia : (n, 3, 3) ndarray, kg m^2, about the composite COM, in the body frame.
    link_body : dict
        URDF link name -> ``(b, T)``: ``b`` the index of the body the link belongs to
        (``-1`` for the static world part) and ``T`` (4, 4) the link frame in that body frame.
    gravity : (3,) ndarray, m/s^2
    """

    joint_names: tuple[str, ...]
    fixed: np.ndarray
    axes: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    link_body: dict
    gravity: np.ndarray = field(default_factory=GRAVITY.copy)

    @property
    def n(self) -> int:
        return len(self.joint_names)

    def __post_init__(self):
        # precomputed per-joint constants for the fast kinematics (Rodrigues: R = I + sK + (1-c)K²)
        K = np.array([_skew(a) for a in self.axes]).reshape(self.n, 3, 3)
        object.__setattr__(self, "_K", K)
        object.__setattr__(self, "_K2", K @ K)
        object.__setattr__(self, "_fR", self.fixed[:, :3, :3].copy())
        object.__setattr__(self, "_fp", self.fixed[:, :3, 3].copy())
        object.__setattr__(self, "_lower", np.tril(np.ones((self.n, self.n))))  # [b, k] = 1 if k <= b
        object.__setattr__(self, "_memo", {})
        object.__setattr__(self, "_zaxis", np.all(np.isclose(self.axes, [0.0, 0.0, 1.0], atol=0.0, rtol=0.0), axis=1))

    # ------------------------------------------------------------------ kinematics
    def _check_q(self, q, name="q") -> np.ndarray:
        """``q`` as a finite (n,) float vector, or :class:`~admit_course.checks.ArgumentError`."""
        return vector(q, self.n, name)

    def _kin(self, q):
        """Body rotations R (n,3,3), joint origins o (n,3), world axes z (n,3), COMs c (n,3),
        world inertias Iw (n,3,3). The last configuration's result is memoised, so M, C and G
        at the same q share one forward-kinematics pass."""
        q = self._check_q(q)
        key = q.tobytes()
        hit = self._memo.get("kin")
        if hit is not None and hit[0] == key:
            return hit[1]
        Rp, pp = _I3, _ZERO3
        s, c = np.sin(q), np.cos(q)
        Rs, os_ = [], []
        for k in range(self.n):
            Rj = Rp @ self._fR[k]
            os_.append(Rp @ self._fp[k] + pp)
            if self._zaxis[k]:  # rotation about the joint frame's z axis (every Baxter joint)
                Rq = np.array(((c[k], -s[k], 0.0), (s[k], c[k], 0.0), (0.0, 0.0, 1.0)))
            else:  # Rodrigues: I + sin(q) K + (1 - cos(q)) K²
                Rq = _I3 + s[k] * self._K[k] + (1.0 - c[k]) * self._K2[k]
            Rp, pp = Rj @ Rq, os_[-1]
            Rs.append(Rp)
        R, o = np.array(Rs), np.array(os_)
        z = (R @ self.axes[:, :, None])[:, :, 0]
        com = o + (R @ self.com[:, :, None])[:, :, 0]
        Iw = R @ self.inertia @ np.transpose(R, (0, 2, 1))
        out = (R, o, z, com, Iw)
        self._memo["kin"] = (key, out)
        return out

    def frames(self, q) -> np.ndarray:
        """World transforms ``(n, 4, 4)`` of the body frames (joint frames rotated by q)."""
        R, o, _, _, _ = self._kin(q)
        T = np.zeros((self.n, 4, 4))
        T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, o, 1.0
        return T

    def _jacobians(self, o, z, c):
        """Jv (b, 3, k), Jw (b, 3, k) of each body's COM; zero for k > b."""
        n = self.n
        r = c[:, None, :] - o[None, :, :]  # (b, k, 3)
        Jv = _cross(np.broadcast_to(z[None], r.shape), r) * self._lower[:, :, None]
        Jw = np.broadcast_to(z[None], (n, n, 3)) * self._lower[:, :, None]
        return np.transpose(Jv, (0, 2, 1)), np.transpose(Jw, (0, 2, 1))

    # --------------------------------------------------------------------- dynamics
    def M(self, q) -> np.ndarray:
        """Inertia matrix ``M(q)`` (n, n), kg m^2 — eq. (4)."""
        _, o, z, c, Iw = self._kin(q)
        Jv, Jw = self._jacobians(o, z, c)
        A = (np.sqrt(self.mass)[:, None, None] * Jv).reshape(-1, self.n)
        return A.T @ A + (np.transpose(Jw, (0, 2, 1)) @ Iw @ Jw).sum(axis=0)

    def G(self, q) -> np.ndarray:
        """Gravity torque ``G(q)`` (n,), N m — eq. (4): ``G_k = −g · (z_k × (S_k − m_k o_k))``
        with ``m_k``, ``S_k`` the mass and first moment of everything beyond joint k."""
        _, o, z, c, _ = self._kin(q)
        m_out = np.cumsum(self.mass[::-1])[::-1]
        S_out = np.cumsum((self.mass[:, None] * c)[::-1], axis=0)[::-1]
        return -_cross(z, S_out - m_out[:, None] * o) @ self.gravity

    def dM(self, q) -> np.ndarray:
        """``dM[j] = ∂M/∂q_j`` (n, n, n), closed form (see module docstring)."""
        _, o, z, c, Iw = self._kin(q)
        n = self.n
        Jv, Jw = self._jacobians(o, z, c)
        j_, b_, k_ = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
        in_chain = (k_ <= b_) & (j_ <= b_)  # body b moves with joints j and k
        before = in_chain & (j_ < k_)  # joint j moves axis k
        after = in_chain & (j_ >= k_)
        zj = np.broadcast_to(z[:, None, None, :], (n, n, n, 3))
        zk = np.broadcast_to(z[None, None, :, :], (n, n, n, 3))
        r_bk = np.broadcast_to((c[:, None, :] - o[None, :, :])[None], (n, n, n, 3))
        r_bj = np.broadcast_to(np.transpose(c[:, None, :] - o[None, :, :], (1, 0, 2))[:, :, None, :], (n, n, n, 3))
        dz = _cross(zj, zk)  # ∂z_k/∂q_j for j < k
        dJv_before = _cross(dz, r_bk) + _cross(zk, _cross(zj, r_bk))
        dJv_after = _cross(zk, _cross(zj, r_bj))
        dJv = np.where(before[..., None], dJv_before, 0.0) + np.where(after[..., None], dJv_after, 0.0)
        dJw = np.where(before[..., None], dz, 0.0)
        dJv = np.transpose(dJv, (0, 1, 3, 2))  # [j, b, :, k]
        dJw = np.transpose(dJw, (0, 1, 3, 2))
        S = np.array([_skew(v) for v in z])  # (j, 3, 3)
        dI = (S[:, None] @ Iw[None] - Iw[None] @ S[:, None]) * (np.arange(n)[:, None] <= np.arange(n)[None, :])[:, :, None, None]
        A = np.einsum("b,jbik,bil->jkl", self.mass, dJv, Jv)
        B = np.einsum("jbik,bim,bml->jkl", dJw, Iw, Jw)
        D = np.einsum("bik,jbim,bml->jkl", Jw, dI, Jw)
        return A + np.transpose(A, (0, 2, 1)) + B + np.transpose(B, (0, 2, 1)) + D

    def C(self, q, qd) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, q̇)`` (n, n), N m s — Christoffel form, so that
        ``Ṁ = C + Cᵀ`` (eq. (8)) and ``Ṁ − 2C`` is skew-symmetric."""
        qd = self._check_q(qd, "qd")
        dM = self.dM(q)
        # Γ_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i); dM[k, i, j] = ∂M_ij/∂q_k
        gamma = 0.5 * (np.transpose(dM, (1, 2, 0)) + np.transpose(dM, (1, 0, 2)) - dM)
        return np.einsum("ijk,k->ij", gamma, qd)

    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M(q), C(q, q̇), G(q))`` sharing one kinematics pass."""
        return self.M(q), self.C(q, qd), self.G(q)

    def Mdot(self, q, qd) -> np.ndarray:
        """``Ṁ = Σ_k ∂M/∂q_k q̇_k`` (n, n)."""
        qd = self._check_q(qd, "qd")
        return np.einsum("kij,k->ij", self.dM(q), qd)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``τ = M q̈ + C q̇ + G`` with no external torque, N m."""
        qdd = self._check_q(qdd, "qdd")
        return self.M(q) @ qdd + self.C(q, qd) @ self._check_q(qd, "qd") + self.G(q)

    # ------------------------------------------------------------------ contact points
    def link_pose(self, q, link: str) -> np.ndarray:
        """World transform (4, 4) of URDF link ``link`` at configuration ``q``."""
        if link not in self.link_body:
            raise ValueError(f"unknown link {link!r}")
        b, T = self.link_body[link]
        if b < 0:
            return T.copy()
        return self.frames(q)[b] @ T

    def jacobian(self, q, link: str, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Linear Jacobian (3, n) of a point fixed on ``link`` (given in the link frame, m).

        An external force ``F`` (world frame, N) at that point contributes ``Jᵀ F`` to the
        right-hand side of eq. (4), i.e. ``τ_ext = −Jᵀ F`` in the paper's sign convention.
        """
        if link not in self.link_body:
            raise ValueError(f"unknown link {link!r}")
        b, Tl = self.link_body[link]
        J = np.zeros((3, self.n))
        if b < 0:
            return J
        R, o, z, _, _ = self._kin(q)
        p = R[b] @ (Tl[:3, :3] @ np.asarray(point, float) + Tl[:3, 3]) + o[b]
        for k in range(b + 1):
            J[:, k] = _cross(z[k], p - o[k])
        return J


def build_model(robot: Robot, active: list[str], frozen: dict[str, float], gravity=GRAVITY) -> RigidBodyModel:
    """Build the :class:`RigidBodyModel` of ``active`` (URDF joint names, one serial chain).

    ``frozen`` maps every other movable URDF joint to the angle (rad) or displacement (m) it
    is held at. The world frame is the frame of the URDF root link.
    """
    movable = {n for n, j in robot.joints.items() if j.type != "fixed"}
    for name in active:
        if name not in robot.joints or robot.joints[name].type not in ("revolute", "continuous"):
            raise ValueError(f"active joint {name!r} is not a revolute joint of the URDF")
    missing = movable - set(active) - set(frozen)
    if missing:
        raise ValueError(f"no posture given for joints {sorted(missing)}")
    roots = set(robot.links) - set(robot.parent_joint)
    if len(roots) != 1:
        raise ValueError(f"the URDF must have exactly one root link, found {sorted(roots)}")
    root = roots.pop()

    def joint_tf(j) -> np.ndarray:
        if j.type == "fixed":
            return j.origin
        return fixed_origin(j, frozen[j.name]) if j.name not in active else j.origin

    # pose of every link relative to the nearest active-joint body above it
    link_body: dict[str, tuple[int, np.ndarray]] = {}
    active_idx = {name: i for i, name in enumerate(active)}
    fixed = np.zeros((len(active), 4, 4))
    seen_active: list[str] = []
    stack = [(root, -1, np.eye(4))]
    while stack:
        link, b, T = stack.pop()
        link_body[link] = (b, T)
        for j in robot.children(link):
            if j.name in active_idx:
                k = active_idx[j.name]
                if k != b + 1:
                    raise ValueError(f"active joints {active} are not in base-to-tip order of one chain")
                fixed[k] = T @ j.origin
                seen_active.append(j.name)
                stack.append((j.child, k, np.eye(4)))
            else:
                stack.append((j.child, b, T @ joint_tf(j)))
    if len(seen_active) != len(active):
        raise ValueError(f"active joints {active} do not form one serial chain")
    n = len(active)
    mass, com, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for b in range(n):
        parts = [(robot.links[l], T) for l, (bb, T) in link_body.items() if bb == b]
        m = sum(L.mass for L, _ in parts)
        if not m > 0:
            raise ValueError(f"the body moved by active joint {active[b]!r} has no mass: its dynamics are undefined")
        c = sum(L.mass * (Tl[:3, :3] @ L.com + Tl[:3, 3]) for L, Tl in parts) / m
        I = np.zeros((3, 3))
        for L, T in parts:
            R = T[:3, :3]
            d = R @ L.com + T[:3, 3] - c
            I += R @ L.inertia @ R.T + L.mass * (d @ d * np.eye(3) - np.outer(d, d))
        mass[b], com[b], inertia[b] = m, c, I
    axes = np.array([robot.joints[a].axis for a in active])
    return RigidBodyModel(tuple(active), fixed, axes, mass, com, inertia, link_body, np.asarray(gravity, float))
