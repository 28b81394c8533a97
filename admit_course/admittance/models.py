"""Admittance models: the estimated external torque bends the desired trajectory, [1] §II-D.

Eq. (19) of [1] maps the estimate ``τ̂_ext`` and the desired trajectory ``q_d`` (from the
operator) to the modified trajectory ``q_r`` the controller tracks. Two models, both following
the runner's protocol (``reset(q_d)``, ``step(q_d, qd_d, qdd_d, tau_hat) -> (q_r, qd_r, qdd_r)``),
with ``e = q_r − q_d``:

* :class:`StaticAdmittance` — the paper's spring ``K_d e = τ_h`` (§II-D, after eq. (19)).
* :class:`MassDamperSpringAdmittance` — ``M_d ë + D_d ė + K_d e = τ_h``.

Sign (erratum E4.1, ``notebooks/errata/observer.md``): ``τ_ext`` enters eq. (4) on the
*left*, ``M q̈ + C q̇ + G + τ_ext = τ``, so the torque the environment applies to the robot is
``τ_h = −τ_ext`` (a force ``F`` at a point with Jacobian ``J`` gives ``τ_ext = −Jᵀ F``). A
compliant robot yields *along* the applied torque, so the models use ``τ_h = −τ̂_ext``:
``K_d (q_r − q_d) = −τ̂_ext``. The printed ``K_d (q_r − q_d) = +τ̂_ext`` moves the arm
against the push (notebook 04 proves it from the spring's energy). ``paper_sign=True``
reproduces the printed form for comparison.

References
----------
.. [1] C. Yang et al., "Force Sensorless Admittance Control for Teleoperation of Uncertain
   Robot Manipulator Using Neural Networks", IEEE Trans. SMC: Systems.
"""
from __future__ import annotations


import numpy as np

from admit_course.admittance import _fast_admittance as _fast
from admit_course.checks import FLOAT64, finite_vectors, integer, number, numbers, vector
from admit_course.estimation.observer import zoh_discretize

__all__ = [
    "AdmittanceError",
    "admittance_state_space",
    "check_admittance",
    "StaticAdmittance",
    "MassDamperSpringAdmittance",
]


#: the admittance's steps: compiled, or the readable numpy form
BACKENDS = ("numba", "numpy")
_ND, _F64 = np.ndarray, FLOAT64


class AdmittanceError(ValueError):
    """Bad admittance parameters (K_d not positive definite, an unstable model, shapes)."""


def _n(n) -> int | None:
    """The number of joints ``n`` (``None``: from the parameters), an int >= 1."""
    return None if n is None else integer(n, "n (the number of joints)", minimum=1, error=AdmittanceError)


def _dt(dt) -> float:
    return number(dt, "dt", minimum=0.0, exclusive=True, error=AdmittanceError)


def _param(name: str, X, n: int | None) -> np.ndarray:
    """Scalar -> s I, (n,) -> diag, (n, n) -> itself (symmetric). A string, ``None`` or a bool
    is refused, never converted."""
    n = _n(n)
    a = numbers(X, name, "numbers (a scalar, (n,) or (n, n))", error=AdmittanceError)
    if a.size == 0:
        raise AdmittanceError(f"{name} must have one value per joint at least, got an empty array of shape {a.shape}")
    X = a.astype(float)
    if X.ndim == 0:
        if n is None:
            raise AdmittanceError(f"{name} is a scalar: give n (the number of joints)")
        X = float(X) * np.eye(n)
    elif X.ndim == 1:
        X = np.diag(X)
    if X.ndim != 2 or X.shape[0] != X.shape[1] or (n is not None and X.shape[0] != n):
        exp = f"({n}, {n})" if n is not None else "square"
        raise AdmittanceError(f"Incompatible dimensions of {name}; expected a scalar, (n,) or {exp} but found {X.shape}")
    if not np.all(np.isfinite(X)):
        raise AdmittanceError(f"{name} contains non-finite values")
    if not np.allclose(X, X.T):
        raise AdmittanceError(f"{name} must be symmetric")
    return X


def _pd(name: str, X: np.ndarray) -> None:
    ev = np.linalg.eigvalsh(X)
    if ev.min() <= 0.0:
        raise AdmittanceError(f"{name} must be positive definite (> 0); smallest eigenvalue {ev.min():.3g}")


def admittance_state_space(M_d, D_d, K_d, n: int | None = None):
    """``ẋ = A x + B τ_h`` for ``x = [e; ė]`` of ``M_d ë + D_d ė + K_d e = τ_h``.

    Returns
    -------
    A : (2n, 2n) ndarray, ``[[0, I], [−M_d⁻¹ K_d, −M_d⁻¹ D_d]]``
    B : (2n, n) ndarray, ``[0; M_d⁻¹]``
    """
    K = _param("K_d", K_d, n)
    n = K.shape[0]
    M, D = _param("M_d", M_d, n), _param("D_d", D_d, n)
    if np.linalg.matrix_rank(M) < n:
        raise AdmittanceError("M_d must be invertible")
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ D]])
    B = np.vstack([np.zeros((n, n)), Mi])
    return A, B


def check_admittance(M_d, D_d, K_d, n: int | None = None) -> np.ndarray:
    """Check the conditions of a stable, passive mass–damper–spring admittance.

    ``K_d`` and ``M_d`` must be symmetric positive definite and the state matrix Hurwitz.
    For symmetric PD ``M_d``, ``K_d`` a positive definite ``D_d`` is sufficient (the energy
    ``½ėᵀM_dė + ½eᵀK_de`` then decays), not necessary: with coupling a slightly indefinite
    ``D_d`` can still be stable, so the eigenvalues decide. Returns them (rad/s).

    Raises
    ------
    AdmittanceError
        ``K_d`` ≤ 0, ``M_d`` ≤ 0, or an eigenvalue with real part ≥ 0 (unstable).
    """
    K = _param("K_d", K_d, n)
    n = K.shape[0]
    _pd("K_d", K)
    M = _param("M_d", M_d, n)
    _pd("M_d", M)
    A, _ = admittance_state_space(M, D_d, K, n)
    ev = np.linalg.eigvals(A)
    if np.max(ev.real) >= 0.0:
        raise AdmittanceError(
            f"unstable admittance: eigenvalues {np.round(ev, 4).tolist()} have real part >= 0 (D_d must be > 0)"
        )
    return ev


def _vec(x, n: int, name: str) -> np.ndarray:
    """``x`` as a finite (n,) float vector, or :class:`AdmittanceError` naming it."""
    return vector(x, n, name, error=AdmittanceError)


class StaticAdmittance:
    """The paper's static admittance ``K_d (q_r − q_d) = τ_h = −τ̂_ext`` ([1] §II-D, eq. (19)).

    Parameters
    ----------
    K_d : float, (n,) or (n, n) array_like
        Stiffness, N m/rad, symmetric positive definite.
    dt : float
        Control period, s (for the derivatives of the modification).
    n : int, optional
        Number of joints (needed if ``K_d`` is a scalar).
    paper_sign : bool
        ``True`` uses the printed ``K_d e = +τ̂_ext`` (erratum E4.1); default ``False``.
    differentiate : bool
        ``True`` (default): ``ė``, ``ë`` of the modification by backward differences, so
        ``(q_r, q̇_r, q̈_r)`` stays consistent; ``False``: only ``q_r`` is shifted
        (``q̇_r = q̇_d``, ``q̈_r = q̈_d``), the documented choice under noisy estimates.

    Notes
    -----
    A static model passes the estimate's noise and steps straight to ``q_r`` (no filtering);
    see :class:`MassDamperSpringAdmittance` for a smooth one.
    """

    def __init__(self, K_d, dt: float, n: int | None = None, paper_sign: bool = False, differentiate: bool = True):
        self.K_d = _param("K_d", K_d, n)
        _pd("K_d", self.K_d)
        self.n, self.dt = self.K_d.shape[0], _dt(dt)
        self.compliance = np.linalg.inv(self.K_d)
        self.sign = 1.0 if paper_sign else -1.0
        self.differentiate = bool(differentiate)
        self.reset(np.zeros(self.n))

    def modification(self, tau_hat) -> np.ndarray:
        """``e = K_d⁻¹ τ_h`` with ``τ_h = −τ̂_ext`` (rad)."""
        return self.compliance @ (self.sign * _vec(tau_hat, self.n, "tau_hat"))  # eq. (19), sign of E4.1

    def reset(self, q_d) -> None:
        _vec(q_d, self.n, "q_d")
        self._e, self._ed, self._first = np.zeros(self.n), np.zeros(self.n), True

    def step(self, q_d, qd_d, qdd_d, tau_hat):
        """One control step: returns ``(q_r, q̇_r, q̈_r)`` (rad, rad/s, rad/s²)."""
        q_d, qd_d, qdd_d = (_vec(x, self.n, nm) for x, nm in ((q_d, "q_d"), (qd_d, "qd_d"), (qdd_d, "qdd_d")))
        e = self.modification(tau_hat)
        if self.differentiate and not self._first:
            ed = (e - self._e) / self.dt
            edd = (ed - self._ed) / self.dt
        else:
            ed, edd = np.zeros(self.n), np.zeros(self.n)
        self._e, self._ed, self._first = e, ed, False
        return q_d + e, qd_d + ed, qdd_d + edd


class MassDamperSpringAdmittance:
    """``M_d ë + D_d ė + K_d e = τ_h = −τ̂_ext``, ``e = q_r − q_d`` (a dynamic eq. (19)).

    Discretized exactly (zero-order hold of ``τ̂`` over a step); ``ë`` is evaluated from the
    model at the new state, so ``(q_r, q̇_r, q̈_r)`` is consistent.

    Parameters
    ----------
    M_d : float, (n,) or (n, n) array_like
        Virtual inertia, kg m² (symmetric positive definite).
    D_d : float, (n,) or (n, n) array_like
        Virtual damping, N m s/rad (must make the model stable).
    K_d : float, (n,) or (n, n) array_like
        Virtual stiffness, N m/rad (symmetric positive definite).
    dt : float
        Control period, s.
    n : int, optional
        Number of joints (if all parameters are scalars).
    paper_sign : bool
        ``True`` drives the model with ``+τ̂_ext`` (the printed sign, erratum E4.1).
    backend : {"numba", "numpy"}
        ``"numba"``: the step in one compiled call (:mod:`._fast_admittance`; equal to the
        readable one to 1e-12, bit for bit for diagonal ``M_d``, ``D_d``, ``K_d``); ``"numpy"``:
        the readable step as written.

    Raises
    ------
    AdmittanceError
        From :func:`check_admittance` (``K_d`` ≤ 0, unstable model, ...), or an unknown ``backend``.
    """

    def __init__(self, M_d, D_d, K_d, dt: float, n: int | None = None, paper_sign: bool = False,
                 backend: str = "numba"):
        if backend not in BACKENDS:
            raise AdmittanceError(f"backend must be one of {BACKENDS}, got {backend!r}")
        n = _n(n)
        dt = _dt(dt)
        if n is None:
            for X in (K_d, D_d, M_d):
                if np.ndim(X) > 0:
                    n = np.shape(X)[0]
                    break
        self.eigenvalues = check_admittance(M_d, D_d, K_d, n)
        self.K_d = _param("K_d", K_d, n)
        self.n = self.K_d.shape[0]
        self.M_d, self.D_d = _param("M_d", M_d, self.n), _param("D_d", D_d, self.n)
        self.dt = dt
        self.A, self.B = admittance_state_space(self.M_d, self.D_d, self.K_d, self.n)
        self.Phi, self.Gamma = zoh_discretize(self.A, self.B, self.dt)
        # the rows of A and B that give ë (views, taken once: step runs every control period)
        self._A_e, self._B_e = self.A[self.n:], self.B[self.n:]
        self.sign = 1.0 if paper_sign else -1.0
        self.backend = backend
        # the compiled step's constants in one buffer (see _fast_admittance)
        self._fw = _fast.pack(self.Phi, self.Gamma, self._A_e, self._B_e, self.sign) if backend == "numba" else None
        self.reset(np.zeros(self.n))

    def reset(self, q_d) -> None:
        _vec(q_d, self.n, "q_d")
        self.x = np.zeros(2 * self.n)

    def step(self, q_d, qd_d, qdd_d, tau_hat):
        """One control step: returns ``(q_r, q̇_r, q̈_r)``; the model is advanced with
        ``τ_h`` held over ``[t, t + dt)`` after the output at ``t`` is formed."""
        n = self.n
        fw = self._fw
        if fw is not None and type(q_d) is _ND and type(qd_d) is _ND and type(qdd_d) is _ND and type(tau_hat) is _ND:
            # the same step, compiled (None: an input is not (n,) finite numbers; the lines below say which)
            x = self.x
            if x.dtype != _F64 or not x.flags.c_contiguous:
                x = np.ascontiguousarray(x, dtype=float)
            out = _fast._mdk_step(fw, x, q_d, qd_d, qdd_d, tau_hat)
            if out is not None:
                self.x = out[3 * n:]
                return out[:n], out[n:2 * n], out[2 * n:3 * n]
        if not finite_vectors((q_d, qd_d, qdd_d, tau_hat), n):   # converts, or raises naming the bad input
            q_d, qd_d, qdd_d = (_vec(x, n, nm) for x, nm in ((q_d, "q_d"), (qd_d, "qd_d"), (qdd_d, "qdd_d")))
            tau_hat = _vec(tau_hat, n, "tau_hat")
        tau_h = self.sign * tau_hat
        # (ndarray.dot: the same BLAS matrix-vector product as @, at half its call overhead)
        e, ed = self.x[:n], self.x[n:]
        edd = self._A_e.dot(self.x) + self._B_e.dot(tau_h)  # eq. (19), dynamic: ë = M_d⁻¹ (τ_h − D_d ė − K_d e)
        out = (q_d + e, qd_d + ed, qdd_d + edd)
        self.x = self.Phi.dot(self.x) + self.Gamma.dot(tau_h)
        return out
