"""Ohnishi's disturbance observer (DOB) on the nominal joint dynamics.

The disturbance observer ([1], [2]) takes everything the nominal inverse dynamics does not
explain as disturbance and low-passes it by the Q-filter ``Q(s) = g / (s + g)``::

    τ̂_ext = Q(s) [τ − C(q, q̇) q̇ − G(q) − M(q) q̈]

The acceleration is never differentiated: with ``M`` taken out of the derivative, ``Q(s) M s q̇
= g M q̇ − Q(s) g M q̇``, so ([2], Fig. 2)::

    τ̂_ext = Q(s) [τ − C q̇ − G + g M q̇] − g M q̇

In discrete time the Q-filter is a backward-Euler low-pass (stable at any ``g dt``; with a
constant inertia it is then exactly unbiased)::

    w_k = τ_{k−1} − C_{k−1} q̇_{k−1} − G_{k−1} + g M_k q̇_k       (the Q-filter's input)
    z_k = (z_{k−1} + g dt w_k) / (1 + g dt)                      (z = Q w)
    τ̂_k = z_k − g M_k q̇_k

What the DOB assumes: that ``d/dt (M q̇) = M q̈``, i.e. a constant inertia, as on the motor
shafts Ohnishi designed it for. On a robot arm whose inertia changes with ``q`` it reads
``Ṁ(q, q̇) q̇`` as an external torque while the arm moves (``τ̂ → τ_ext − Ṁ q̇``, filtered);
with the term added back (the nonlinear DOB of Chen et al., [3]) it becomes the momentum
residual. The benchmark keeps Ohnishi's form to show what that assumption costs.

References
----------
.. [1] K. Ohnishi, M. Shibata, T. Murakami, "Motion control for advanced mechatronics",
   IEEE/ASME Trans. Mechatronics 1(1), 1996.
.. [2] E. Sariyildiz, K. Ohnishi, "Stability and robustness of disturbance-observer-based
   motion control systems", IEEE Trans. Industrial Electronics 62(1), 2015.
.. [3] W.-H. Chen, D. J. Ballance, P. J. Gawthrop, J. O'Reilly, "A nonlinear disturbance
   observer for robotic manipulators", IEEE Trans. Industrial Electronics 47(4), 2000.
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import vector
from admit_course.estimation.momentum_balance import measured_sample
from admit_course.estimation.observer import ObserverError, _dt, _model_size, _positive_diagonal

__all__ = ["dob_step", "DisturbanceObserver"]


def dob_step(z, g, dt: float, tau, before, now) -> tuple[np.ndarray, np.ndarray]:
    """One step of the discrete DOB (module docstring); returns ``(z_k, τ̂_k)``.

    ``g`` (n,) the Q-filter's cut-off (rad/s); ``before``, ``now`` the model's terms
    ``(M, C, G, q̇)`` at ``t_{k−1}`` and ``t_k``; ``tau`` the torque applied over the step."""
    M0, C0, G0, qd0 = before
    M1, _, _, qd1 = now
    gMqd = g * (M1 @ qd1)                              # g M q̇, the term taken out of the derivative
    w = tau - C0 @ qd0 - G0 + gMqd                     # τ − C q̇ − G + g M q̇
    z = (z + g * dt * w) / (1.0 + g * dt)              # Q(s) = g / (s + g), backward Euler
    return z, z - gMqd                                 # τ̂ = Q[...] − g M q̇


class DisturbanceObserver:
    """Ohnishi's DOB ([1]) behind the runner's observer protocol.

    Parameters
    ----------
    model : RigidBodyModel
        Nominal model.
    dt : float
        Control period, s.
    g : float or (n,)
        rad/s, the Q-filter's cut-off (the estimate's bandwidth).
    """

    def __init__(self, model, dt: float, g):
        self.model, self.dt = model, _dt(dt)
        self.n = n = _model_size(model)
        self.g = _positive_diagonal("g", g, n)
        self.z = np.zeros(n)
        self._before = None
        self._hat = np.zeros(n)

    def reset(self, q, qd) -> np.ndarray:
        """Start with ``τ̂ = 0``: ``z = g M q̇`` at the first measurement."""
        n = self.n
        self._before = measured_sample(self.model, q, qd, n)
        M, _, _, qd0 = self._before
        self.z = self.g * (M @ qd0)
        self._hat = np.zeros(n)
        return np.zeros(n)

    def update(self, q, qd, tau) -> np.ndarray:
        """One step (``τ_{k−1}``, ``(q_k, q̇_k)``); returns ``τ̂_ext`` (n,), N m."""
        if self._before is None:
            raise ObserverError("call reset(q, qd) before update()")
        n = self.n
        now = measured_sample(self.model, q, qd, n)
        self.z, self._hat = dob_step(self.z, self.g, self.dt, vector(tau, n, "tau", error=ObserverError),
                                     self._before, now)
        self._before = now
        return self._hat.copy()

    def tau_hat(self) -> np.ndarray:
        return self._hat.copy()
