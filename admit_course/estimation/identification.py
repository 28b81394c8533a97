"""Identify what an observer's model lacks, by the classic least-squares regressor of the dynamics.

The rigid-body dynamics of eq. (4) are linear in each body's ten inertial parameters
``π_b = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz)`` (``c`` the centre of mass
and ``I`` the inertia about the body frame's origin, both in the body frame) [2]::

    M(q) q̈ + C(q, q̇) q̇ + G(q) = Y(q, q̇, q̈) π                                  (regressor)

and joint friction ``F_v q̇ + F_c tanh(q̇ / v_s)`` is linear in ``(F_v, F_c)``. On a run with no
contact the torque the joints received is therefore

    τ = Y(q, q̇, q̈) π + diag(q̇) F_v + diag(tanh(q̇ / v_s)) F_c

and least squares on the samples of one *excitation* run gives ``π`` and the friction. A
payload rigidly held by the gripper is part of the last body's ``π``; a catalogue model's error
(:mod:`admit_course.robot.catalogue`) is a change of every ``π_b``: both are identified at once.

:func:`inertial_regressor` computes ``Y`` from the package's own dynamics
(:meth:`~admit_course.robot.dynamics.RigidBodyModel.inverse_dynamics`): because the dynamics are
linear in ``π``, column ``i`` of ``Y`` is the inverse dynamics of the model whose parameters are
``π + e_i`` less that of ``π`` (exact, not a finite-difference approximation; the test compares
it with a central difference and with ``Y π = τ``). Not every combination of the 70 parameters of
a 7-joint arm acts on the torques (the *base parameters* are those that do [2]); the fit
(:func:`identify_dynamics`) is regularised towards the prior model (the catalogue), so the
combinations the data cannot see stay at the prior's values.

References
----------
.. [1] C. Yang et al., "Force Sensorless Admittance Control for Teleoperation of Uncertain
   Robot Manipulator Using Neural Networks", IEEE Trans. SMC: Systems.
.. [2] W. Khalil and E. Dombre, *Modeling, Identification and Control of Robots*, ch. 12
   (the dynamic identification model, base parameters, excitation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from admit_course.robot.baxter import JointFriction
from admit_course.robot.dynamics import RigidBodyModel

__all__ = ["inertial_parameters", "with_parameters", "inertial_regressor", "friction_regressor",
           "DynamicsFit", "identify_dynamics", "smooth_signals"]

_IDX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _skew2(c: np.ndarray) -> np.ndarray:
    """``|c|² 1 − c cᵀ`` (the parallel-axis term per unit mass)."""
    return c @ c * np.eye(3) - np.outer(c, c)


def inertial_parameters(model: RigidBodyModel) -> np.ndarray:
    """``π`` (n, 10): per body ``(m, m c, I_o)`` with ``I_o = I_c + m (|c|² 1 − c cᵀ)`` the inertia
    about the body frame's origin (parallel-axis theorem), six entries ``xx xy xz yy yz zz``."""
    out = np.zeros((model.n, 10))
    for b in range(model.n):
        m, c, Ic = model.mass[b], model.com[b], model.inertia[b]
        Io = Ic + m * _skew2(c)
        out[b, 0], out[b, 1:4] = m, m * c
        out[b, 4:] = [Io[i, j] for i, j in _IDX]
    return out


def with_parameters(model: RigidBodyModel, pi) -> RigidBodyModel:
    """``model`` with inertial parameters ``pi`` ((n, 10) or (10 n,), as :func:`inertial_parameters`).
    A body's mass must be > 0 (its centre of mass is ``h / m``)."""
    pi = np.asarray(pi, float).reshape(model.n, 10)
    if not np.all(np.isfinite(pi)):
        raise ValueError("inertial parameters must be finite")
    mass, com, inertia = np.zeros(model.n), np.zeros((model.n, 3)), np.zeros((model.n, 3, 3))
    for b in range(model.n):
        m = pi[b, 0]
        if not m > 0:
            raise ValueError(f"body {b} ({model.joint_names[b]}): mass {m} must be > 0")
        c = pi[b, 1:4] / m
        Io = np.zeros((3, 3))
        for v, (i, j) in zip(pi[b, 4:], _IDX):
            Io[i, j] = Io[j, i] = v
        mass[b], com[b], inertia[b] = m, c, Io - m * _skew2(c)
    return RigidBodyModel(model.joint_names, model.fixed, model.axes, mass, com, inertia, model.link_body,
                          np.asarray(model.gravity, float))


def _fast(model):
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel

    return FastRigidBodyModel(model)


def inertial_regressor(model: RigidBodyModel, q, qd, qdd) -> np.ndarray:
    """``Y`` (N, n, 10 n) with ``Y[k] π = M(q_k) q̈_k + C(q_k, q̇_k) q̇_k + G(q_k)`` for every ``π``
    (flattened body by body as :func:`inertial_parameters`), from ``model``'s inverse dynamics
    (module docstring: column ``i`` is the dynamics of ``π + s e_i`` less that of ``π``, over ``s``)."""
    q, qd, qdd = (np.atleast_2d(np.asarray(a, float)) for a in (q, qd, qdd))
    if not (q.shape == qd.shape == qdd.shape and q.shape[1] == model.n):
        raise ValueError(f"q, qd, qdd must be (N, {model.n}) each, got {q.shape}, {qd.shape}, {qdd.shape}")
    pi0 = inertial_parameters(model).ravel()
    base = _fast(model)
    tau0 = np.array([base.inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd)])
    Y = np.empty((len(q), model.n, pi0.size))
    for i in range(pi0.size):
        s = max(abs(pi0[i]), 1e-3)                    # a step the body's mass stays positive with (s > 0)
        step = pi0.copy()
        step[i] += s
        m = _fast(with_parameters(model, step))
        Y[:, :, i] = (np.array([m.inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd)]) - tau0) / s
    return Y


def friction_regressor(qd, v_s: float) -> np.ndarray:
    """``(N, n, 2 n)``: ``[diag(q̇), diag(tanh(q̇ / v_s))]`` per sample, for ``(F_v, F_c)``."""
    qd = np.atleast_2d(np.asarray(qd, float))
    if not v_s > 0:
        raise ValueError(f"v_s must be > 0 rad/s, got {v_s}")
    N, n = qd.shape
    F = np.zeros((N, n, 2 * n))
    i = np.arange(n)
    F[:, i, i] = qd
    F[:, i, n + i] = np.tanh(qd / v_s)
    return F


def smooth_signals(t, q, qd, tau, cutoff_hz: float):
    """Zero-phase low-pass (4th-order Butterworth, :func:`scipy.signal.filtfilt`) of ``q, q̇, τ``
    at ``cutoff_hz``, and ``q̈`` the derivative of the filtered ``q̇``: one filter for the torque
    and the regressor's inputs, as identification practice has it [2]."""
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, float)
    dt = float(np.median(np.diff(t)))
    nyq = 0.5 / dt
    if not 0 < cutoff_hz < nyq:
        raise ValueError(f"cutoff_hz must be in (0, {nyq:g}) Hz (the Nyquist frequency of the samples), got {cutoff_hz}")
    b, a = butter(4, cutoff_hz / nyq)
    qf, qdf, tf = (filtfilt(b, a, np.asarray(x, float), axis=0) for x in (q, qd, tau))
    return qf, qdf, np.gradient(qdf, t, axis=0), tf


@dataclass(frozen=True)
class DynamicsFit:
    """What :func:`identify_dynamics` found.

    model : the prior with the identified inertial parameters; friction : viscous + Coulomb;
    delta_pi : (n, 10) identified − prior parameters; rms_prior / rms_fit (n,): RMS of the
    torque the prior model (no friction) and the identified one leave unexplained on the samples;
    samples; rank : numerical rank of the stacked regressor (the number of base parameters it
    sees, with friction); physically_valid : every body's mass > 0 and inertia about its centre
    positive definite with the triangle inequality.
    """

    model: RigidBodyModel
    friction: JointFriction
    delta_pi: np.ndarray
    rms_prior: tuple
    rms_fit: tuple
    samples: int
    rank: int
    physically_valid: bool

    def summary(self) -> dict:
        """JSON-serialisable."""
        return {"friction_viscous": list(self.friction.viscous), "friction_coulomb": list(self.friction.coulomb),
                "v_s": self.friction.v_s, "delta_mass_kg": self.delta_pi[:, 0].tolist(),
                "rms_prior_nm": list(self.rms_prior), "rms_fit_nm": list(self.rms_fit), "samples": self.samples,
                "regressor_rank": self.rank, "physically_valid": self.physically_valid}


def _valid(model: RigidBodyModel) -> bool:
    for b in range(model.n):
        w = np.linalg.eigvalsh(0.5 * (model.inertia[b] + model.inertia[b].T))
        if not (model.mass[b] > 0 and w.min() > 0 and w[2] <= w[0] + w[1] + 1e-12 * w[2]):
            return False
    return True


def identify_dynamics(prior: RigidBodyModel, t, q, qd, tau, *, v_s: float, cutoff_hz: float = 5.0,
                      stride: int = 20, regularization: float = 1e-3) -> DynamicsFit:
    """Fit the inertial parameters and the joint friction to a no-contact run.

    Parameters
    ----------
    prior : the model to start from (the catalogue); its parameters are the regularisation's target.
    t, q, qd, tau : (N,), (N, n) the run's time, measured angles and velocities and the torque the
        joints received (``tau_applied``), with no contact; or lists of these, one per run (each
        filtered on its own, the samples stacked).
    v_s : rad/s, the smooth sign's scale of the friction model (the identification's own setting).
    cutoff_hz : the low-pass of :func:`smooth_signals`; stride : keep every ``stride``-th sample.
    regularization : weight of ``‖D (π − π_prior)‖²`` against the torque residual, with ``D``
        each parameter's prior magnitude (a mass in kg, a first moment in kg m, an inertia in
        kg m²; at least 1e-3): it fixes the combinations the run does not excite.

    Returns
    -------
    DynamicsFit
        Bounded linear least squares (:func:`scipy.optimize.lsq_linear`) on
        ``τ − Y π_prior = Y Δπ + friction`` stacked with the regularisation; ``F_v, F_c ≥ 0``.
    """
    runs = list(zip(t, q, qd, tau)) if isinstance(t, (list, tuple)) else [(t, q, qd, tau)]
    parts = []
    for t_, q_, qd_, tau_ in runs:
        t_ = np.asarray(t_, float)
        q_, qd_, tau_ = (np.asarray(a, float) for a in (q_, qd_, tau_))
        if not (q_.shape == qd_.shape == tau_.shape and q_.ndim == 2 and q_.shape[1] == prior.n and len(t_) == len(q_)):
            raise ValueError(f"t (N,), q, qd, tau (N, {prior.n}) expected, got {t_.shape}, {q_.shape}, {qd_.shape}, "
                             f"{tau_.shape}")
        sm = smooth_signals(t_, q_, qd_, tau_, cutoff_hz)
        edge = max(1, int(round(0.1 / float(np.median(np.diff(t_))))))     # 0.1 s at each end: the filter's edges
        keep = slice(edge, len(t_) - edge, int(stride))
        parts.append([x[keep] for x in sm])
    qf, qdf, qddf, tf = (np.concatenate([p[i] for p in parts]) for i in range(4))
    if len(qf) < 10:
        raise ValueError(f"identify_dynamics: {len(qf)} samples after the stride and edges; need >= 10 (a longer run)")
    n = prior.n
    Y = inertial_regressor(prior, qf, qdf, qddf)
    Fr = friction_regressor(qdf, v_s)
    pi0 = inertial_parameters(prior).ravel()
    r = tf - np.einsum("knp,p->kn", Y, pi0)                 # what the prior leaves unexplained
    A = np.concatenate([Y, Fr], axis=2).reshape(-1, Y.shape[2] + 2 * n)
    D = np.r_[np.maximum(np.abs(pi0), 1e-3), np.zeros(2 * n)]
    scale = np.sqrt(len(qf))
    A_reg = np.vstack([A, regularization * scale * np.diag(D)])
    b_reg = np.r_[r.reshape(-1), np.zeros(A.shape[1])]
    lower = np.r_[np.full(pi0.size, -np.inf), np.zeros(2 * n)]             # friction dissipates: F_v, F_c >= 0
    x = lsq_linear(A_reg, b_reg, bounds=(lower, np.full(A.shape[1], np.inf))).x
    sv = np.linalg.svd(A / np.maximum(np.linalg.norm(A, axis=0), 1e-300), compute_uv=False)
    rank = int(np.sum(sv > 1e-6 * sv[0]))
    dpi = x[: pi0.size]
    fv, fc = x[pi0.size: pi0.size + n], x[pi0.size + n:]
    model = with_parameters(prior, pi0 + dpi)
    left = r - (A @ x).reshape(r.shape)
    return DynamicsFit(model, JointFriction(tuple(map(float, fv)), tuple(map(float, fc)), float(v_s)),
                       dpi.reshape(n, 10), tuple(np.sqrt(np.mean(r**2, 0)).tolist()),
                       tuple(np.sqrt(np.mean(left**2, 0)).tolist()), int(len(qf)), rank, _valid(model))
