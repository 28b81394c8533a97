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
from numba import njit

__all__ = [
    "ObserverError",
    "momentum_state_space",
    "process_noise",
    "observer_gain",
    "zoh_discretize",
    "foh_discretize",
    "momentum",
    "momentum_input",
    "MomentumObserver",
    "MomentumResidualObserver",
    "estimate_offline",
    "observability_rank",
    "DISCRETIZATIONS",
]


class ObserverError(ValueError):
    """Bad observer design input (shapes, definiteness, observability, A_τ stability)."""


# --------------------------------------------------------------------------- checks
def _as_matrix(name: str, X, shape: tuple[int, int] | None = None) -> np.ndarray:
    """2-D float array with an optional shape check, message naming the argument."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.ndim != 2:
        raise ObserverError(f"{name} must be a 2-D matrix, got an array of shape {X.shape}")
    if shape is not None and X.shape != shape:
        raise ObserverError(f"Incompatible dimensions of {name} matrix; expected {shape} but found {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ObserverError(f"{name} contains non-finite values")
    return X


def _diag_or_matrix(name: str, X, n: int) -> np.ndarray:
    """Scalar -> s I, (n,) -> diag, (n, n) -> itself."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 0:
        X = float(X) * np.eye(n)
    elif X.ndim == 1:
        if X.shape != (n,):
            raise ObserverError(f"Incompatible dimensions of {name}; expected a scalar, ({n},) or ({n}, {n}) but found {X.shape}")
        X = np.diag(X)
    return _as_matrix(name, X, (n, n))


def _positive_diagonal(name: str, x, n: int) -> np.ndarray:
    """A scalar or (n,) of finite values > 0, as (n,) (a diagonal)."""
    x = np.asarray(x, dtype=float)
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
    if int(n) != n or n < 1:
        raise ObserverError(f"n must be a positive integer, got {n!r}")
    n = int(n)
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
    if not (np.isfinite(dt) and dt > 0):
        raise ObserverError(f"dt must be > 0, got {dt}")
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
    if not (np.isfinite(dt) and dt > 0):
        raise ObserverError(f"dt must be > 0, got {dt}")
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


class _LinearMomentumObserver:
    """Common part: a linear observer ``x̂̇ = F x̂ + B u + L y``, ``τ̂ = H x̂ + D y``,
    discretized exactly at ``dt`` (``discretization`` in :data:`DISCRETIZATIONS`)."""

    def __init__(self, model, dt: float, F, B, L, H, D, discretization: str = "foh"):
        if not (np.isfinite(dt) and dt > 0):
            raise ObserverError(f"dt must be > 0, got {dt}")
        if discretization not in DISCRETIZATIONS:
            raise ObserverError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
        self.model, self.dt, self.discretization = model, float(dt), discretization
        self.n = n = model.n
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

    def _check(self, x, name):
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ObserverError(f"{name} must have shape ({self.n},), got {x.shape}")
        if not all(map(math.isfinite, x.tolist())):
            raise ObserverError(f"{name} contains non-finite values: {x}")
        return x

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

    def reset(self, q, qd) -> np.ndarray:
        """Start at the measured momentum with zero torque estimate; returns ``τ̂ = 0``."""
        q, qd = self._check(q, "q"), self._check(qd, "qd")
        n = self.n
        self._euler = self.discretization == "euler"
        self._shape, self._kernel = (n,), getattr(self.model, "kernel", None)
        nx, nw = self._step_matrix.shape
        mm = n * n + 3 * n
        # one float buffer for the compiled step (fewer arguments, cheaper calls):
        # [Φ Γτ Γ₀ Γ₁] | H | D | [M, C, G] | the measured quantities at t_{k−1} and t_k | z | τ̂ | dt
        sizes = [nx * nw, n * nx, n * n, 2 * n * n + n, 2 * mm, nw, n, 1]
        off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._fw = fw = np.zeros(int(off[-1]))
        fw[off[0]:off[1]] = self._step_matrix.ravel()
        fw[off[1]:off[2]] = np.asarray(self.H, float).ravel()
        fw[off[2]:off[3]] = np.asarray(self.D, float).ravel()
        fw[off[7]] = self.dt
        self._mcg = fw[off[3]:off[4]]
        self._m = fw[off[4]:off[5]].reshape(2, mm)   # row iw[4] holds t_{k−1}, the other t_k
        self._hat = fw[off[6]:off[7]]
        self._iw = np.array([n, nx, nw, int(self._euler), 0, *off], dtype=np.int64)
        self._model_terms(q, qd)
        _measure_into(self._mcg, qd, self._euler, self._m[0])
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
        sh = self._shape
        if not (type(q) is type(qd) is type(tau) is np.ndarray and q.shape == qd.shape == tau.shape == sh):
            q, qd, tau = self._shaped(q, "q"), self._shaped(qd, "qd"), self._shaped(tau, "tau")
        kernel = self._kernel
        if kernel is not None:                # a compiled model fills _mcg without Python
            kernel.terms_into(q, qd, self._mcg)
        else:
            if not math.isfinite(sum(q.tolist()) + sum(qd.tolist())):
                self._check(q, "q"), self._check(qd, "qd")   # raises, naming the culprit
            self._model_terms(q, qd)
        x = self.x_hat
        if x.dtype != np.float64 or not x.flags.c_contiguous:
            x = np.ascontiguousarray(x, dtype=float)
        x_new = _observer_step_packed(self._fw, self._iw, x, tau, qd)
        if x_new is None:                     # the step found a non-finite input: name it
            for v, name in ((q, "q"), (qd, "qd"), (tau, "tau")):
                self._check(v, name)
            raise ObserverError(f"the momentum quantities (M, C q̇, G, p = M q̇) are not finite at q = {q}, qd = {qd}")
        self.x_hat = self._x_of_hat = x_new
        return self._hat.copy()

    def _shaped(self, x, name):
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ObserverError(f"{name} must have shape ({self.n},), got {x.shape}")
        return x

    def _estimate(self) -> np.ndarray:
        p = self._m[self._iw[4], self.n * self.n + 2 * self.n:]
        return self.H @ self.x_hat + self.D @ p  # eq. (18): H = [0, I], D = 0 (Riccati)

    def tau_hat(self) -> np.ndarray:
        """Current torque estimate (n,), N m (eq. (18) for the Riccati observer); zero before
        :meth:`reset` (a documented safe value, e.g. for a controller that reads it first).
        The estimate of the last :meth:`update` is kept, so reading it again costs nothing."""
        if self._prev is None:
            return np.zeros(self.n)
        if getattr(self, "_x_of_hat", None) is not self.x_hat:  # the state was set from outside
            return self._estimate()
        return self._hat.copy()


@njit(cache=True)
def _measure_into(mcg, qd, euler, m):  # pragma: no cover (compiled)
    """The observer's quantities at one sample from ``mcg = [M, C (row-major), G]``:
    ``m = [M (n²), q̇, C q̇ + G ("euler") or Cᵀq̇ − G, p = M q̇ (eq. 5)]``."""
    n = qd.shape[0]
    n2 = n * n
    for i in range(n2):
        m[i] = mcg[i]
    for i in range(n):
        m[n2 + i] = qd[i]
        acc, p = 0.0, 0.0
        for j in range(n):
            acc += mcg[n2 + i * n + j] * qd[j] if euler else mcg[n2 + j * n + i] * qd[j]
            p += mcg[i * n + j] * qd[j]
        # eq. (12) without τ: Cᵀ q̇ − G (continuous forms; "euler" needs C q̇ + G)
        m[n2 + n + i] = acc + mcg[2 * n2 + i] if euler else acc - mcg[2 * n2 + i]
        m[n2 + 2 * n + i] = p                                     # eq. (5)


@njit(cache=True)
def _observer_step_packed(fw, iw, x, tau, qd):  # pragma: no cover (compiled)
    """:func:`_observer_step` on views of the observer's buffer ``fw`` described by ``iw`` =
    [n, nx, nw, euler, k0, offsets (9)]; on success flips ``k0`` (the row of t_{k−1})."""
    n, nx, nw, euler, k0 = iw[0], iw[1], iw[2], iw[3] != 0, iw[4]
    o = iw[5:14]
    m = fw[o[4]:o[5]].reshape((2, n * n + 3 * n))
    xn = _observer_step(fw[o[0]:o[1]].reshape((nx, nw)), fw[o[1]:o[2]].reshape((n, nx)), fw[o[2]:o[3]].reshape((n, n)),
                        x, tau, fw[o[3]:o[4]], qd, m[k0], m[1 - k0], euler, fw[o[7]], fw[o[5]:o[6]], fw[o[6]:o[7]])
    if xn is not None:
        iw[4] = 1 - k0
    return xn


@njit(cache=True)
def _observer_step(S, H, D, x, tau, mcg, qd, m0, m1, euler, dt, z, hat):  # pragma: no cover (compiled)
    """eq. (14) over ``[t_{k−1}, t_k]``: ``x̂⁺ = [Φ Γτ Γ₀ Γ₁] [x̂; τ; w_{k−1}; p_{k−1}; Δw; Δp]``,
    with ``m1`` measured first from ``mcg`` and ``q̇`` (:func:`_measure_into`); writes
    ``τ̂ = H x̂⁺ + D p_k`` (eq. 18) into ``hat`` and returns ``x̂⁺`` (``None``, with nothing
    changed but ``m1``, if an input or a measured quantity is not finite)."""
    n = tau.shape[0]
    n2, nx = n * n, x.shape[0]
    _measure_into(mcg, qd, euler, m1)
    s = 0.0
    for i in range(n):
        s += tau[i]
    for i in range(m1.shape[0]):
        s += abs(m1[i])
    if not math.isfinite(s):
        return None
    for i in range(nx):
        z[i] = x[i]
    for i in range(n):
        z[nx + i] = tau[i]
        p0, p1 = m0[n2 + 2 * n + i], m1[n2 + 2 * n + i]
        if euler:
            # mean of u − τ over the step consistent with p⁺ − p = dt (τ − C q̇ − G − τ_ext) + ΔM q̇⁺
            # (semi-implicit Euler, PyBullet's integrator); ΔM q̇⁺/dt − C q̇ → Ṁq̇ − Cq̇ = Cᵀq̇ (eq. 8)
            u0 = 0.0
            for j in range(n):
                u0 += (m1[i * n + j] - m0[i * n + j]) * m1[n2 + j]
            z[nx + n + i] = u0 / dt - m0[n2 + n + i]
            z[nx + 3 * n + i] = 0.0
        else:
            z[nx + n + i] = m0[n2 + n + i]
            z[nx + 3 * n + i] = m1[n2 + n + i] - m0[n2 + n + i]
        z[nx + 2 * n + i] = p0
        z[nx + 4 * n + i] = p1 - p0
    xn = np.empty(nx)
    for i in range(nx):                     # (loops, not BLAS: a tiny product, and no BLAS threads)
        acc = 0.0
        for j in range(z.shape[0]):
            acc += S[i, j] * z[j]
        xn[i] = acc
    for i in range(n):
        acc = 0.0
        for j in range(nx):
            acc += H[i, j] * xn[j]
        for j in range(n):
            acc += D[i, j] * m1[n2 + 2 * n + j]
        hat[i] = acc
    return xn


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

    def __init__(self, model, dt: float, Q_tau, R, A_tau=None, discretization: str = "foh"):
        n = model.n
        self.A_c, self.B_c, self.C_c = momentum_state_space(n, A_tau)
        self.A_tau = self.A_c[n:, n:].copy()
        Q_tau = _diag_or_matrix("Q_tau", Q_tau, n)
        _check_pd("Q_tau", Q_tau)
        self.Q_c = process_noise(Q_tau, n)
        self.R_c = _diag_or_matrix("R", R, n)
        self.L, self.P = observer_gain(self.A_c, self.C_c, self.Q_c, self.R_c)
        F = self.A_c - self.L @ self.C_c  # eq. (14): x̂̇ = (A − LC) x̂ + B u + L y
        H = np.hstack([np.zeros((n, n)), np.eye(n)])  # eq. (18)
        super().__init__(model, dt, F, self.B_c, self.L, H, np.zeros((n, n)), discretization)

    @classmethod
    def from_bandwidth(cls, model, dt: float, omega, R=1.0, A_tau=None, discretization: str = "foh") -> "MomentumObserver":
        """Observer with per-joint natural frequency ``omega`` (rad/s) for ``A_τ = 0``:
        ``Q_τ = ω⁴ R`` (closed-form ARE, notebook 03: ``ω = (Q_τ/R)^{1/4}``); ``omega`` and ``R``
        are scalars or (n,) (diagonal)."""
        omega, R = _positive_diagonal("omega", omega, model.n), _positive_diagonal("R", R, model.n)
        return cls(model, dt, Q_tau=omega**4 * R, R=R, A_tau=A_tau, discretization=discretization)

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
    """

    def __init__(self, model, dt: float, K_O, discretization: str = "foh"):
        n = model.n
        K = _diag_or_matrix("K_O", K_O, n)
        _check_pd("K_O", K)
        self.K_O = K
        super().__init__(model, dt, F=-K, B=np.eye(n), L=K, H=K, D=-K, discretization=discretization)

    def _initial_state(self, p0):
        return p0.copy()


def estimate_offline(observer, q, qd, tau_applied) -> np.ndarray:
    """Run an observer over logged samples: ``q``, ``qd`` (N, n) at ``t_k`` and
    ``tau_applied`` (N, n), row ``k`` applied over ``[t_k, t_{k+1})``. Returns ``τ̂`` (N, n);
    row 0 is the reset (0), row k uses ``tau_applied[k − 1]``, as in the runner."""
    q, qd, tau = (np.asarray(a, float) for a in (q, qd, tau_applied))
    if not (q.shape == qd.shape == tau.shape) or q.ndim != 2:
        raise ObserverError(f"q, qd, tau_applied must have the same (N, n) shape, got {q.shape}, {qd.shape}, {tau.shape}")
    out = np.zeros_like(q)
    out[0] = observer.reset(q[0], qd[0])
    for k in range(1, q.shape[0]):
        out[k] = observer.update(q[k], qd[k], tau[k - 1])
    return out
