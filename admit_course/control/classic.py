"""Model-based reference controllers: PD + gravity compensation and computed torque.

These use the *nominal* model of :mod:`admit_course.robot.dynamics` (the paper's controller does
not; it learns the model with RBF networks, :mod:`admit_course.control.adaptive`). They
prove the closed loop and serve as the best-case baseline when the model is known exactly.

With the tracking error ``e = q − q_r``:

- :class:`PDGravity`: ``τ = G(q) − K_p e − K_d ė`` (asymptotically stable for a constant
  ``q_r``, Takegaki & Arimoto 1981);
- :class:`ComputedTorque`: ``τ = M(q) (q̈_r − K_p e − K_d ė) + C(q, q̇) q̇ + G(q)``, which
  with an exact model gives the linear error dynamics ``ë + K_d ė + K_p e = 0`` (eq. (4)
  with ``τ_ext = 0``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from admit_course.robot.dynamics import RigidBodyModel

__all__ = ["PDGravity", "ComputedTorque"]


def _gains(x, n: int, name: str) -> np.ndarray:
    g = np.broadcast_to(np.asarray(x, float), (n,)).copy()
    if not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise ValueError(f"{name} gains must be finite and > 0, got {g}")
    return g


@dataclass
class _PD:
    """Model and joint-wise gains ``kp``, ``kd`` (scalars or (n,), checked > 0)."""

    model: RigidBodyModel
    kp: np.ndarray = field(default_factory=lambda: np.array(400.0))
    kd: np.ndarray = field(default_factory=lambda: np.array(40.0))

    def __post_init__(self):
        self.kp = _gains(self.kp, self.model.n, "kp")
        self.kd = _gains(self.kd, self.model.n, "kd")


@dataclass
class PDGravity(_PD):
    """``τ = G(q) − K_p (q − q_r) − K_d (q̇ − q̇_r)``; kp, kd scalars or (n,), N m/rad, N m s/rad."""

    def __call__(self, t, q, qd, q_r, qd_r, qdd_r) -> np.ndarray:
        return self.model.G(q) - self.kp * (q - q_r) - self.kd * (qd - qd_r)


@dataclass
class ComputedTorque(_PD):
    """``τ = M(q) (q̈_r − K_p e − K_d ė) + C(q, q̇) q̇ + G(q)``, ``e = q − q_r``; gains in 1/s², 1/s.

    Default gains place both error poles at −20 rad/s (critically damped).
    """

    def __call__(self, t, q, qd, q_r, qd_r, qdd_r) -> np.ndarray:
        M, C, G = self.model.terms(q, qd)
        a = qdd_r - self.kp * (q - q_r) - self.kd * (qd - qd_r)
        return M @ a + C @ qd + G
