"""The control law of §III of [1] (eqs. 25–40), written to be read beside the paper.

Plain numpy, one small function per equation, the paper's names and symbols. This is what the
controllers of :mod:`admit_course.control.adaptive` compute at every step: their
``backend="numpy"`` runs :func:`law_step` end to end; the default ``backend="numba"`` runs a
compiled kernel on packed buffers (``admit_course.control._fast_law``, fast but not meant to be
read) which the tests hold equal to this module to 1e-12.

Symbols (n joints; shapes; units)

============================  ===============  ====================================================
``q``, ``qd``                 (n,)             joint positions q (rad), velocities q̇ (rad/s)
``q_r``, ``qd_r``, ``qdd_r``  (n,)             reference q_r, q̇_r, q̈_r (rad, rad/s, rad/s²)
``e``, ``edot``               (n,)             e = q − q_r (eq. 25), ė = q̇ − q̇_r
``rho``, ``sigma``            scalars          funnel ρ(t) (eq. 26, rad) and bound ratio σ
``sign``                      (n,) of ±1       the case s of eqs. (27b)/(28) per joint
``x``                         (n,)             normalised error e/ρ (dimensionless)
``eta``, ``Pd``               (n,)             η = P(x) (eq. 30) and Ṗ = dP/dx (eq. 33a)
``v_d``, ``vdot_d``           (n,)             v^d (eq. 31, rad/s) and v̇^d (rad/s²)
``e_v``                       (n,)             e_v = q̇ − v^d (eq. 25), rad/s
``s_M``, ``s_C``, ``s_G``     (l_M,), ...      node vectors of eq. (21): s_M(q), s_C(q, q̇), s_G(q)
``Z_M``, ``Z_C``, ``Z_G``     (n l_M,), ...    regressors v̇^d ⊗ s_M, v^d ⊗ s_C, s_G (eq. 37)
``W_M``, ``W_C``, ``W_G``     (n l_M, n), ...  weights Ŵ_M, Ŵ_C (n l_C, n), Ŵ_G (l_G, n)
``M_hat``, ``C_hat``          (n, n)           M̂ = Ŵ_Mᵀ S_M, Ĉ = Ŵ_Cᵀ S_C with S = I_n ⊗ s (E5.2)
``G_hat``, ``tau``            (n,)             Ĝ = Ŵ_Gᵀ s_G and the torque τ (N m)
============================  ===============  ====================================================

Corrections of the printed paper used here (``notebooks/errata/controller.md``): P(0) = 0
(E5.1, in :func:`~admit_course.control.performance.transform`), the weight dimensions of
eq. (37) (E5.2), the signs of eq. (35) (E5.4) and of eq. (40) (E5.5): the signs for which every
cross term of V̇ (eq. 42) cancels. "Without the transformation" (comparison 1 of §IV-B) is the
same design with V1 = ½ eᵀe: v^d = q̇_r − k1 e and the cross term e.

References
----------
[1] Yang et al., IEEE Trans. SMC: Systems (see :mod:`admit_course.control.performance`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from admit_course.control.performance import Funnel, desired_velocity, transform, transform_derivative
from admit_course.control.rbfnn import RBFBasis, rbf_features

__all__ = ["tracking_error", "velocity_error", "normalised_error", "transformed_error", "desired_velocity",
           "desired_acceleration", "plain_desired_velocity", "plain_desired_acceleration", "cross_term",
           "node_vectors", "regressors", "estimates", "control_torque", "weight_step", "LawStep", "law_step"]


# --------------------------------------------------------------- errors, eq. (25)
def tracking_error(q, q_r) -> np.ndarray:
    """Position tracking error ``e = q − q_r`` (eq. 25), (n,) rad."""
    return np.asarray(q, float) - q_r                                    # eq. (25)


def velocity_error(qd, v_d) -> np.ndarray:
    """Velocity error ``e_v = q̇ − v^d`` (eq. 25), (n,) rad/s."""
    return np.asarray(qd, float) - v_d                                   # eq. (25)


# ------------------------------------------------- error transformation, eqs. (26)–(33)
def normalised_error(e, rho: float, sigma: float, sign, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Normalised error ``x = e/ρ``, kept ``margin`` inside the open domain of P.

    The domain of P is ``s x ∈ (−σ, 1)`` (eq. 29, both cases). A joint whose ``s x`` is not
    in ``(−σ + margin, 1 − margin)`` has left the funnel (e.g. under torque saturation): its
    ``x`` is clipped to that interval, so η and Ṗ stay finite (the controller then pushes
    back as hard as it can), and it is flagged.

    Parameters
    ----------
    e : (n,) ndarray
        Tracking error, rad.
    rho : float
        ρ(t), rad (> 0).
    sigma : float
        Bound ratio σ of eqs. (27b)/(28).
    sign : (n,) ndarray of ±1
        Case s per joint (:meth:`~admit_course.control.performance.Funnel.signs`).
    margin : float
        How far inside the domain a clipped ``s x`` is put, in (0, 0.5).

    Returns
    -------
    x : (n,) ndarray
        ``e/ρ``, clipped where outside (dimensionless).
    outside : (n,) bool ndarray
        True where ``e/ρ`` was outside (a NaN counts as outside).
    """
    y = sign * e / rho                                      # s x: in (−σ, 1) inside the funnel
    outside = ~((-sigma + margin < y) & (y < 1.0 - margin))
    return sign * np.clip(y, -sigma + margin, 1.0 - margin), outside


def transformed_error(x, sigma: float, sign) -> tuple[np.ndarray, np.ndarray]:
    """``η = P(x)`` (eq. 30, P of eq. 28 corrected: E5.1) and ``Ṗ = dP/dx`` (eq. 33a), each (n,).

    ``x`` (n,) must be inside the open domain (:func:`normalised_error`); dimensionless.
    """
    eta = transform(x, sigma, sign)                                     # eq. (30)
    Pd = transform_derivative(x, sigma, sign)                           # eq. (33a)
    return eta, Pd


# ``desired_velocity`` (eq. 31) is :func:`admit_course.control.performance.desired_velocity`,
# re-exported here: ``v^d = −k1 ρ η + q̇_r + (ρ̇/ρ) e``.

def desired_acceleration(e, edot, qdd_r, eta, Pd, rho: float, rho_dot: float, rho_ddot: float, k1) -> np.ndarray:
    """``v̇^d``, the time derivative of eq. (31), (n,) rad/s².

    ``v^d = −k1 ρ η + q̇_r + (ρ̇/ρ) e`` with ``η = P(e/ρ)``, so ``η̇ = Ṗ (ė − (ρ̇/ρ) e)/ρ`` and::

        v̇^d = −k1 (ρ̇ η + ρ η̇) + q̈_r + (ρ̈/ρ − (ρ̇/ρ)²) e + (ρ̇/ρ) ė

    computed from measured ``e``, ``ė`` (no acceleration needed). ``rho``, ``rho_dot``,
    ``rho_ddot``: ρ, ρ̇, ρ̈ at t (rad, rad/s, rad/s², :meth:`Funnel.derivatives`); ``k1`` (n,) 1/s.
    """
    r = rho_dot / rho
    eta_dot = Pd * (edot - r * e) / rho                                 # d/dt P(e/ρ), eq. (33a)
    return -k1 * (rho_dot * eta + rho * eta_dot) + qdd_r + (rho_ddot / rho - r * r) * e + r * edot


def plain_desired_velocity(e, qd_r, k1) -> np.ndarray:
    """``v^d = q̇_r − k1 e`` (n,) rad/s: eq. (31) without the transformation (comparison 1)."""
    return qd_r - k1 * e


def plain_desired_acceleration(edot, qdd_r, k1) -> np.ndarray:
    """``v̇^d = q̈_r − k1 ė`` (n,) rad/s²: the derivative of :func:`plain_desired_velocity`."""
    return qdd_r - k1 * edot


def cross_term(eta, Pd, rho: float) -> np.ndarray:
    """``Ṗ η / ρ`` (n,): the term of V̇1 (V1 = ½ηᵀη) that eq. (35) cancels (without the
    transformation it is ``e``, from V1 = ½eᵀe)."""
    return Pd * eta / rho


# ------------------------------------------------------- networks, eqs. (21), (36), (37)
def node_vectors(q, qd, basis_M: RBFBasis, basis_C: RBFBasis, basis_G: RBFBasis):
    """The Gaussian node vectors of eq. (21): ``s_M(q)`` (l_M,), ``s_C(q, q̇)`` (l_C,), ``s_G(q)`` (l_G,).

    Dimensionless; ``basis_C`` takes the 2n-D input (q, q̇).
    """
    s_M = rbf_features(q, basis_M.centres, basis_M.widths)                          # eq. (21)
    s_C = rbf_features(np.concatenate([q, qd]), basis_C.centres, basis_C.widths)    # eq. (21)
    s_G = rbf_features(q, basis_G.centres, basis_G.widths)                          # eq. (21)
    return s_M, s_C, s_G


def regressors(v_d, vdot_d, s_M, s_C, s_G):
    """The regressors of eq. (37) (dimensions of errata E5.2), with ``S = I_n ⊗ s``:

    ``Z_M = S_M v̇^d = v̇^d ⊗ s_M`` (n l_M,), ``Z_C = S_C v^d = v^d ⊗ s_C`` (n l_C,) and
    ``Z_G = s_G`` (l_G,); stacked, ``Z = [Z_M; Z_C; Z_G]``. ``M̂ v̇^d = Ŵ_Mᵀ Z_M`` and so on.
    """
    return np.kron(vdot_d, s_M), np.kron(v_d, s_C), s_G                # eq. (37)


def estimates(W_M, W_C, W_G, s_M, s_C, s_G):
    """The networks' estimates (eqs. 36, 37; E5.2): ``M̂ = Ŵ_Mᵀ S_M``, ``Ĉ = Ŵ_Cᵀ S_C`` (n, n)
    with ``S = I_n ⊗ s`` (n l, n), and ``Ĝ = Ŵ_Gᵀ s_G`` (n,).

    Column j of M̂ is ``Ŵ_{M,j}ᵀ s_M``, ``Ŵ_{M,j}`` the j-th ``l_M``-row block of Ŵ_M.
    Units: those of M (kg m²), C (N m s), G (N m), carried by the weights.
    """
    n = W_G.shape[1]
    S_M = np.kron(np.eye(n), s_M[:, None])                              # I_n ⊗ s_M, (n l_M, n)
    S_C = np.kron(np.eye(n), s_C[:, None])                              # I_n ⊗ s_C, (n l_C, n)
    return W_M.T @ S_M, W_C.T @ S_C, W_G.T @ s_G                        # eq. (37)


# ------------------------------------------------------------ torque and weights
def control_torque(e_v, v_d, vdot_d, M_hat, C_hat, G_hat, tau_ext_hat, cross, k2) -> np.ndarray:
    """The control torque, eq. (35) **corrected** (errata E5.4), (n,) N m::

        τ = −k2 e_v + M̂ v̇^d + Ĉ v^d + Ĝ + τ̂_ext − c,       c = Ṗη/ρ  (or e)

    ``k2`` (n,) N m s/rad; ``tau_ext_hat`` (n,) N m, the external-torque estimate (plant
    ``M q̈ + C q̇ + G + τ_ext = τ``); ``cross`` the term c (:func:`cross_term`).
    """
    return -k2 * e_v + M_hat @ vdot_d + C_hat @ v_d + G_hat + tau_ext_hat - cross     # eq. (35)


def weight_step(W, Z, e_v, theta, gamma: float, dt: float) -> np.ndarray:
    """One explicit-Euler step of the weight law, eq. (40) **corrected** (errata E5.5)::

        dŴ/dt = −Θ (Z e_vᵀ + γ Ŵ)          Ŵ ← Ŵ − dt Θ (Z e_vᵀ + γ Ŵ)

    Parameters
    ----------
    W : (L, n) ndarray
        Ŵ_M, Ŵ_C or Ŵ_G before the step (not modified).
    Z : (L,) ndarray
        Its regressor (:func:`regressors`).
    e_v : (n,) ndarray
        Velocity error, rad/s.
    theta : float or (n,)
        Adaptation gain Θ, a scalar or one per joint, acting on the columns of Ŵ
        (``−(Z e_vᵀ + γŴ) diag(Θ)``).
    gamma : float
        σ-modification γ.
    dt : float
        Controller period, s.

    Returns
    -------
    (L, n) ndarray
        Ŵ after the step.
    """
    return W - dt * theta * (np.outer(Z, e_v) + gamma * W)              # eq. (40)


# ------------------------------------------------------------------ one step
@dataclass(frozen=True)
class LawStep:
    """What one step of the law computed (all (n,) unless said; see the module's table).

    ``rho``, ``eta``, ``Pd``, ``outside`` are ``None`` without the transformation.
    ``W_M``, ``W_C``, ``W_G`` are the weights *after* the step.
    """

    e: np.ndarray
    edot: np.ndarray
    v_d: np.ndarray
    vdot_d: np.ndarray
    e_v: np.ndarray
    cross: np.ndarray
    M_hat: np.ndarray
    C_hat: np.ndarray
    G_hat: np.ndarray
    tau: np.ndarray
    W_M: np.ndarray
    W_C: np.ndarray
    W_G: np.ndarray
    rho: float | None = None
    eta: np.ndarray | None = None
    Pd: np.ndarray | None = None
    outside: np.ndarray | None = None


def law_step(t: float, q, qd, q_r, qd_r, qdd_r, W_M, W_C, W_G, *, k1, k2, basis_M: RBFBasis, basis_C: RBFBasis,
             basis_G: RBFBasis, gains, dt: float, tau_ext_hat=0.0, funnel: Funnel | None = None, sign=None,
             exit_margin: float = 1e-3) -> LawStep:
    """One controller step, eqs. (25)–(40): the torque τ(t) and the weights for t + dt.

    With ``funnel`` (the proposed controller, §III-A) the error is transformed (eqs. 26–31);
    with ``funnel=None`` it is not (comparison 1: ``v^d = q̇_r − k1 e``, cross term e).

    Parameters
    ----------
    t : float
        Time, s.
    q, qd, q_r, qd_r, qdd_r : (n,) array_like
        Measured q (rad), q̇ (rad/s) and the reference q_r, q̇_r, q̈_r.
    W_M, W_C, W_G : ndarray
        Ŵ_M (n l_M, n), Ŵ_C (n l_C, n), Ŵ_G (l_G, n) before the step (not modified).
    k1, k2 : (n,) ndarray
        Gains of v^d (1/s) and of e_v (N m s/rad).
    basis_M, basis_C, basis_G : RBFBasis
        Node layers of eq. (21); ``basis_C`` on the 2n-D (q, q̇).
    gains : NNGains
        Θ and γ of eq. (40) (attributes ``theta_M`` … ``gamma_G``).
    dt : float
        Controller period, s.
    tau_ext_hat : (n,) array_like or 0
        External-torque estimate τ̂_ext, N m.
    funnel : Funnel or None
        ρ(t) and σ (eqs. 26–28); ``None``: no transformation.
    sign : (n,) ndarray of ±1
        Case s per joint (with ``funnel``).
    exit_margin : float
        See :func:`normalised_error` (with ``funnel``).

    Returns
    -------
    LawStep
    """
    q, qd, k1, k2 = np.asarray(q, float), np.asarray(qd, float), np.asarray(k1, float), np.asarray(k2, float)
    e = tracking_error(q, q_r)                                          # eq. (25)
    edot = qd - qd_r
    if funnel is not None:
        rho, rho_dot, rho_ddot = funnel.derivatives(t)                  # eq. (26)
        x, outside = normalised_error(e, rho, funnel.sigma, sign, exit_margin)
        eta, Pd = transformed_error(x, funnel.sigma, sign)              # eqs. (30), (33a)
        v_d = desired_velocity(e, qd_r, rho, rho_dot, eta, k1)          # eq. (31)
        vdot_d = desired_acceleration(e, edot, qdd_r, eta, Pd, rho, rho_dot, rho_ddot, k1)
        cross = cross_term(eta, Pd, rho)
    else:
        rho = eta = Pd = outside = None
        v_d = plain_desired_velocity(e, qd_r, k1)
        vdot_d = plain_desired_acceleration(edot, qdd_r, k1)
        cross = e
    e_v = velocity_error(qd, v_d)                                       # eq. (25)
    s_M, s_C, s_G = node_vectors(q, qd, basis_M, basis_C, basis_G)      # eq. (21)
    M_hat, C_hat, G_hat = estimates(W_M, W_C, W_G, s_M, s_C, s_G)       # eq. (37)
    tau = control_torque(e_v, v_d, vdot_d, M_hat, C_hat, G_hat, tau_ext_hat, cross, k2)    # eq. (35)
    Z_M, Z_C, Z_G = regressors(v_d, vdot_d, s_M, s_C, s_G)              # eq. (37)
    g = gains
    return LawStep(e=e, edot=edot, v_d=v_d, vdot_d=vdot_d, e_v=e_v, cross=cross, M_hat=M_hat, C_hat=C_hat,
                   G_hat=G_hat, tau=tau,
                   W_M=weight_step(W_M, Z_M, e_v, g.theta_M, g.gamma_M, dt),                # eq. (40)
                   W_C=weight_step(W_C, Z_C, e_v, g.theta_C, g.gamma_C, dt),
                   W_G=weight_step(W_G, Z_G, e_v, g.theta_G, g.gamma_G, dt),
                   rho=rho, eta=eta, Pd=Pd, outside=outside)
