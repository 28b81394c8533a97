"""Sensorless external-torque estimation: the generalized-momentum observer of [1] §II-C.

The generalized momentum ``p = M(q) q̇`` (eq. 5) of the dynamics of eq. (4),
``M q̈ + C q̇ + G + τ_ext = τ``, evolves without joint accelerations (eqs. 9, 11, 12)::

    ṗ = u − τ_ext,        u = τ + Cᵀ(q, q̇) q̇ − G(q)

The external torque is modelled as ``τ̇_ext = A_τ τ_ext + w_τ`` (eq. 10, ``A_τ = 0`` a random
walk, or a Hurwitz matrix), which gives the linear state space of eq. (13) in
``x = [p; τ_ext]``, measured output ``y = p``. Two observers are offered, both following the
runner's protocol (``reset(q, qd)``, ``update(q, qd, tau) -> tau_hat``):

* :class:`MomentumObserver` — the paper's state observer (eq. 14) with the Kalman/Riccati gain
  ``L = P C_cᵀ R_c⁻¹`` (eq. 15), ``P`` from the ARE of eq. (16) with ``Q_c = diag(0, Q_τ)``
  (eq. 17), and the estimate of eq. (18). Per joint it is a 2nd-order Butterworth filter of the
  true torque with natural frequency ``ω = (Q_τ / R_c)^{1/4}`` when ``A_τ = 0`` (notebook 03).
* :class:`MomentumResidualObserver` — the classic first-order momentum residual
  (De Luca et al.), ``ṙ = K_O (τ_ext − r)``: the baseline every result is compared with.

Discrete time
-------------
Both are implemented as the **exact discretization** of their continuous observer
(``x̂̇ = (A − L C) x̂ + B u + L y``) at the control period ``dt`` (not a filterpy Kalman
filter with a discretized Q: the paper designs a continuous observer, and the exact map keeps
its poles, ``z = e^{s dt}``, at any ``ω dt``). The applied joint torque really is held constant
over a step by the plant, so it always enters with a zero-order hold. The other inputs,
``Cᵀq̇ − G`` and the measured momentum ``y = p``, are known at both ends of the step;
``discretization`` says how they enter:

* ``"foh"`` (default): first-order hold, linear in between — the right choice for a
  continuous plant (a real robot);
* ``"zoh"``: zero-order hold, the textbook choice; it lags half a step;
* ``"euler"``: the step's mean of ``u − τ`` taken as ``ΔM q̇⁺/dt − C q̇ − G`` (the discrete
  form of ``Cᵀq̇ = Ṁq̇ − Cq̇``, eq. (8)), which is *exactly* what a semi-implicit Euler
  integrator such as PyBullet's produces: ``p⁺ − p = dt (τ − C q̇ − G − τ_ext) + ΔM q̇⁺``.
  With it the observer's only error on the simulated Baxter is its own filter lag.

The continuous forms differ from the simulator's integrator by ``O(dt)``, proportional to
``q̇ q̈``: a few 10⁻² to 10⁻¹ N m during violent motion (hundreds of rad/s²) at ``dt`` = 1 ms,
which is why Experiment C uses ``"euler"`` (notebook 03 shows all three).

Backends
--------
One step of the discretized observer is :func:`observer_step`, plain numpy with the paper's
equation numbers (read it beside the paper). The observers run it as is with
``backend="numpy"``; the default ``backend="numba"`` runs the same arithmetic compiled, on one
packed buffer (the private module ``_fast_observer``), about ten times cheaper per step. Both give
the same estimates (to round-off, 1e-12) and the same errors.

In the runner, ``update(q_k, q̇_k, τ_{k−1})`` receives the torque applied over the last step
``[t_{k−1}, t_k)`` and the measurement at ``t_k``; the observer propagates its state over the
step and returns the estimate at ``t_k``.

References
----------
.. [1] C. Yang, G. Peng, L. Cheng, J. Na, Z. Li, "Force Sensorless Admittance Control for
   Teleoperation of Uncertain Robot Manipulator Using Neural Networks", IEEE Trans. SMC: Systems.
.. [2] A. De Luca, R. Mattone, "Sensorless robot collision detection and hybrid force/motion
   control", ICRA 2005 (the momentum residual).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from admit_course.checks import FLOAT64, integer, number, numbers, vector
from admit_course.estimation import _fast_observer as _fast

_F64 = FLOAT64

__all__ = [
    "ObserverError",
    "momentum_state_space",
    "process_noise",
    "observer_gain",
    "zoh_discretize",
    "foh_discretize",
    "momentum",
    "momentum_input",
    "observer_step",
    "MomentumObserver",
    "MomentumResidualObserver",
    "estimate_offline",
    "observability_rank",
    "DISCRETIZATIONS",
    "BACKENDS",
]


class ObserverError(ValueError):
    """Bad observer design input (shapes, definiteness, observability, A_τ stability)."""


# --------------------------------------------------------------------------- checks
def _floats(name: str, X, what: str = "numbers") -> np.ndarray:
    """``X`` as a float array; a string, ``None``, a bool or a ragged list is an
    :class:`ObserverError` naming ``name``, never converted."""
    return numbers(X, name, what, error=ObserverError)


def _dt(dt) -> float:
    """The step ``dt`` (s) as a float > 0, or an :class:`ObserverError` naming it."""
    return number(dt, "dt", minimum=0.0, exclusive=True, error=ObserverError)


def _model_size(model) -> int:
    """The number of joints of ``model``, which must have ``n``, ``M(q)`` and ``terms(q, q̇)``
    (a :class:`~admit_course.robot.dynamics.RigidBodyModel`, e.g. ``Baxter.model``)."""
    missing = [a for a in ("n", "M", "terms") if not hasattr(model, a)]
    if missing:
        raise TypeError(f"model must be a rigid-body model with n, M(q) and terms(q, qd) (e.g. Baxter.model), "
                        f"got {model!r} ({type(model).__name__}) without {', '.join(missing)}")
    return integer(model.n, "model.n", minimum=1, error=ObserverError)


def _as_matrix(name: str, X, shape: tuple[int, int] | None = None) -> np.ndarray:
    """2-D float array with an optional shape check, message naming the argument."""
    X = np.atleast_2d(_floats(name, X, "a matrix of numbers"))
    if X.ndim != 2:
        raise ObserverError(f"{name} must be a 2-D matrix, got an array of shape {X.shape}")
    if shape is not None and X.shape != shape:
        raise ObserverError(f"Incompatible dimensions of {name} matrix; expected {shape} but found {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ObserverError(f"{name} contains non-finite values")
    return X


def _diag_or_matrix(name: str, X, n: int) -> np.ndarray:
    """Scalar -> s I, (n,) -> diag, (n, n) -> itself."""
    X = _floats(name, X, f"numbers: a scalar, ({n},) or ({n}, {n})")
    if X.ndim == 0:
        X = float(X) * np.eye(n)
    elif X.ndim == 1:
        if X.shape != (n,):
            raise ObserverError(f"Incompatible dimensions of {name}; expected a scalar, ({n},) or ({n}, {n}) but found {X.shape}")
        X = np.diag(X)
    return _as_matrix(name, X, (n, n))


def _positive_diagonal(name: str, x, n: int) -> np.ndarray:
    """A scalar or (n,) of finite values > 0, as (n,) (a diagonal)."""
    x = _floats(name, x, f"numbers > 0: a scalar or ({n},)")
    if x.shape not in ((), (n,)):
        raise ObserverError(f"{name} must be a scalar or ({n},) (a diagonal), got shape {x.shape}")
    x = np.broadcast_to(x, (n,))
    if np.any(~np.isfinite(x)) or np.any(x <= 0):
        raise ObserverError(f"{name} must be > 0, got {x}")
    return x


def _check_symmetric(name: str, X: np.ndarray) -> None:
    if not np.allclose(X, X.T, rtol=1e-10, atol=1e-12 * np.abs(X).max()):  # relative tolerance (units-free)
        raise ObserverError(f"{name} must be symmetric")


def _check_psd(name: str, X: np.ndarray) -> None:
    _check_symmetric(name, X)
    ev = np.linalg.eigvalsh(X)
    if ev.min() < -1e-12 * np.abs(ev).max():  # relative: round-off passes, −1e-14 next to 1e-16 does not
        raise ObserverError(f"{name} must be positive semidefinite; smallest eigenvalue {ev.min():.3g}")


def _check_pd(name: str, X: np.ndarray) -> None:
    _check_symmetric(name, X)
    ev = np.linalg.eigvalsh(X)
    if ev.min() <= 1e-14 * np.abs(ev).max():  # relative: a PD matrix in small units (R = 1e-16) is PD
        raise ObserverError(f"{name} must be positive definite; smallest eigenvalue {ev.min():.3g}")


def observability_rank(A, C) -> int:
    """Rank of the observability matrix ``[C; CA; …; CA^{N−1}]`` (same as ``control.obsv``)."""
    A, C = np.asarray(A, float), np.asarray(C, float)
    N = A.shape[0]
    blocks, Ck = [], C
    for _ in range(N):
        blocks.append(Ck)
        Ck = Ck @ A
    return int(np.linalg.matrix_rank(np.vstack(blocks)))


# ------------------------------------------------------------------------- design
def _check_A_tau(A_tau, n: int) -> np.ndarray:
    A_tau = _diag_or_matrix("A_tau", 0.0 if A_tau is None else A_tau, n)
    if np.any(A_tau != 0.0):
        ev = np.linalg.eigvals(A_tau)
        if np.max(ev.real) >= 0.0:
            raise ObserverError(
                "A_tau must be the zero matrix (random walk, eq. (10)) or Hurwitz (all eigenvalues with "
                f"negative real part, e.g. a negative diagonal); got eigenvalues {np.round(ev, 6).tolist()}"
            )
    return A_tau


def momentum_state_space(n: int, A_tau=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State space of eq. (13) of [1] in ``x = [p; τ_ext]`` (2n states).

    Parameters
    ----------
    n : int
        Number of joints.
    A_tau : None, float, (n,) or (n, n) array_like
        Torque model of eq. (10): ``None``/``0`` the random walk, else a Hurwitz matrix (a
        scalar or a vector means a diagonal).

    Returns
    -------
    A_c : (2n, 2n) ndarray, ``[[0, −I], [0, A_τ]]``
    B_c : (2n, n) ndarray, ``[I; 0]`` (input ``u`` of eq. (12))
    C_c : (n, 2n) ndarray, ``[I, 0]`` (output ``y = p``)

    Raises
    ------
    ObserverError
        If ``A_tau`` has an eigenvalue with real part ≥ 0 and is not the zero matrix.
    """
    n = integer(n, "n", minimum=1, error=ObserverError)
    A_tau = _check_A_tau(A_tau, n)
    I, Z = np.eye(n), np.zeros((n, n))
    A_c = np.block([[Z, -I], [Z, A_tau]])  # eq. (13)
    B_c = np.vstack([I, Z])  # eq. (13)
    C_c = np.hstack([I, Z])  # eq. (13)
    return A_c, B_c, C_c


def process_noise(Q_tau, n: int) -> np.ndarray:
    """``Q_c = diag(0, Q_τ)`` (2n, 2n), eq. (17) of [1]; ``Q_tau`` scalar, (n,) or (n, n)."""
    Q_tau = _diag_or_matrix("Q_tau", Q_tau, n)
    return scipy.linalg.block_diag(np.zeros((n, n)), Q_tau)  # eq. (17)


def observer_gain(A, C, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """Riccati (steady-state Kalman) gain of the state observer, eqs. (15)–(16) of [1].

    Parameters
    ----------
    A : (N, N) array_like
        State matrix ``A_c``.
    C : (m, N) array_like
        Output matrix ``C_c``.
    Q : (N, N) array_like
        Process-noise covariance ``Q_c``, symmetric positive semidefinite.
    R : (m, m) array_like
        Measurement-noise covariance ``R_c``, symmetric positive definite.

    Returns
    -------
    L : (N, m) ndarray
        ``L = P Cᵀ R⁻¹`` (eq. 15); ``A − L C`` is Hurwitz.
    P : (N, N) ndarray
        The stabilizing solution of ``A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0`` (eq. 16).

    Raises
    ------
    ObserverError
        Wrong shapes, ``Q`` not PSD, ``R`` not PD, ``(A, C)`` not observable, or no
        stabilizing solution (e.g. a noise-free mode on the imaginary axis).

    Examples
    --------
    >>> A, B, C = momentum_state_space(1)
    >>> L, P = observer_gain(A, C, process_noise(1e8, 1), [[1.0]])
    >>> np.round(L.ravel(), 3)          # ω = (1e8)^(1/4) = 100 rad/s: [√2 ω, −ω²]
    array([   141.421, -10000.   ])
    """
    A = _as_matrix("A", A)
    N = A.shape[0]
    A = _as_matrix("A", A, (N, N))
    C = _as_matrix("C", C)
    if C.shape[1] != N:
        raise ObserverError(f"Incompatible dimensions of C matrix; expected ({C.shape[0]}, {N}) but found {C.shape}")
    m = C.shape[0]
    Q = _as_matrix("Q", Q, (N, N))
    R = _as_matrix("R", R, (m, m))
    _check_psd("Q", Q)
    _check_pd("R", R)
    rank = observability_rank(A, C)
    if rank < N:
        raise ObserverError(f"the pair (A, C) is not observable: observability matrix rank {rank} < {N}")
    # eq. (16) is the dual of the control ARE: solve_continuous_are(Aᵀ, Cᵀ, Q, R). It is solved for
    # Q/s, R/s with s = max|R| (then P = s P̃, and L is unchanged): the solver loses accuracy when
    # the covariances are tiny numbers in the chosen units (R = 1e-16 gave L off by 3e-4).
    s = np.abs(R).max()
    try:
        P = s * scipy.linalg.solve_continuous_are(A.T, C.T, Q / s, R / s)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ObserverError(f"the Riccati equation (16) has no stabilizing solution: {exc}") from exc
    P = 0.5 * (P + P.T)
    L = P @ C.T @ np.linalg.inv(R)  # eq. (15)
    if np.max(np.linalg.eigvals(A - L @ C).real) >= 0.0:
        raise ObserverError("the Riccati gain does not stabilize A − L C (check that every torque has Q_tau > 0)")
    return L, P


def zoh_discretize(F, G, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization of ``ẋ = F x + G v``: ``x⁺ = Φ x + Γ v``.

    ``Φ = e^{F dt}``, ``Γ = ∫₀^dt e^{F s} ds G``, both from one matrix exponential of the
    augmented matrix ``[[F, G], [0, 0]] dt`` (Van Loan).
    """
    F, G = np.asarray(F, float), np.asarray(G, float)
    dt = _dt(dt)
    N, k = F.shape[0], G.shape[1]
    aug = np.zeros((N + k, N + k))
    aug[:N, :N], aug[:N, N:] = F, G
    E = scipy.linalg.expm(aug * dt)
    return E[:N, :N], E[:N, N:]


def foh_discretize(F, G, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold (piecewise-linear input) discretization of ``ẋ = F x + G v``.

    With ``v`` linear from ``v_k`` to ``v_{k+1}`` over the step:
    ``x⁺ = Φ x + Γ₀ v_k + Γ₁ (v_{k+1} − v_k)``, ``Γ₀`` the ZOH matrix and
    ``Γ₁ = ∫₀^dt e^{F (dt − s)} G (s / dt) ds``, from one exponential of
    ``[[F dt, G dt, 0], [0, 0, I], [0, 0, 0]]``.
    """
    F, G = np.asarray(F, float), np.asarray(G, float)
    dt = _dt(dt)
    N, k = F.shape[0], G.shape[1]
    aug = np.zeros((N + 2 * k, N + 2 * k))
    aug[:N, :N], aug[:N, N : N + k], aug[N : N + k, N + k :] = F * dt, G * dt, np.eye(k)
    E = scipy.linalg.expm(aug)
    return E[:N, :N], E[:N, N : N + k], E[:N, N + k :]


# ----------------------------------------------------------------- measurements
def momentum(model, q, qd) -> np.ndarray:
    """Generalized momentum ``p = M(q) q̇`` (n,), kg m²/s — eq. (5)."""
    return model.M(q) @ np.asarray(qd, float)  # eq. (5)


def momentum_input(model, q, qd, tau) -> np.ndarray:
    """``u = τ + Cᵀ(q, q̇) q̇ − G(q)`` (n,), N m — eq. (12) (from eqs. (8)–(9))."""
    qd = np.asarray(qd, float)
    M, C, G = model.terms(q, qd)
    return np.asarray(tau, float) + C.T @ qd - G  # eq. (12)


#: discretizations of the observer's slowly varying inputs (see the module docstring)
DISCRETIZATIONS = ("foh", "zoh", "euler")

#: implementations of the step: the compiled kernel (default) or :func:`observer_step` as is
BACKENDS = ("numba", "numpy")


# ------------------------------------------------------------- one observer step
def observer_step(x_hat, tau, before, now, Phi, Gamma_tau, Gamma0, Gamma1, H, D, dt: float,
                  discretization: str = "foh") -> tuple[np.ndarray, np.ndarray]:
    """One step of the discretized observer (eq. 14) over ``[t_{k−1}, t_k]`` and its estimate (eq. 18).

    The continuous observer is ``x̂̇ = F x̂ + B u + L y`` with ``y = p = M q̇`` (eq. 5) and
    ``u = τ + Cᵀq̇ − G`` (eq. 12); for the Riccati observer ``F = A_c − L C_c`` (eq. 14), for the
    momentum residual ``F = −K_O``, ``B = I``, ``L = H = K_O``, ``D = −K_O``. Over a
    step the applied torque ``τ`` is held (zero-order hold), and the rest of the input,
    ``w = [v; p]`` with ``v = u − τ = Cᵀq̇ − G``, is known at both ends. The exact solution is::

        x̂_k = Φ x̂_{k−1} + Γτ τ + Γ₀ w_{k−1} + Γ₁ (w_k − w_{k−1})
        τ̂_k = H x̂_k + D p_k

    (:func:`foh_discretize` gives ``Φ, Γ₀, Γ₁``; ``Γτ`` is the first ``n`` columns of ``Γ₀``).
    The observer classes set ``Γ₁ = 0`` for ``"zoh"`` (``w`` held), and for ``"euler"`` the
    columns of ``v`` in ``Γ₁`` (``v`` enters as the step's mean that PyBullet's semi-implicit Euler
    integrator produces, see the module docstring).

    Parameters
    ----------
    x_hat : (N,) array_like
        The observer's state at ``t_{k−1}`` (``[p̂; τ̂_ext]`` for the Riccati observer).
    tau : (n,) array_like
        Joint torque applied over the step, N m.
    before, now : tuple ``(M, C, G, qd)``
        The model's inertia (n, n), Coriolis (n, n) and gravity (n,) terms and the measured joint
        velocity (n,) at ``t_{k−1}`` and at ``t_k``.
    Phi, Gamma_tau, Gamma0, Gamma1 : ndarray
        Discrete matrices, (N, N), (N, n), (N, 2n), (N, 2n).
    H, D : ndarray
        Output matrices of the estimate, (n, N) and (n, n) (``[0, I]`` and ``0`` for eq. (18)).
    dt : float
        Step, s (used by ``"euler"`` only).
    discretization : {"foh", "zoh", "euler"}

    Returns
    -------
    x_hat : (N,) ndarray
        The state at ``t_k``.
    tau_hat : (n,) ndarray
        The estimate of ``τ_ext`` at ``t_k``, N m.
    """
    M0, C0, G0, qd0 = (np.asarray(a, float) for a in before)
    M1, C1, G1, qd1 = (np.asarray(a, float) for a in now)
    p0 = M0 @ qd0                                  # eq. (5): p = M q̇, the measured output y
    p1 = M1 @ qd1                                  # eq. (5)
    if discretization == "euler":
        # the step's mean of u − τ as the semi-implicit Euler integrator makes it:
        # p_k − p_{k−1} = dt (τ − C q̇ − G − τ_ext) + ΔM q̇_k, and ΔM q̇_k / dt − C q̇ → Ṁ q̇ − C q̇ = Cᵀ q̇ (eq. 8)
        v0 = (M1 - M0) @ qd1 / dt - (C0 @ qd0 + G0)    # eq. (12) without τ, held over the step
        dv = np.zeros_like(v0)                         # (its columns of Γ₁ are zero)
    else:
        v0 = C0.T @ qd0 - G0                       # eq. (12) without τ: v = u − τ = Cᵀq̇ − G
        v1 = C1.T @ qd1 - G1                       # eq. (12)
        dv = v1 - v0                               # ("zoh": Γ₁ = 0, the input is held)
    w0 = np.concatenate([v0, p0])                  # the slowly varying inputs [v; y] at t_{k−1}
    dw = np.concatenate([dv, p1 - p0])             # their change over the step
    x_next = (Phi @ np.asarray(x_hat, float) + Gamma_tau @ np.asarray(tau, float)
              + Gamma0 @ w0 + Gamma1 @ dw)         # eq. (14), integrated exactly over the step
    tau_hat = H @ x_next + D @ p1                  # eq. (18): τ̂_ext = [0 I] x̂ (Riccati)
    return x_next, tau_hat


def _measured_finite(sample, euler: bool) -> bool:
    """Are the quantities the step takes from a sample ``(M, C, G, qd)`` finite: ``M``,
    ``v`` (``C q̇ + G`` for "euler", else ``Cᵀq̇ − G``) and ``p = M q̇``? (the compiled step's test)"""
    M, C, G, qd = sample
    v = C @ qd + G if euler else C.T @ qd - G
    return bool(np.isfinite(M).all() and np.isfinite(v).all() and np.isfinite(M @ qd).all())


class _LinearMomentumObserver:
    """Common part: a linear observer ``x̂̇ = F x̂ + B u + L y``, ``τ̂ = H x̂ + D y``,
    discretized exactly at ``dt`` (``discretization`` in :data:`DISCRETIZATIONS`), stepped by
    :func:`observer_step` (``backend="numpy"``) or its compiled form (``"numba"``)."""

    def __init__(self, model, dt: float, F, B, L, H, D, discretization: str = "foh", backend: str = "numba"):
        dt = _dt(dt)
        if discretization not in DISCRETIZATIONS:
            raise ObserverError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
        if backend not in BACKENDS:
            raise ObserverError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.model, self.dt, self.discretization, self.backend = model, dt, discretization, backend
        self.n = n = _model_size(model)
        self.F, self.B, self.L, self.H, self.D = F, B, L, H, D
        # stacked slowly varying input w = [u − τ; y = p] enters through [B, L]
        self.Phi, self.Gamma0, Gamma1 = foh_discretize(F, np.hstack([B, L]), self.dt)
        self.Gamma1 = Gamma1.copy()
        if discretization == "zoh":
            self.Gamma1[:] = 0.0
        elif discretization == "euler":
            self.Gamma1[:, :n] = 0.0  # the step's mean u enters held; p still linear (FOH)
        self.Gamma_tau = self.Gamma0[:, :n]  # τ held over the step: ZOH
        # the step of eq. (14) as one product: x̂⁺ = [Φ Γτ Γ₀ Γ₁] [x̂; τ; w_{k−1}; w_k − w_{k−1}]
        self._step_matrix = np.hstack([self.Phi, self.Gamma_tau, self.Gamma0, self.Gamma1])
        self._zeros = np.zeros(n)
        self.x_hat = np.zeros(F.shape[0])
        self._prev = None

    def _initial_state(self, p0: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _model_terms(self, q, qd) -> None:
        """``_mcg = [M, C (row-major), G]`` at ``(q, q̇)`` from the model."""
        kernel = getattr(self.model, "kernel", None)   # a compiled model fills _mcg without Python
        if kernel is not None:
            kernel.terms_into(q, qd, self._mcg)
        else:
            M, C, G = self.model.terms(q, qd)
            n2 = self.n * self.n
            self._mcg[:n2], self._mcg[n2:2 * n2], self._mcg[2 * n2:] = M.ravel(), C.ravel(), G

    def _sample(self, q, qd) -> tuple:
        """``(M, C, G, q̇)`` at ``(q, q̇)`` from the model, as new float arrays (the numpy step's input).
        A compiled model's kernel is called as the compiled step calls it (its ``terms`` would test
        ``q̇`` again, with a sum that overflows on finite values near 1e308)."""
        kernel = getattr(self.model, "kernel", None)
        if kernel is not None:
            M, C, G = kernel.terms(np.ascontiguousarray(q), np.ascontiguousarray(qd))
        else:
            M, C, G = self.model.terms(q, qd)
        return np.array(M, float), np.array(C, float), np.array(G, float), np.array(qd, float)

    def reset(self, q, qd) -> np.ndarray:
        """Start at the measured momentum with zero torque estimate; returns ``τ̂ = 0``."""
        n = self.n
        q, qd = vector(q, n, "q", error=ObserverError), vector(qd, n, "qd", error=ObserverError)
        self._euler = self.discretization == "euler"
        if self.backend == "numpy":
            self._before = self._sample(q, qd)
            M0, _, _, qd0 = self._before
            self._hat = np.zeros(n)
            self.x_hat = self._initial_state(M0 @ qd0)         # eq. (5)
            self._prev = True
            return np.zeros(n)
        self._shape, self._kernel = (n,), getattr(self.model, "kernel", None)
        self._rigid = None   # a FastRigidBodyModel's numbers: its terms and the step in one compiled call
        if type(self._kernel).__name__ == "_Kernel":
            from admit_course.estimation._fast_observer_rigid import _observer_step_rigid
            from admit_course.robot._fast_rigid_body import _Kernel

            if type(self._kernel) is _Kernel and self._kernel.n == n:
                self._rigid, self._rigid_step = self._kernel.P, _observer_step_rigid
        # one float buffer for the compiled step (fewer arguments, cheaper calls), see _fast_observer
        self._fw, self._iw, self._mcg, self._m, self._hat = _fast.pack(
            self._step_matrix, self.H, self.D, self.dt, self._euler)
        self._model_terms(q, qd)
        _fast._measure_into(self._mcg, qd, self._euler, self._m[0])
        self.x_hat = self._initial_state(self._m[0, n * n + 2 * n:].copy())
        self._prev = True
        return np.zeros(n)

    def update(self, q, qd, tau) -> np.ndarray:
        """Advance one step ``dt``.

        Parameters
        ----------
        q, qd : (n,) array_like
            Joint angles (rad) and velocities (rad/s) measured now, at ``t_k``.
        tau : (n,) array_like
            Joint torque (N m) applied over the last step ``[t_{k−1}, t_k)``.

        Returns
        -------
        tau_hat : (n,) ndarray
            Estimate of ``τ_ext`` at ``t_k`` (N m, sign of eq. (4)).
        """
        if self._prev is None:
            raise ObserverError("call reset(q, qd) before update()")
        if self.backend == "numpy":
            return self._update_numpy(q, qd, tau)
        sh = self._shape
        if not (type(q) is type(qd) is type(tau) is np.ndarray and q.shape == qd.shape == tau.shape == sh):
            q, qd, tau = self._checked(q, qd, tau)
        x = self.x_hat
        if x.dtype != _F64 or not x.flags.c_contiguous:
            x = np.ascontiguousarray(x, dtype=float)
        kernel = self._kernel
        if self._rigid is not None:           # the model's terms and the step, one compiled call
            x_new = self._rigid_step(self._fw, self._iw, x, tau, q, qd, self._rigid)
        else:
            if kernel is not None:            # a compiled model fills _mcg without Python
                kernel.terms_into(q, qd, self._mcg)
            else:
                if not math.isfinite(sum(q.tolist()) + sum(qd.tolist())):
                    self._checked(q, qd, tau)     # raises, naming the culprit
                self._model_terms(q, qd)
            x_new = _fast._observer_step_packed(self._fw, self._iw, x, tau, qd)
        if x_new is None:                     # the step found a non-finite input: name it
            self._checked(q, qd, tau)
            raise self._not_finite(q, qd)
        self.x_hat = self._x_of_hat = x_new
        return self._hat.copy()

    def _update_numpy(self, q, qd, tau) -> np.ndarray:
        """:meth:`update` with :func:`observer_step`: same checks, same messages, same state."""
        q, qd, tau = self._checked(q, qd, tau)
        now = self._sample(q, qd)
        with np.errstate(over="ignore", invalid="ignore"):   # a non-finite quantity is reported below
            if not _measured_finite(now, self._euler):
                raise self._not_finite(q, qd)
            x_new, tau_hat = observer_step(self.x_hat, tau, self._before, now, self.Phi, self.Gamma_tau,
                                           self.Gamma0, self.Gamma1, self.H, self.D, self.dt, self.discretization)
        self._before, self._hat = now, tau_hat
        self.x_hat = self._x_of_hat = x_new
        return tau_hat.copy()

    def _checked(self, q, qd, tau):
        """``q, q̇, τ`` as finite float (n,) vectors, or the shared checker's error naming the first bad one."""
        n = self.n
        return (vector(q, n, "q", error=ObserverError), vector(qd, n, "qd", error=ObserverError),
                vector(tau, n, "tau", error=ObserverError))

    @staticmethod
    def _not_finite(q, qd) -> ObserverError:
        return ObserverError(f"the momentum quantities (M, C q̇, G, p = M q̇) are not finite at q = {q}, qd = {qd}")

    def _p_now(self) -> np.ndarray:
        """The measured momentum ``p = M q̇`` at the last sample (eq. 5)."""
        if self.backend == "numpy":
            M, _, _, qd = self._before
            return M @ qd
        return self._m[self._iw[4], self.n * self.n + 2 * self.n:]

    def _estimate(self) -> np.ndarray:
        return self.H @ self.x_hat + self.D @ self._p_now()  # eq. (18): H = [0, I], D = 0 (Riccati)

    def tau_hat(self) -> np.ndarray:
        """Current torque estimate (n,), N m (eq. (18) for the Riccati observer); zero before
        :meth:`reset` (a documented safe value, e.g. for a controller that reads it first).
        The estimate of the last :meth:`update` is kept, so reading it again costs nothing."""
        if self._prev is None:
            return np.zeros(self.n)
        if getattr(self, "_x_of_hat", None) is not self.x_hat:  # the state was set from outside
            return self._estimate()
        return self._hat.copy()


class MomentumObserver(_LinearMomentumObserver):
    """Generalized-momentum state observer with the Riccati gain, eqs. (13)–(18) of [1].

    Parameters
    ----------
    model : RigidBodyModel
        Nominal model (``M``, ``C``, ``G``; e.g. ``Baxter.model``).
    dt : float
        Control period, s.
    Q_tau : float, (n,) or (n, n) array_like
        Covariance of the torque-model noise ``w_τ`` (eq. 10), (N m)²/s; positive definite.
    R : float, (n,) or (n, n) array_like
        Covariance ``R_c`` of the momentum measurement noise ``v`` (eq. 13); positive definite.
    A_tau : None, float, (n,) or (n, n) array_like
        Torque model of eq. (10): ``None``/0 (random walk, unbiased for constant torques) or
        Hurwitz (a negative diagonal; biases the estimate of a constant torque by the factor
        ``1 / (1 + a L₁/L₂)``, see notebook 03).
    discretization : {"foh", "zoh", "euler"}
        How the slowly varying inputs enter over a step (see the module docstring).
    backend : {"numba", "numpy"}
        The compiled step (default) or :func:`observer_step` as is: same estimates, same errors.

    Attributes
    ----------
    A_c, B_c, C_c : state space of eq. (13)
    Q_c : eq. (17)
    L, P : gain and Riccati solution (eqs. 15–16)
    x_hat : (2n,) ndarray, ``[p̂; τ̂_ext]``

    Examples
    --------
    >>> obs = MomentumObserver.from_bandwidth(model, 1e-3, omega=150.0)   # doctest: +SKIP
    """

    def __init__(self, model, dt: float, Q_tau, R, A_tau=None, discretization: str = "foh", backend: str = "numba"):
        n = _model_size(model)
        _dt(dt)   # before the design: a bad step is named first
        self.A_c, self.B_c, self.C_c = momentum_state_space(n, A_tau)
        self.A_tau = self.A_c[n:, n:].copy()
        Q_tau = _diag_or_matrix("Q_tau", Q_tau, n)
        _check_pd("Q_tau", Q_tau)
        self.Q_c = process_noise(Q_tau, n)
        self.R_c = _diag_or_matrix("R", R, n)
        self.L, self.P = observer_gain(self.A_c, self.C_c, self.Q_c, self.R_c)
        F = self.A_c - self.L @ self.C_c  # eq. (14): x̂̇ = (A − LC) x̂ + B u + L y
        H = np.hstack([np.zeros((n, n)), np.eye(n)])  # eq. (18)
        super().__init__(model, dt, F, self.B_c, self.L, H, np.zeros((n, n)), discretization, backend)

    @classmethod
    def from_bandwidth(cls, model, dt: float, omega, R=1.0, A_tau=None, discretization: str = "foh",
                       backend: str = "numba") -> "MomentumObserver":
        """Observer with per-joint natural frequency ``omega`` (rad/s) for ``A_τ = 0``:
        ``Q_τ = ω⁴ R`` (closed-form ARE, notebook 03: ``ω = (Q_τ/R)^{1/4}``); ``omega`` and ``R``
        are scalars or (n,) (diagonal)."""
        n = _model_size(model)
        omega, R = _positive_diagonal("omega", omega, n), _positive_diagonal("R", R, n)
        return cls(model, dt, Q_tau=omega**4 * R, R=R, A_tau=A_tau, discretization=discretization, backend=backend)

    def _initial_state(self, p0):
        return np.concatenate([p0, np.zeros(self.n)])

    @property
    def poles(self) -> np.ndarray:
        """Continuous poles of the observer error dynamics ``A − L C`` (rad/s)."""
        return np.linalg.eigvals(self.F)


class MomentumResidualObserver(_LinearMomentumObserver):
    """Classic first-order momentum residual ([2]): ``ṙ = K_O (τ_ext − r)``, the baseline.

    ``r = K_O (p̂ − p)`` with ``p̂̇ = u + K_O (p − p̂)``, which is the usual
    ``r = K_O (∫(u − r) dt − p + p(0))`` in the sign of eq. (4) (``r → τ_ext``).

    Parameters
    ----------
    model : RigidBodyModel
    dt : float, s
    K_O : float, (n,) or (n, n) array_like
        Residual gain, 1/s (positive definite): the bandwidth of the first-order filter.
    discretization : {"foh", "zoh", "euler"}
        How the slowly varying inputs enter over a step (see the module docstring).
    backend : {"numba", "numpy"}
        The compiled step (default) or :func:`observer_step` as is: same estimates, same errors.
    """

    def __init__(self, model, dt: float, K_O, discretization: str = "foh", backend: str = "numba"):
        n = _model_size(model)
        _dt(dt)
        K = _diag_or_matrix("K_O", K_O, n)
        _check_pd("K_O", K)
        self.K_O = K
        super().__init__(model, dt, F=-K, B=np.eye(n), L=K, H=K, D=-K, discretization=discretization, backend=backend)

    def _initial_state(self, p0):
        return p0.copy()


def estimate_offline(observer, q, qd, tau_applied, *, t=None) -> np.ndarray:
    """Run an observer over logged samples: ``q``, ``qd`` (N, n) at ``t_k`` and
    ``tau_applied`` (N, n), row ``k`` applied over ``[t_k, t_{k+1})``. Returns ``τ̂`` (N, n);
    row 0 is the reset (0), row k uses ``tau_applied[k − 1]``, as in the runner.

    The observer must be built for the samples' period (one discretized for another step reads a
    torque where there is none). Give the sample times ``t`` (N,) to have that checked: their
    step must be the observer's ``dt`` (``ObserverError`` otherwise). At least one sample
    (``N >= 1``) is needed.
    """
    for method in ("reset", "update"):
        if not callable(getattr(observer, method, None)):
            raise TypeError(f"observer must be an observer (reset, update), got {type(observer).__name__} "
                            f"without {method}()")
    q, qd, tau = (_floats(name, a, "an (N, n) array of numbers")
                  for name, a in (("q", q), ("qd", qd), ("tau_applied", tau_applied)))
    if not (q.shape == qd.shape == tau.shape) or q.ndim != 2:
        raise ObserverError(f"q, qd, tau_applied must have the same (N, n) shape, got {q.shape}, {qd.shape}, {tau.shape}")
    if q.shape[0] == 0:
        raise ObserverError("q, qd, tau_applied hold no sample (N = 0): estimate_offline needs at least one")
    if t is not None:
        t = _floats("t", t, "sample times (s), an (N,) array of numbers")
        if t.shape != (q.shape[0],):
            raise ObserverError(f"t must have shape ({q.shape[0]},) like the samples, got {t.shape}")
        steps = np.diff(t)
        if steps.size and not np.allclose(steps, observer.dt, rtol=1e-9, atol=0.0):
            k = int(np.argmax(np.abs(steps - observer.dt)))
            raise ObserverError(f"the observer was built for dt = {observer.dt} s but the samples are "
                                f"t[{k + 1}] - t[{k}] = {steps[k]:.6g} s apart: build it for the samples' period")
    out = np.zeros_like(q)
    out[0] = observer.reset(q[0], qd[0])
    for k in range(1, q.shape[0]):
        out[k] = observer.update(q[k], qd[k], tau[k - 1])
    return out
