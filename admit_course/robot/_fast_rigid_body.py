"""The nominal rigid-body model compiled with numba: :class:`~admit_course.robot.dynamics.RigidBodyModel`'s
algorithm for any number of joints, several hundred times faster at seven.

``Baxter.fast_model`` is the sympy closed form only for ``n ≤ 3`` (its expressions grow too fast
with the number of joints); for the whole arm it is the Python :class:`RigidBodyModel`, about
1 ms per ``terms(q, q̇)`` at seven joints — the bottleneck of a momentum observer at 1 kHz.
:class:`FastRigidBodyModel` runs **the same algorithm** (module docstring of
:mod:`admit_course.robot.dynamics`: composite bodies, ``M = Σ_b m_b Jv_bᵀ Jv_b + Jw_bᵀ I_b Jw_b``,
``G_k = −g·(z_k × (S_k − m_k o_k))``, ``∂M/∂q_j`` in closed form from ``∂z_k/∂q_j = z_j × z_k``,
``∂c_b/∂q_j = z_j × (c_b − o_j)``, ``∂I_b/∂q_j = [z_j]× I_b − I_b [z_j]×``, and the Christoffel
``C``) on the model's own numbers, written as loops that numba compiles; only the order of the
floating-point sums differs, so the two agree to rounding (the tests: 1e-12 on random states, and
both against PyBullet's ``calculateMassMatrix`` / ``calculateInverseDynamics``).

Interface: what the rest of the package calls on a model — ``n``, ``joint_names``, ``gravity``,
``M``, ``C``, ``G``, ``terms``, ``dM``, ``Mdot``, ``inverse_dynamics`` (compiled), and ``frames``,
``link_pose``, ``jacobian``, ``link_body`` (delegated to the wrapped Python model; not on a
per-step path) — plus ``kernel``, the object the momentum observer
(:mod:`admit_course.estimation.observer`) looks for: ``kernel.terms_into(q, qd, out)`` fills
``out = [M (row-major), C (row-major), G]`` without allocating, ``kernel.terms(q, qd)``,
``kernel.mass(q)``, ``kernel.gravity(q)``. Arguments are checked like the Python model's
(:func:`admit_course.checks.vector`); the kernel's functions are unchecked (the observer checks
its inputs).

>>> from admit_course.robot.baxter import Baxter
>>> plant = Baxter(arm="left", active=("s0", "s1", "e0", "e1", "w0", "w1", "w2"))   # doctest: +SKIP
>>> model = FastRigidBodyModel(plant.model)                                        # doctest: +SKIP
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernels below are decorated)

from admit_course.checks import vector
from admit_course.robot.dynamics import RigidBodyModel

__all__ = ["FastRigidBodyModel", "pack_model"]


# ----------------------------------------------------------------------------- packed parameters
# One float buffer per model (fewer arguments: a cheaper call of the compiled functions):
#   [fR (n,3,3) | fp (n,3) | axes (n,3) | K (n,3,3) | K2 (n,3,3) | mass (n) | com (n,3) |
#    inertia (n,3,3) | zaxis (n, 1.0 or 0.0) | gravity (3)]
def pack_model(model: RigidBodyModel) -> np.ndarray:
    """The numbers of ``model`` as the packed float buffer of the compiled functions."""
    n = model.n
    K = np.array([[[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]] for a in model.axes]).reshape(n, 3, 3)
    zaxis = np.all(np.isclose(model.axes, [0.0, 0.0, 1.0], atol=0.0, rtol=0.0), axis=1).astype(float)
    parts = [model.fixed[:, :3, :3], model.fixed[:, :3, 3], model.axes, K, K @ K, model.mass, model.com,
             model.inertia, zaxis, model.gravity]
    return np.ascontiguousarray(np.concatenate([np.asarray(x, float).ravel() for x in parts]))


@njit(cache=True)
def _unpack(P, n):  # pragma: no cover (compiled)
    fR = P[0:9 * n].reshape((n, 3, 3))
    fp = P[9 * n:12 * n].reshape((n, 3))
    ax = P[12 * n:15 * n].reshape((n, 3))
    K = P[15 * n:24 * n].reshape((n, 3, 3))
    K2 = P[24 * n:33 * n].reshape((n, 3, 3))
    mass = P[33 * n:34 * n]
    com = P[34 * n:37 * n].reshape((n, 3))
    inertia = P[37 * n:46 * n].reshape((n, 3, 3))
    zaxis = P[46 * n:47 * n]
    grav = P[47 * n:47 * n + 3]
    return fR, fp, ax, K, K2, mass, com, inertia, zaxis, grav


@njit(cache=True)
def _mat3(A, B, out):  # pragma: no cover (compiled)
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True)
def _cross(a, b, out):  # pragma: no cover (compiled)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _dot(a, b):  # pragma: no cover (compiled)
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _kinematics(q, P, n, R, o, z, c, Iw):  # pragma: no cover (compiled)
    """Body rotations R (n,3,3), joint origins o, world axes z, COMs c (n,3), world inertias Iw (n,3,3)."""
    fR, fp, ax, K, K2, mass, com, inertia, zaxis, grav = _unpack(P, n)
    Rp = np.eye(3)
    pp = np.zeros(3)
    Rj = np.empty((3, 3))
    Rq = np.empty((3, 3))
    T = np.empty((3, 3))
    for k in range(n):
        _mat3(Rp, fR[k], Rj)
        for i in range(3):
            o[k, i] = Rp[i, 0] * fp[k, 0] + Rp[i, 1] * fp[k, 1] + Rp[i, 2] * fp[k, 2] + pp[i]
        s, co = math.sin(q[k]), math.cos(q[k])
        if zaxis[k] == 1.0:   # about the joint frame's z axis (every Baxter joint)
            Rq[0, 0], Rq[0, 1], Rq[0, 2] = co, -s, 0.0
            Rq[1, 0], Rq[1, 1], Rq[1, 2] = s, co, 0.0
            Rq[2, 0], Rq[2, 1], Rq[2, 2] = 0.0, 0.0, 1.0
        else:                 # Rodrigues: I + sin(q) K + (1 − cos(q)) K²
            for i in range(3):
                for j in range(3):
                    Rq[i, j] = (1.0 if i == j else 0.0) + s * K[k, i, j] + (1.0 - co) * K2[k, i, j]
        _mat3(Rj, Rq, R[k])
        for i in range(3):
            pp[i] = o[k, i]
        Rp = R[k]
    for k in range(n):
        for i in range(3):
            z[k, i] = R[k, i, 0] * ax[k, 0] + R[k, i, 1] * ax[k, 1] + R[k, i, 2] * ax[k, 2]
            c[k, i] = o[k, i] + R[k, i, 0] * com[k, 0] + R[k, i, 1] * com[k, 1] + R[k, i, 2] * com[k, 2]
        _mat3(R[k], inertia[k], T)
        for i in range(3):   # Iw = R I Rᵀ
            for j in range(3):
                Iw[k, i, j] = T[i, 0] * R[k, j, 0] + T[i, 1] * R[k, j, 1] + T[i, 2] * R[k, j, 2]


@njit(cache=True)
def _mass_gravity(P, n, o, z, c, Iw, M, G, Jv, y):  # pragma: no cover (compiled)
    """M (n,n) and G (n,) from the kinematics; leaves Jv[b, k] = z_k × (c_b − o_k) (k ≤ b) and
    y[b, k] = Iw_b z_k for the derivatives."""
    mass = P[33 * n:34 * n]
    grav = P[47 * n:47 * n + 3]
    r = np.empty(3)
    for b in range(n):
        for k in range(b + 1):
            for i in range(3):
                r[i] = c[b, i] - o[k, i]
            _cross(z[k], r, Jv[b, k])
            for i in range(3):
                y[b, k, i] = Iw[b, i, 0] * z[k, 0] + Iw[b, i, 1] * z[k, 1] + Iw[b, i, 2] * z[k, 2]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for b in range(j, n):   # body b moves with joints i and j when i, j ≤ b
                s += mass[b] * _dot(Jv[b, i], Jv[b, j]) + _dot(z[i], y[b, j])
            M[i, j] = s
            M[j, i] = s
    # G_k = −g · (z_k × (S_k − m_k o_k)), m_k, S_k: mass and first moment of the bodies beyond joint k
    m_out = 0.0
    S = np.zeros(3)
    v = np.empty(3)
    w = np.empty(3)
    for k in range(n - 1, -1, -1):
        m_out += mass[k]
        for i in range(3):
            S[i] += mass[k] * c[k, i]
        for i in range(3):
            v[i] = S[i] - m_out * o[k, i]
        _cross(z[k], v, w)
        G[k] = -_dot(w, grav)


@njit(cache=True)
def _mass_derivative(P, n, o, z, c, Iw, Jv, y, dM):  # pragma: no cover (compiled)
    """dM[j] = ∂M/∂q_j (n, n, n), the closed form of :meth:`RigidBodyModel.dM`."""
    mass = P[33 * n:34 * n]
    dJv = np.empty((n, 3))
    dJw = np.empty((n, 3))
    r_bj = np.empty(3)
    r_bk = np.empty(3)
    t1 = np.empty(3)
    t2 = np.empty(3)
    dz = np.empty(3)
    zy = np.empty((n, 3))
    zz = np.empty((n, 3))
    for j in range(n):
        for a in range(n):
            for b in range(n):
                dM[j, a, b] = 0.0
    for b in range(n):
        for j in range(b + 1):          # only the joints j ≤ b move body b
            for i in range(3):
                r_bj[i] = c[b, i] - o[j, i]
            for k in range(b + 1):
                for i in range(3):
                    r_bk[i] = c[b, i] - o[k, i]
                if j < k:               # joint j turns axis k: ∂z_k = z_j × z_k
                    _cross(z[j], z[k], dz)
                    _cross(dz, r_bk, t1)
                    _cross(z[j], r_bk, t2)
                    _cross(z[k], t2, r_bk)
                    for i in range(3):
                        dJv[k, i] = t1[i] + r_bk[i]
                        dJw[k, i] = dz[i]
                else:                   # j ≥ k: only the COM moves, ∂c_b = z_j × (c_b − o_j)
                    _cross(z[j], r_bj, t2)
                    _cross(z[k], t2, t1)
                    for i in range(3):
                        dJv[k, i] = t1[i]
                        dJw[k, i] = 0.0
                _cross(z[j], y[b, k], zy[k])    # z_j × (Iw_b z_k)
                _cross(z[j], z[k], zz[k])       # z_j × z_k
            mb = mass[b]
            for k in range(b + 1):
                a0, a1, a2 = dJv[k, 0], dJv[k, 1], dJv[k, 2]           # ∂Jv_b[:, k]
                p0, p1, p2 = Jv[b, k, 0], Jv[b, k, 1], Jv[b, k, 2]     # Jv_b[:, k]
                w0, w1, w2 = dJw[k, 0], dJw[k, 1], dJw[k, 2]           # ∂Jw_b[:, k]
                y0, y1, y2 = y[b, k, 0], y[b, k, 1], y[b, k, 2]        # Iw_b z_k
                z0, z1, z2 = z[k, 0], z[k, 1], z[k, 2]
                for l in range(k, b + 1):
                    # m (dJv_kᵀ Jv_l + Jv_kᵀ dJv_l) + dJw_kᵀ Iw z_l + z_kᵀ Iw dJw_l + z_kᵀ dIw z_l,
                    # dIw = [z_j]× Iw − Iw [z_j]×: z_kᵀ dIw z_l = z_k·(z_j × Iw z_l) − (Iw z_k)·(z_j × z_l)
                    s = mb * (a0 * Jv[b, l, 0] + a1 * Jv[b, l, 1] + a2 * Jv[b, l, 2]
                              + p0 * dJv[l, 0] + p1 * dJv[l, 1] + p2 * dJv[l, 2])
                    s += w0 * y[b, l, 0] + w1 * y[b, l, 1] + w2 * y[b, l, 2]
                    s += y0 * dJw[l, 0] + y1 * dJw[l, 1] + y2 * dJw[l, 2]
                    s += z0 * zy[l, 0] + z1 * zy[l, 1] + z2 * zy[l, 2]
                    s -= y0 * zz[l, 0] + y1 * zz[l, 1] + y2 * zz[l, 2]
                    dM[j, k, l] += s
                    if l != k:
                        dM[j, l, k] += s


@njit(cache=True)
def _coriolis(dM, qd, n, C):  # pragma: no cover (compiled)
    """C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k (Christoffel)."""
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += (dM[k, i, j] + dM[j, i, k] - dM[i, j, k]) * qd[k]
            C[i, j] = 0.5 * s


@njit(cache=True)
def _work(n):  # pragma: no cover (compiled)
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3, 3)),
            np.empty((n, n, 3)), np.empty((n, n, 3)))


@njit(cache=True)
def terms_into(q, qd, out, P, n):  # pragma: no cover (compiled)
    """``out[:n²] = M`` (row-major), ``out[n²:2n²] = C``, ``out[2n²:] = G`` at (q, q̇)."""
    R, o, z, c, Iw, Jv, y = _work(n)
    _kinematics(q, P, n, R, o, z, c, Iw)
    M = np.empty((n, n))
    G = np.empty(n)
    _mass_gravity(P, n, o, z, c, Iw, M, G, Jv, y)
    dM = np.empty((n, n, n))
    _mass_derivative(P, n, o, z, c, Iw, Jv, y, dM)
    C = np.empty((n, n))
    _coriolis(dM, qd, n, C)
    n2 = n * n
    for i in range(n):
        for j in range(n):
            out[i * n + j] = M[i, j]
            out[n2 + i * n + j] = C[i, j]
        out[2 * n2 + i] = G[i]


@njit(cache=True)
def mass_gravity(q, P, n):  # pragma: no cover (compiled)
    """``(M, G)`` at q."""
    R, o, z, c, Iw, Jv, y = _work(n)
    _kinematics(q, P, n, R, o, z, c, Iw)
    M = np.empty((n, n))
    G = np.empty(n)
    _mass_gravity(P, n, o, z, c, Iw, M, G, Jv, y)
    return M, G


@njit(cache=True)
def mass_derivative(q, P, n):  # pragma: no cover (compiled)
    """``dM`` (n, n, n) at q: ``dM[j] = ∂M/∂q_j``."""
    R, o, z, c, Iw, Jv, y = _work(n)
    _kinematics(q, P, n, R, o, z, c, Iw)
    M = np.empty((n, n))
    G = np.empty(n)
    _mass_gravity(P, n, o, z, c, Iw, M, G, Jv, y)
    dM = np.empty((n, n, n))
    _mass_derivative(P, n, o, z, c, Iw, Jv, y, dM)
    return dM


class _Kernel:
    """What the momentum observer calls on a compiled model (``model.kernel``): unchecked
    float64 (n,) arrays in, new arrays out (``terms_into`` writes ``out``)."""

    __slots__ = ("P", "n", "_n2")

    def __init__(self, P: np.ndarray, n: int):
        self.P, self.n, self._n2 = P, int(n), int(n) * int(n)

    def terms_into(self, q, qd, out) -> None:
        terms_into(q, qd, out, self.P, self.n)

    def terms(self, q, qd):
        n, n2 = self.n, self._n2
        out = np.empty(2 * n2 + n)
        terms_into(q, qd, out, self.P, n)
        return out[:n2].reshape(n, n), out[n2:2 * n2].reshape(n, n), out[2 * n2:]

    def mass(self, q):
        return mass_gravity(q, self.P, self.n)[0]

    def gravity(self, q):
        return mass_gravity(q, self.P, self.n)[1]


class FastRigidBodyModel:
    """:class:`~admit_course.robot.dynamics.RigidBodyModel`'s dynamics compiled (module docstring).

    Parameters
    ----------
    model : RigidBodyModel
        The Python model (e.g. ``Baxter.model``); its numbers are copied, it is kept for the
        kinematic helpers (``frames``, ``link_pose``, ``jacobian``).
    """

    def __init__(self, model: RigidBodyModel):
        if not isinstance(model, RigidBodyModel):
            raise TypeError(f"FastRigidBodyModel needs a RigidBodyModel, got {type(model).__name__}")
        self.python_model = model
        self.joint_names = model.joint_names
        self.gravity = np.asarray(model.gravity, float).copy()
        self.link_body = model.link_body
        self._n = model.n
        self._P = pack_model(model)
        self.kernel = _Kernel(self._P, self._n)

    @property
    def n(self) -> int:
        return self._n

    def _q(self, q, name="q") -> np.ndarray:
        return np.ascontiguousarray(vector(q, self._n, name))

    # ------------------------------------------------------------------ dynamics (compiled)
    def M(self, q) -> np.ndarray:
        """Inertia matrix ``M(q)`` (n, n), kg m² — eq. (4)."""
        return mass_gravity(self._q(q), self._P, self._n)[0]

    def G(self, q) -> np.ndarray:
        """Gravity torque ``G(q)`` (n,), N m — eq. (4)."""
        return mass_gravity(self._q(q), self._P, self._n)[1]

    def dM(self, q) -> np.ndarray:
        """``dM[j] = ∂M/∂q_j`` (n, n, n)."""
        return mass_derivative(self._q(q), self._P, self._n)

    def terms(self, q, qd):
        """``(M(q), C(q, q̇), G(q))`` in one compiled call."""
        return self.kernel.terms(self._q(q), self._q(qd, "qd"))

    def C(self, q, qd) -> np.ndarray:
        """Coriolis matrix ``C(q, q̇)`` (n, n), Christoffel form (``Ṁ = C + Cᵀ``, eq. 8)."""
        return self.terms(q, qd)[1]

    def Mdot(self, q, qd) -> np.ndarray:
        """``Ṁ = Σ_k ∂M/∂q_k q̇_k`` (n, n)."""
        return np.einsum("kij,k->ij", self.dM(q), self._q(qd, "qd"))

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """``τ = M q̈ + C q̇ + G`` with no external torque, N m."""
        qdd = self._q(qdd, "qdd")
        qd = self._q(qd, "qd")
        M, C, G = self.terms(q, qd)
        return M @ qdd + C @ qd + G

    # ------------------------------------------------------------------ kinematics (delegated)
    def frames(self, q) -> np.ndarray:
        return self.python_model.frames(q)

    def link_pose(self, q, link: str) -> np.ndarray:
        return self.python_model.link_pose(q, link)

    def jacobian(self, q, link: str, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        return self.python_model.jacobian(q, link, point)


# ----------------------------------------------------------------------------- a force at a point
@njit(cache=True)
def point_force_into(q, P, n, body, point, force, tau, world):  # pragma: no cover (compiled)
    """The joint torque of a force at a point fixed on body ``body``, ``tau −= Jᵀ F`` (eq. (4)'s
    sign: ``τ_ext = −Jᵀ F``), with ``J[:, k] = z_k × (p − o_k)`` for ``k ≤ body`` (the linear
    Jacobian of :meth:`RigidBodyModel.jacobian`), and the point's world position ``world = p``.

    ``point`` (3,): the point in the body frame; ``force`` (3,): world frame, N; ``tau`` (n,) is
    added to, ``world`` (3,) written."""
    R = np.empty((n, 3, 3))
    o = np.empty((n, 3))
    z = np.empty((n, 3))
    c = np.empty((n, 3))
    Iw = np.empty((n, 3, 3))
    _kinematics(q, P, n, R, o, z, c, Iw)
    for i in range(3):
        world[i] = R[body, i, 0] * point[0] + R[body, i, 1] * point[1] + R[body, i, 2] * point[2] + o[body, i]
    r = np.empty(3)
    Jk = np.empty(3)
    for k in range(body + 1):
        for i in range(3):
            r[i] = world[i] - o[k, i]
        _cross(z[k], r, Jk)
        tau[k] -= Jk[0] * force[0] + Jk[1] * force[1] + Jk[2] * force[2]


class PointForce:
    """A force applied at a point fixed on a link of ``model``, compiled: :meth:`torque_into`
    adds its joint torque ``−J(q)ᵀ F`` (:meth:`RigidBodyModel.jacobian`'s ``J``) to ``tau`` and
    returns the point's world position, in one forward-kinematics pass.

    Parameters
    ----------
    model : RigidBodyModel
        The model whose kinematics place the point (for a plant's true torque: its exact model).
    link : str
        A URDF link of ``model``; one on the static part (no active joint moves it) gives no torque.
    point : (3,) m, in the link frame.   force : (3,) N, world frame.
    """

    __slots__ = ("P", "n", "body", "point", "force", "static", "_world")

    def __init__(self, model: RigidBodyModel, link: str, point, force):
        if link not in model.link_body:
            raise ValueError(f"unknown link {link!r}")
        b, Tl = model.link_body[link]
        self.P, self.n, self.body = pack_model(model), int(model.n), int(b)
        self.point = np.ascontiguousarray(Tl[:3, :3] @ np.asarray(point, float) + Tl[:3, 3])   # in the body frame
        self.force = np.ascontiguousarray(np.asarray(force, float))
        self.static = b < 0
        self._world = np.empty(3)

    def torque_into(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``tau −= J(q)ᵀ F`` (``q`` a float64 (n,) array, unchecked); returns the point's world position (3,)."""
        if self.static:
            return self.point.copy()
        world = self._world
        point_force_into(q, self.P, self.n, self.body, self.point, self.force, tau, world)
        return world
