"""The discrete momentum balance every benchmarked observer is driven by.

Over one control step ``[t_{k−1}, t_k]`` the generalized momentum ``p = M(q) q̇`` (eq. 5) of the
dynamics of eq. (4) changes by ``ṗ = u − τ_ext`` with ``u = τ + Cᵀ q̇ − G`` (eqs. 9, 12).
A semi-implicit Euler integrator (PyBullet's, and the discrete form of eq. (8),
``Cᵀ q̇ = Ṁ q̇ − C q̇``) makes this exactly::

    p_k − p_{k−1} = dt (ū_k − τ_ext),   ū_k = τ_{k−1} + (M_k − M_{k−1}) q̇_k / dt − C_{k−1} q̇_{k−1} − G_{k−1}

which is what :class:`~admit_course.estimation.observer.MomentumObserver` calls the ``"euler"``
discretization. The observers of the benchmark that are written in discrete time (the Kalman
filter, the disturbance observer, the super-twisting observer) read ``p_k`` and ``ū_k`` from
:func:`momentum_balance`, computed from the *nominal* model they are given and the measured
``q``, ``q̇``: nothing else.
"""
from __future__ import annotations

import numpy as np

from admit_course.checks import vector
from admit_course.estimation.observer import ObserverError

__all__ = ["Sample", "sample", "measured_sample", "momentum_balance"]

#: the model's terms at one measurement: ``(M (n, n), C (n, n), G (n,), q̇ (n,))``
Sample = tuple


def sample(model, q, qd) -> Sample:
    """``(M, C, G, q̇)`` of ``model`` at the measured ``(q, q̇)`` (new float arrays)."""
    kernel = getattr(model, "kernel", None)     # a compiled model: its kernel, as the observers call it
    if kernel is not None:
        M, C, G = kernel.terms(np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(qd, dtype=float))
    else:
        M, C, G = model.terms(q, qd)
    return np.array(M, float), np.array(C, float), np.array(G, float), np.array(qd, float)


def measured_sample(model, q, qd, n: int) -> Sample:
    """:func:`sample` at a measurement ``(q, q̇)``, each checked to be ``n`` finite numbers
    (:class:`~admit_course.estimation.observer.ObserverError` naming the argument otherwise)."""
    return sample(model, vector(q, n, "q", error=ObserverError), vector(qd, n, "qd", error=ObserverError))


def momentum_balance(before: Sample, now: Sample, tau, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(p_k, ū_k)``: the measured momentum now and the step's mean input (module docstring).

    Parameters
    ----------
    before, now : Sample
        :func:`sample` at ``t_{k−1}`` and at ``t_k``.
    tau : (n,) array_like
        Joint torque applied over the step, N m.
    dt : float
        The step, s.

    Returns
    -------
    p : (n,) ndarray
        ``M_k q̇_k``, kg m²/s (eq. 5).
    u_bar : (n,) ndarray
        N m, such that ``p_k − p_{k−1} = dt (ū_k − τ_ext)`` on a semi-implicit Euler plant.
    """
    M0, C0, G0, qd0 = before
    M1, _, _, qd1 = now
    tau = vector(tau, qd1.shape[0], "tau")
    p = M1 @ qd1                                             # eq. (5)
    u_bar = tau + (M1 - M0) @ qd1 / dt - (C0 @ qd0 + G0)     # eq. (12), as the integrator makes it (eq. 8)
    return p, u_bar
