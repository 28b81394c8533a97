"""A Kalman filter of the generalized momentum with the external torque as a random-walk state.

Wahrburg et al. ([1]) estimate the contact torque with a Kalman filter on the momentum
dynamics, the external torque being a state driven by white noise (the paper's eq. (10) with
``A_τ = 0``). In discrete time, with the step's momentum balance of
:mod:`admit_course.estimation.momentum_balance` (``p_k − p_{k−1} = dt (ū_k − τ_ext)``)::

    x = [p; τ_ext]                 state (2n,)
    F = [[I, −dt I], [0, I]]       state transition (also known as A)
    B = [dt I; 0]                  control input matrix, input ū_k
    H = [I, 0]                     measurement matrix: z = p_k = M q̇ (eq. 5)
    Q = q_τ [[dt³/3 I, −dt²/2 I], [−dt²/2 I, dt I]]   the random walk's noise over a step (Van Loan)
    R = r_c / dt I                 measurement noise of the sampled momentum

and the filter's two steps (predict, update)::

    x⁻ = F x + B ū                 P⁻ = F P Fᵀ + Q
    K = P⁻ Hᵀ (H P⁻ Hᵀ + R)⁻¹      x = x⁻ + K (z − H x⁻)
    P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ   (Joseph form)

Tuning: with ``q_τ = ω⁴ r_c`` its steady state is the sampled form of the Riccati observer of
eqs. (13)–(18) with bandwidth ``ω`` (``Q_τ / R_c = ω⁴``, notebook 03). The filter starts at
the measured momentum (``P_pp = 0``) with the torque unknown: ``P_ττ = P0_tau`` (N m)².

The estimate equals filterpy's ``KalmanFilter`` run on the same data (the tests hold them equal
to 1e-9); this module writes the equations out so that they can be read beside [1], and
``backend="filterpy"`` runs the same filter as a ``filterpy.kalman.KalmanFilter``.

References
----------
.. [1] A. Wahrburg, J. Bös, K. D. Listmann, F. Dai, B. Matthias, H. Ding, "Motor-current-based
   estimation of Cartesian contact forces and torques for robotic manipulators and its
   application to force control", IEEE Trans. Automation Science and Engineering 15(2), 2018.
.. [2] R. Labbe, "Kalman and Bayesian Filters in Python", ch. 6–7 (filterpy).
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import number, vector
from admit_course.estimation.momentum_balance import measured_sample, momentum_balance
from admit_course.estimation.observer import ObserverError, _dt, _model_size, _positive_diagonal

__all__ = ["kalman_matrices", "kalman_step", "MomentumKalmanFilter"]


def kalman_matrices(n: int, dt: float, q_tau, r_c) -> dict:
    """``F, B, H, Q, R`` of the module docstring for ``n`` joints; ``q_tau`` ((N m)²/s) and
    ``r_c`` ((kg m²/s)² s) are (n,) diagonals."""
    I, Z = np.eye(n), np.zeros((n, n))
    q_tau, r_c = np.diag(q_tau), np.diag(r_c)
    return {
        "F": np.block([[I, -dt * I], [Z, I]]),                       # p_k = p_{k−1} + dt (ū − τ_ext)
        "B": np.vstack([dt * I, Z]),
        "H": np.hstack([I, Z]),                                      # z = p
        "Q": np.block([[dt**3 / 3 * q_tau, -dt**2 / 2 * q_tau],     # ∫ e^{Fs} G q_τ Gᵀ e^{Fᵀs} ds
                       [-dt**2 / 2 * q_tau, dt * q_tau]]),
        "R": r_c / dt,                                               # white noise sampled at dt
    }


def kalman_step(x, P, u, z, F, B, H, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """One predict + update of the Kalman filter (module docstring); returns ``(x, P)``."""
    x = F @ x + B @ u                          # predict: x⁻ = F x + B u
    P = F @ P @ F.T + Q                        # P⁻ = F P Fᵀ + Q
    S = H @ P @ H.T + R                        # innovation covariance
    K = P @ H.T @ np.linalg.inv(S)             # K = P⁻ Hᵀ S⁻¹
    x = x + K @ (z - H @ x)                    # update: x = x⁻ + K (z − H x⁻)
    I_KH = np.eye(P.shape[0]) - K @ H
    P = I_KH @ P @ I_KH.T + K @ R @ K.T        # Joseph form (as filterpy)
    return x, P


class MomentumKalmanFilter:
    """Kalman filter of ``[p; τ_ext]`` ([1]) behind the runner's observer protocol.

    Parameters
    ----------
    model : RigidBodyModel
        Nominal model.
    dt : float
        Control period, s.
    omega : float or (n,)
        rad/s: the bandwidth of the steady-state filter, ``q_τ = ω⁴ r_c``.
    r_c : float or (n,)
        Continuous measurement-noise density; only ``q_τ / r_c`` matters in steady state.
    P0_tau : float
        (N m)², the initial variance of the torque state.
    backend : {"numpy", "filterpy"}
        :func:`kalman_step` as written here, or filterpy's ``KalmanFilter`` (same estimates).

    Attributes
    ----------
    x : (2n,) ndarray, ``[p̂; τ̂_ext]``
    P : (2n, 2n) ndarray, its covariance
    F, B, H, Q, R : the filter's matrices (:func:`kalman_matrices`)
    """

    def __init__(self, model, dt: float, omega, r_c=1.0, P0_tau: float = 100.0, backend: str = "numpy"):
        if backend not in ("numpy", "filterpy"):
            raise ObserverError(f"backend must be 'numpy' or 'filterpy', got {backend!r}")
        self.backend = backend
        self.model, self.dt = model, _dt(dt)
        self.n = n = _model_size(model)
        omega = _positive_diagonal("omega", omega, n)
        r_c = _positive_diagonal("r_c", r_c, n)
        self.P0_tau = number(P0_tau, "P0_tau", minimum=0.0, exclusive=True, error=ObserverError)
        self.omega, self.q_tau, self.r_c = omega, omega**4 * r_c, r_c
        m = kalman_matrices(n, self.dt, self.q_tau, r_c)
        self.F, self.B, self.H, self.Q, self.R = m["F"], m["B"], m["H"], m["Q"], m["R"]
        self.x = np.zeros(2 * n)
        self.P = np.zeros((2 * n, 2 * n))
        self._before = None

    def initial_covariance(self) -> np.ndarray:
        """``P₀ = diag(0, P0_tau I)``: the momentum is measured, the torque unknown."""
        n = self.n
        return np.diag(np.r_[np.zeros(n), np.full(n, self.P0_tau)])

    def reset(self, q, qd) -> np.ndarray:
        """Start at the measured momentum, ``τ̂ = 0``, covariance :meth:`initial_covariance`."""
        n = self.n
        self._before = measured_sample(self.model, q, qd, n)
        M, _, _, qd0 = self._before
        self.x = np.r_[M @ qd0, np.zeros(n)]                # eq. (5)
        self.P = self.initial_covariance()
        self._kf = None
        if self.backend == "filterpy":
            from filterpy.kalman import KalmanFilter

            kf = self._kf = KalmanFilter(dim_x=2 * n, dim_z=n, dim_u=n)
            kf.F, kf.B, kf.H, kf.Q, kf.R = self.F, self.B, self.H, self.Q, self.R
            kf.x, kf.P = self.x.copy(), self.P.copy()
        return np.zeros(n)

    def update(self, q, qd, tau) -> np.ndarray:
        """One step: ``τ_{k−1}`` applied over the step, ``(q_k, q̇_k)`` measured; returns ``τ̂_ext`` (n,), N m."""
        if self._before is None:
            raise ObserverError("call reset(q, qd) before update()")
        n = self.n
        now = measured_sample(self.model, q, qd, n)
        z, u_bar = momentum_balance(self._before, now, vector(tau, n, "tau", error=ObserverError), self.dt)
        if self._kf is None:
            self.x, self.P = kalman_step(self.x, self.P, u_bar, z, self.F, self.B, self.H, self.Q, self.R)
        else:
            self._kf.predict(u=u_bar)
            self._kf.update(z)
            self.x, self.P = self._kf.x.copy(), self._kf.P.copy()
        self._before = now
        return self.x[n:].copy()

    def tau_hat(self) -> np.ndarray:
        """The current estimate ``τ̂_ext`` (n,), N m (zero before :meth:`reset`)."""
        return self.x[self.n:].copy()
