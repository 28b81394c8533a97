"""The compiled step of the momentum observers (``backend="numba"``), private.

The same arithmetic as :func:`admit_course.estimation.observer.observer_step` (read that one
beside the paper), written as loops over one packed float buffer so that a step costs one
call into compiled code and allocates only the new state. :class:`~admit_course.estimation.
observer.MomentumObserver` builds the buffer with :func:`pack` at ``reset`` and calls
:func:`_observer_step_packed` in ``update``; the tests hold both backends equal to 1e-12.

Layout of the buffer ``fw`` (offsets ``o[0..8]`` in ``iw[5:14]``)::

    [Φ Γτ Γ₀ Γ₁] (nx × nw) | H (n × nx) | D (n × n) | [M, C (row-major), G] at t_k
    | the measured quantities m at t_{k−1} and t_k (2 rows) | z (nw) | τ̂ (n) | dt

with ``m = [M (n²), q̇, C q̇ + G ("euler") or Cᵀq̇ − G, p = M q̇]`` and
``iw = [n, nx, nw, euler, k0, o…]``, ``k0`` the row of ``m`` that holds ``t_{k−1}``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernels below are decorated)


def pack(step_matrix: np.ndarray, H: np.ndarray, D: np.ndarray, dt: float, euler: bool):
    """The buffers of the compiled step: ``(fw, iw, mcg, m, hat)``; ``mcg`` (where the model's
    ``terms_into`` writes), ``m`` (2 rows of measured quantities) and ``hat`` (τ̂) are views of ``fw``."""
    n = H.shape[0]
    nx, nw = step_matrix.shape
    mm = n * n + 3 * n
    sizes = [nx * nw, n * nx, n * n, 2 * n * n + n, 2 * mm, nw, n, 1]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    fw = np.zeros(int(off[-1]))
    fw[off[0]:off[1]] = np.asarray(step_matrix, float).ravel()
    fw[off[1]:off[2]] = np.asarray(H, float).ravel()
    fw[off[2]:off[3]] = np.asarray(D, float).ravel()
    fw[off[7]] = dt
    iw = np.array([n, nx, nw, int(euler), 0, *off], dtype=np.int64)
    return fw, iw, fw[off[3]:off[4]], fw[off[4]:off[5]].reshape(2, mm), fw[off[6]:off[7]]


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
    for i in range(n):                      # each value tested (a sum could overflow on finite values)
        if not math.isfinite(tau[i]):
            return None
    for i in range(m1.shape[0]):
        if not math.isfinite(m1[i]):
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
