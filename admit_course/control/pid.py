"""Model-free comparison controller: independent-joint PID (comparison 2 of Experiment B).

The paper compares against the controllers of its refs. [48] and [49], which are not
available to us. This is **not** either of them: it is the simplest model-free tracking law,
an independent-joint PID on the tracking error ``e = q − q_r``::

    τ = −K_p e − K_i ∫ e dt − K_d (q̇ − q̇_r)

with the integral clamped to ``±integral_limit`` (anti-windup, rad s). It knows nothing of
M, C or G and has no performance funnel, so it shows what the transformation and the
learning buy.
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import integer, number, per_joint, vector

__all__ = ["IndependentJointPID"]


def _gains(x, n: int, name: str, allow_zero: bool = False) -> np.ndarray:
    g = per_joint(x, n, name, error=ValueError)
    if np.any(g < 0) or (not allow_zero and np.any(g == 0)):
        raise ValueError(f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {g}")
    return g


class IndependentJointPID:
    """Independent-joint PID, model-free (module docstring).

    Parameters
    ----------
    kp : float or (n,), N m/rad (> 0)
    ki : float or (n,), N m/(rad s) (>= 0; 0 gives a PD controller)
    kd : float or (n,), N m s/rad (> 0)
    dt : float, s
    n : int
    integral_limit : float, rad s (> 0)
    """

    def __init__(self, kp, ki, kd, dt: float = 1e-3, n: int = 2, integral_limit: float = 1.0):
        n = integer(n, "n", minimum=1, error=ValueError)
        dt = number(dt, "dt", minimum=0.0, exclusive=True, error=ValueError)
        integral_limit = number(integral_limit, "integral_limit", minimum=0.0, exclusive=True, error=ValueError)
        self.n, self.dt, self.integral_limit = n, dt, integral_limit
        self.kp = _gains(kp, n, "kp")
        self.ki = _gains(ki, n, "ki", allow_zero=True)
        self.kd = _gains(kd, n, "kd")
        self.reset()

    def reset(self, q=None, qd=None) -> None:
        self.integral = np.zeros(self.n)

    def signals(self) -> dict[str, np.ndarray]:
        return {"integral": self.integral.copy()}

    def __call__(self, t, q, qd, q_r, qd_r, qdd_r) -> np.ndarray:
        # a NaN would stay in the integral for the rest of the run: refused before it gets there
        q, qd, q_r, qd_r = (vector(x, self.n, name, error=ValueError) for x, name in
                            zip((q, qd, q_r, qd_r), ("q", "qd", "q_r", "qd_r")))
        e = q - q_r
        tau = -self.kp * e - self.ki * self.integral - self.kd * (qd - qd_r)
        self.integral = np.clip(self.integral + self.dt * e, -self.integral_limit, self.integral_limit)
        return tau
