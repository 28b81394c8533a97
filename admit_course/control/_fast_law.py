"""The compiled fast path of the neural adaptive controllers (private).

One controller step of eqs. (25)–(40) of [1] as a numba kernel on packed buffers: the default
backend (``backend="numba"``) of :class:`~admit_course.control.adaptive.AdaptiveNN` and
:class:`~admit_course.control.adaptive.PrescribedPerformanceNN`. The same step, written to be
read beside the paper (plain numpy, the paper's names), is :mod:`admit_course.control.law`;
the controllers' ``backend="numpy"`` runs that one, and the tests hold the two equal.

References
----------
[1] Yang et al., IEEE Trans. SMC: Systems (see :mod:`admit_course.control.performance`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernels below are decorated)

from admit_course.control.rbfnn import grid_features

#: rows of the controller's per-step buffer ``_out`` (n columns each); ``last`` and
#: ``signals()`` read them
_ROWS = ("e", "edot", "v_d", "vdot_d", "cross", "eta", "Pd", "outside", "tau", "e_v", "weight_norm")
_R = {name: i for i, name in enumerate(_ROWS)}
_TAU = _R["tau"]
#: status codes of :func:`_law`
_OK, _BAD_INPUT, _EXIT, _BAD_TORQUE = 0, 1, 2, 3


@njit(cache=True, fastmath={"reassoc", "contract"})   # vectorised sums; NaN/inf checks kept
def _law(inp, par, sign, k1, k2, A, c, plan_i, plan_f, blk, Wt, rate, leak, z, x, out):  # pragma: no cover (compiled)
    """One step of eqs. (25)–(40) (both controllers), compiled; returns a status code.

    ``inp`` (6, n): q, q̇, q_r, q̇_r, q̈_r, τ̂_ext. ``par``: t, ρ0, ρ∞, p, σ, exit margin, ln σ,
    transform (1/0), raise on exit (1/0); ``par[9]``, ``par[10]`` receive ρ and the exit flag.
    ``plan_i``, ``plan_f``: the grid plan of the features (:func:`~admit_course.control.rbfnn.grid_plan`;
    empty: the general form with ``A``, ``c``). ``blk``: start/stop of s_M, s_C, s_G in the
    features. ``out`` (len(_ROWS), n) receives
    the signals; ``Wt`` (n, L) is updated in place.
    """
    n = inp.shape[1]
    t = par[0]
    transform = par[7] != 0.0
    rho = 1.0
    exited = 0.0
    if transform:
        a = (par[1] - par[2]) * math.exp(-par[3] * t)
        rho, rhod, rhodd = a + par[2], -par[3] * a, par[3] * par[3] * a     # eq. (26) and derivatives
        sig, m, lnsig = par[4], par[5], par[6]
        r = rhod / rho
        rr = rhodd / rho - r * r
    for i in range(n):
        e = inp[0, i] - inp[2, i]                                  # eq. (25)
        ed = inp[1, i] - inp[3, i]
        out[0, i], out[1, i] = e, ed
        if transform:
            if not math.isfinite(e + ed + inp[3, i] + inp[4, i]):  # a NaN is not a funnel exit
                return _BAD_INPUT
            y = sign[i] * e / rho                                 # s·x, domain (−σ, 1) for both cases
            if not (-sig + m < y < 1.0 - m):
                if par[8] != 0.0:
                    par[9] = rho
                    return _EXIT
                exited = 1.0
                out[7, i] = 1.0
                y = min(max(y, -sig + m), 1.0 - m)
            else:
                out[7, i] = 0.0
            ay, by = y + sig, 1.0 - y
            eta = sign[i] * (math.log(ay / by) - lnsig)           # eq. (30) with eq. (28) corrected
            pd = 1.0 / ay + 1.0 / by                              # eq. (33a)
            out[5, i], out[6, i] = eta, pd
            out[2, i] = -k1[i] * rho * eta + inp[3, i] + r * e    # eq. (31)
            out[3, i] = -k1[i] * (rhod * eta + pd * (ed - r * e)) + inp[4, i] + rr * e + r * ed  # d/dt eq. (31)
            out[4, i] = pd * eta / rho                            # cross term Ṗη/ρ (eq. 34's G')
        else:
            out[2, i] = inp[3, i] - k1[i] * e                     # v^d = q̇_r − k1 e
            out[3, i] = inp[4, i] - k1[i] * ed
            out[4, i] = e                                         # cross term of V1 = ½ eᵀe
        out[9, i] = inp[1, i] - out[2, i]                         # e_v, eq. (25)
    par[9], par[10] = rho, exited
    # eq. (21), every network at once: on grids factorised (grid_features), else with the
    # square expanded, x = (q, q̇, q∘q, q̇∘q̇), S = exp(A x + c)
    for i in range(n):
        x[i], x[n + i] = inp[0, i], inp[1, i]
    S = np.empty(A.shape[0])
    if plan_i.shape[0] > 0:
        grid_features(x, plan_i, plan_f, S)
    else:
        for i in range(2 * n):
            x[2 * n + i] = x[i] * x[i]
        for r_ in range(A.shape[0]):
            acc = c[r_]
            for k in range(A.shape[1]):
                acc += A[r_, k] * x[k]
            S[r_] = math.exp(acc)
    m0, m1, c0, c1, g0, g1 = blk[0], blk[1], blk[2], blk[3], blk[4], blk[5]
    lM, lC = m1 - m0, c1 - c0
    # regressor z = [v̇^d ⊗ s_M; v^d ⊗ s_C; s_G] (eq. 37 with the dimensions of errata E5.2)
    for j in range(n):
        for r_ in range(lM):
            z[j * lM + r_] = out[3, j] * S[m0 + r_]
        for r_ in range(lC):
            z[n * lM + j * lC + r_] = out[2, j] * S[c0 + r_]
    for r_ in range(g1 - g0):
        z[n * lM + n * lC + r_] = S[g0 + r_]
    L = z.shape[0]
    ok = True
    for j in range(n):
        # eq. (35), corrected (errata E5.4): −k2 e_v + M̂ v̇^d + Ĉ v^d + Ĝ + τ̂_ext − cross term
        acc = 0.0
        for k in range(L):
            acc += Wt[j, k] * z[k]
        tau = acc - k2[j] * out[9, j] - out[4, j] + inp[5, j]
        out[8, j] = tau
        ok = ok and math.isfinite(tau)
    if not ok:                                                    # before the update: the weights stay finite
        return _BAD_TORQUE
    for j in range(n):
        # eq. (40), corrected (errata E5.5), explicit Euler: Ŵ ← Ŵ − dtΘ(z e_vᵀ + γŴ)
        ev = out[9, j]
        nrm = 0.0
        for k in range(L):
            w = Wt[j, k] * leak[j, k] - rate[j, k] * ev * z[k]
            Wt[j, k] = w
            nrm += w * w
        out[10, j] = math.sqrt(nrm)
    return _OK


#: order of the float arrays in the controller's workspace (one buffer, so that a step passes
#: two arrays to compiled code instead of sixteen: the call overhead grows with the arguments)
_FLOATS = ("inp", "par", "sign", "k1", "k2", "A", "c", "plan_f", "Wt", "rate", "leak", "z", "x", "out")


@njit(cache=True)
def _law_packed(fw, iw):  # pragma: no cover (compiled)
    """:func:`_law` on views of the workspace ``fw`` (floats, :data:`_FLOATS` in order) described
    by ``iw`` = [n, L, R, nA, n_rows, offsets (15), blk (6), plan_i]."""
    n, L, R, nA, nr = iw[0], iw[1], iw[2], iw[3], iw[4]
    o = iw[5:20]
    blk = iw[20:26]
    plan_i = iw[26:]
    return _law(fw[o[0]:o[1]].reshape((6, n)), fw[o[1]:o[2]], fw[o[2]:o[3]], fw[o[3]:o[4]], fw[o[4]:o[5]],
                fw[o[5]:o[6]].reshape((R, nA)), fw[o[6]:o[7]], plan_i, fw[o[7]:o[8]], blk,
                fw[o[8]:o[9]].reshape((n, L)), fw[o[9]:o[10]].reshape((n, L)), fw[o[10]:o[11]].reshape((n, L)),
                fw[o[11]:o[12]], fw[o[12]:o[13]], fw[o[13]:o[14]].reshape((nr, n)))


#: the status of :func:`_law_step_packed` when an input is not ``n`` values: nothing was written
_NOT_WRITTEN = -1


@njit(cache=True)
def _law_step_packed(fw, iw, t, q, qd, q_r, qd_r, qdd_r, tau_ext_hat):  # pragma: no cover (compiled)
    """:func:`_law_packed` after writing the step's inputs into the workspace, as
    ``inp[:] = q, q̇, q_r, q̇_r, q̈_r, τ̂_ext`` and ``par[0] = t`` would (one call instead of seven
    writes); :data:`_NOT_WRITTEN` (nothing changed) if an input is not ``n`` values."""
    n = iw[0]
    o = iw[5:20]
    if q.shape[0] != n or qd.shape[0] != n or q_r.shape[0] != n or qd_r.shape[0] != n or qdd_r.shape[0] != n \
            or tau_ext_hat.shape[0] != n:
        return _NOT_WRITTEN
    inp = fw[o[0]:o[1]]
    for i in range(n):
        inp[i] = q[i]
        inp[n + i] = qd[i]
        inp[2 * n + i] = q_r[i]
        inp[3 * n + i] = qd_r[i]
        inp[4 * n + i] = qdd_r[i]
        inp[5 * n + i] = tau_ext_hat[i]
    fw[o[1]] = t
    return _law_packed(fw, iw)


def _pack(arrays: dict) -> tuple[np.ndarray, dict, np.ndarray]:
    """One float buffer holding ``arrays`` (in :data:`_FLOATS` order), views of it with their
    shapes, and the 15 offsets."""
    sizes = [np.asarray(arrays[k]).size for k in _FLOATS]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    buf = np.empty(int(offsets[-1]))
    views = {}
    for k, a, b in zip(_FLOATS, offsets[:-1], offsets[1:]):
        v = buf[a:b].reshape(np.shape(arrays[k]))
        v[...] = arrays[k]
        views[k] = v
    return buf, views, offsets
