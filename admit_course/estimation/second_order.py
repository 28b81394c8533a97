"""The second-order momentum observer: a residual whose response to a push is a damped second-order filter.

De Luca's momentum residual ([1], :class:`~admit_course.estimation.observer.MomentumResidualObserver`)
is a first-order filter of the external torque. The second-order form ([2], §IV-B) adds a
state, so that the estimate ``r`` rises without the residual's initial jump and high-frequency
noise is attenuated at 40 dB/decade instead of 20. With the momentum prediction
``p̂`` and ``e = p − p̂``::

    p̂̇ = u − r                                   (eq. 12, with r in place of τ_ext)
    ṙ = −K₂ r − K₁ K₂ e                           (a residual of the momentum error)

Since ``ė = r − τ_ext``, the estimate obeys ``r̈ + K₂ ṙ + K₁K₂ r = K₁K₂ τ_ext``: a second-order
filter of natural frequency ``ω = √(K₁K₂)`` and damping ``ζ = K₂ / (2ω)``. The benchmark's rule
places a double pole at ``−ω`` (``ζ = 1``: ``K₂ = 2ω``, ``K₁ = ω/2``), the fastest response
without overshoot. With ``ζ = 1/√2`` it is the Riccati observer of eqs. (13)–(18) (the same
map from ``(u, p)`` to the estimate; notebook 03b).

In the state space of :mod:`admit_course.estimation.observer` (``x̂ = [p̂; r]``, ``y = p``)::

    F = [[0, −I], [K₁K₂ I, −K₂ I]],   B = [I; 0],   L = [0; −K₁K₂ I],   H = [0, I],   D = 0

and it is discretized exactly, stepped by the same readable ``observer_step`` or its compiled form.

References
----------
.. [1] A. De Luca, R. Mattone, "Sensorless robot collision detection and hybrid force/motion
   control", ICRA 2005.
.. [2] S. Haddadin, A. De Luca, A. Albu-Schäffer, "Robot collisions: a survey on detection,
   isolation, and identification", IEEE Trans. Robotics 33(6), 2017.
"""
from __future__ import annotations

import numpy as np

from admit_course.estimation.observer import ObserverError, _LinearMomentumObserver, _dt, _model_size, _positive_diagonal

__all__ = ["second_order_gains", "SecondOrderMomentumObserver"]


def second_order_gains(omega, zeta=1.0) -> tuple[np.ndarray, np.ndarray]:
    """``(K₁, K₂)`` for natural frequency ``omega`` (rad/s) and damping ``zeta``:
    ``K₂ = 2 ζ ω``, ``K₁ = ω / (2 ζ)`` (so that ``K₁ K₂ = ω²``)."""
    omega, zeta = np.asarray(omega, float), np.asarray(zeta, float)
    return omega / (2.0 * zeta), 2.0 * zeta * omega


class SecondOrderMomentumObserver(_LinearMomentumObserver):
    """Second-order momentum residual ([2]) with natural frequency ``omega`` and damping ``zeta``.

    Parameters
    ----------
    model : RigidBodyModel
        Nominal model (``Baxter.model`` or ``fast_model``).
    dt : float
        Control period, s.
    omega : float or (n,)
        rad/s, natural frequency of the estimate's response.
    zeta : float or (n,)
        Damping (1: a double pole at ``−ω``).
    discretization, backend
        As for :class:`~admit_course.estimation.observer.MomentumObserver`.
    """

    def __init__(self, model, dt: float, omega, zeta=1.0, discretization: str = "euler", backend: str = "numba"):
        n = _model_size(model)
        _dt(dt)
        omega = _positive_diagonal("omega", omega, n)
        zeta = _positive_diagonal("zeta", zeta, n)
        K1, K2 = second_order_gains(omega, zeta)
        self.omega, self.zeta, self.K1, self.K2 = omega, zeta, K1, K2
        I, Z = np.eye(n), np.zeros((n, n))
        F = np.block([[Z, -I], [np.diag(K1 * K2), -np.diag(K2)]])   # p̂̇ = u − r ; ṙ = −K₂ r + K₁K₂ p̂ − K₁K₂ p
        B = np.vstack([I, Z])
        L = np.vstack([Z, -np.diag(K1 * K2)])
        H = np.hstack([Z, I])                                      # the estimate is r
        if np.max(np.linalg.eigvals(F).real) >= 0:                 # pragma: no cover (K₁, K₂ > 0 always stable)
            raise ObserverError("the second-order observer is not stable")
        super().__init__(model, dt, F, B, L, H, Z, discretization, backend)

    def _initial_state(self, p0):
        return np.concatenate([p0, np.zeros(self.n)])
