"""The compiled step of :class:`~admit_course.admittance.models.MassDamperSpringAdmittance`, private.

The same arithmetic as ``MassDamperSpringAdmittance.step`` with ``backend="numpy"`` (read that
one beside eq. (19)), written as loops over one packed float buffer so that a step costs one call
into compiled code:

    τ_h = sign τ̂_ext
    (q_r, q̇_r, q̈_r) = (q_d + e, q̇_d + ė, q̈_d + A_e x + B_e τ_h)      x = [e; ė]
    x⁺ = Φ x + Γ τ_h

each product summed in index order, then the two sums added, as the readable form adds its two
``ndarray.dot`` results. The tests hold the two backends equal to 1e-12 on dense parameters (BLAS
may sum a product in another order) and bit for bit on diagonal ones (a row of two nonzero terms).

Layout of the buffer ``fw`` (``m = 2n``)::

    Φ (m × m) | Γ (m × n) | A_e (n × m) | B_e (n × n) | sign
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernel below is decorated)


def pack(Phi: np.ndarray, Gamma: np.ndarray, A_e: np.ndarray, B_e: np.ndarray, sign: float) -> np.ndarray:
    """The constant buffer of the compiled step (module docstring)."""
    return np.concatenate([np.asarray(a, float).ravel() for a in (Phi, Gamma, A_e, B_e)] + [[float(sign)]])


@njit(cache=True)
def _mdk_step(fw, x, q_d, qd_d, qdd_d, tau_hat):  # pragma: no cover (compiled)
    """One step: a new ``(5n,)`` array ``[q_r, q̇_r, q̈_r, x⁺]``, or ``None`` (nothing computed)
    if an input has the wrong length or a value that is not finite."""
    m = x.shape[0]
    n = m // 2
    if q_d.shape[0] != n or qd_d.shape[0] != n or qdd_d.shape[0] != n or tau_hat.shape[0] != n \
            or fw.shape[0] != m * m + 2 * m * n + n * n + 1:
        return None
    for i in range(n):
        if not (math.isfinite(q_d[i]) and math.isfinite(qd_d[i]) and math.isfinite(qdd_d[i])
                and math.isfinite(tau_hat[i])):
            return None
    o_gamma = m * m
    o_ae = o_gamma + m * n
    o_be = o_ae + n * m
    sign = fw[o_be + n * n]
    th = np.empty(n)
    for i in range(n):
        th[i] = sign * tau_hat[i]                       # τ_h = −τ̂_ext (sign of E4.1)
    out = np.empty(5 * n)
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += fw[o_ae + i * m + j] * x[j]
        acc2 = 0.0
        for j in range(n):
            acc2 += fw[o_be + i * n + j] * th[j]
        out[i] = q_d[i] + x[i]                          # q_r = q_d + e
        out[n + i] = qd_d[i] + x[n + i]                 # q̇_r = q̇_d + ė
        out[2 * n + i] = qdd_d[i] + (acc + acc2)        # eq. (19): ë = M_d⁻¹ (τ_h − D_d ė − K_d e)
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += fw[i * m + j] * x[j]
        acc2 = 0.0
        for j in range(n):
            acc2 += fw[o_gamma + i * n + j] * th[j]
        out[3 * n + i] = acc + acc2                     # x⁺ = Φ x + Γ τ_h (ZOH of τ_h)
    return out
