"""A super-twisting sliding-mode observer of the generalized momentum.

The super-twisting algorithm ([1], [2]) drives the momentum error ``e = p − p̂`` to zero in
finite time with a continuous correction, and its integral term converges to the unknown
input, here the external torque. The generalized form of Moreno and Osorio ([3]) adds linear
terms, so that the observer also has a linear bandwidth::

    p̂̇ = u − τ̂ + k₁ |e|^{1/2} sign(e) + k₃ e          (eq. 12 with τ̂ for τ_ext)
    τ̂̇ = −k₂ sign(e) − k₄ e

With ``τ̃ = τ̂ − τ_ext``: ``ė = τ̃ − k₁|e|^{1/2} sign e − k₃ e``, ``τ̃̇ = −k₂ sign e − k₄ e − τ̇_ext``,
the super-twisting error system, which converges for a torque whose rate is bounded by ``L``
(N m/s) when ``k₁ = 1.5 √L``, ``k₂ = 1.1 L`` (Levant's rule, [1]). The linear part ``s² + k₃ s + k₄``
is placed as the Riccati observer's, ``k₃ = √2 ω``, ``k₄ = ω²``.

Discrete time (explicit, on the step's momentum balance of
:mod:`admit_course.estimation.momentum_balance`)::

    p̂⁻ = p̂_{k−1} + dt (ū_k − τ̂_{k−1})                  predict with the model
    e  = p_k − p̂⁻                                        innovation
    p̂_k = p̂⁻ + dt (k₁ |e|^{1/2} sign e + k₃ e)
    τ̂_k = τ̂_{k−1} − dt (k₂ sign e + k₄ e)

Sampling makes the sign terms chatter: the estimate moves by ``k₂ dt`` per step around the
torque (0.011 N m at 1 kHz with ``L = 10`` N m/s).

References
----------
.. [1] A. Levant, "Robust exact differentiation via sliding mode technique", Automatica 34(3), 1998.
.. [2] J. Davila, L. Fridman, A. Levant, "Second-order sliding-mode observer for mechanical
   systems", IEEE Trans. Automatic Control 50(11), 2005.
.. [3] J. A. Moreno, M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm",
   IEEE Trans. Automatic Control 57(4), 2012.
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import number, vector
from admit_course.estimation.momentum_balance import measured_sample, momentum_balance
from admit_course.estimation.observer import ObserverError, _dt, _model_size, _positive_diagonal

__all__ = ["super_twisting_gains", "super_twisting_step", "SuperTwistingObserver"]


def super_twisting_gains(omega, L) -> dict:
    """``k₁ = 1.5 √L``, ``k₂ = 1.1 L`` (Levant), ``k₃ = √2 ω``, ``k₄ = ω²`` (module docstring)."""
    omega = np.asarray(omega, float)
    return {"k1": 1.5 * np.sqrt(L) * np.ones_like(omega), "k2": 1.1 * L * np.ones_like(omega),
            "k3": np.sqrt(2.0) * omega, "k4": omega**2}


def super_twisting_step(p_hat, tau_hat, p, u_bar, dt: float, k1, k2, k3, k4) -> tuple[np.ndarray, np.ndarray]:
    """One discrete step (module docstring); returns ``(p̂_k, τ̂_k)``."""
    p_pred = p_hat + dt * (u_bar - tau_hat)                          # predict: ṗ = u − τ_ext (eq. 12)
    e = p - p_pred                                                   # innovation
    s = np.sign(e)
    p_hat = p_pred + dt * (k1 * np.sqrt(np.abs(e)) * s + k3 * e)     # k₁|e|^½ sign e + k₃ e
    tau_hat = tau_hat - dt * (k2 * s + k4 * e)                       # τ̂̇ = −k₂ sign e − k₄ e
    return p_hat, tau_hat


class SuperTwistingObserver:
    """Generalized super-twisting momentum observer ([2], [3]) behind the runner's protocol.

    Parameters
    ----------
    model : RigidBodyModel
        Nominal model.
    dt : float
        Control period, s.
    omega : float or (n,)
        rad/s, the bandwidth of its linear part.
    L : float
        N m/s, the bound on the torque's rate the sliding terms are sized for.
    """

    def __init__(self, model, dt: float, omega, L: float = 10.0):
        self.model, self.dt = model, _dt(dt)
        self.n = n = _model_size(model)
        self.omega = _positive_diagonal("omega", omega, n)
        self.L = number(L, "L", minimum=0.0, error=ObserverError)
        g = super_twisting_gains(self.omega, self.L)
        self.k1, self.k2, self.k3, self.k4 = g["k1"], g["k2"], g["k3"], g["k4"]
        self.p_hat, self._hat = np.zeros(n), np.zeros(n)
        self._before = None

    def reset(self, q, qd) -> np.ndarray:
        """Start at the measured momentum with ``τ̂ = 0``."""
        n = self.n
        self._before = measured_sample(self.model, q, qd, n)
        M, _, _, qd0 = self._before
        self.p_hat, self._hat = M @ qd0, np.zeros(n)
        return np.zeros(n)

    def update(self, q, qd, tau) -> np.ndarray:
        """One step (``τ_{k−1}``, ``(q_k, q̇_k)``); returns ``τ̂_ext`` (n,), N m."""
        if self._before is None:
            raise ObserverError("call reset(q, qd) before update()")
        n = self.n
        now = measured_sample(self.model, q, qd, n)
        p, u_bar = momentum_balance(self._before, now, vector(tau, n, "tau", error=ObserverError), self.dt)
        self.p_hat, self._hat = super_twisting_step(self.p_hat, self._hat, p, u_bar, self.dt,
                                                    self.k1, self.k2, self.k3, self.k4)
        self._before = now
        return self._hat.copy()

    def tau_hat(self) -> np.ndarray:
        return self._hat.copy()
