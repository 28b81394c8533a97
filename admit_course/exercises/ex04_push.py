"""Exercise 04 (predict): the largest bend a short push causes (paper eq. (19)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own admittance and
push (``admit_course.grading.problems.my_problem("ex04_push.peak_bend")``).

The admittance ``M_d δ̈ + D_d δ̇ + K_d δ = τ_h`` starts at rest; the operator pushes with a constant
``τ_h = tau`` for ``duration`` seconds, then lets go. Predict the largest ``|δ(t)|`` over all
``t >= 0`` — the furthest the arm gives way. Mind that it need not be reached while the push
lasts, nor be ``tau/K_d``. The check simulates the admittance exactly.
"""
from __future__ import annotations

__all__ = ["peak_bend"]


def peak_bend(M_d, D_d, K_d, tau, duration):
    """The largest ``|e|`` of the push response, rad.

    Parameters
    ----------
    M_d, D_d, K_d : float
        kg m², N m s/rad, N m/rad; all > 0.
    tau : float
        The push, N m.
    duration : float
        How long it lasts, s; > 0.

    Returns
    -------
    float
        rad, >= 0.

    Raises
    ------
    ValueError
        If a value is not finite, ``M_d``, ``D_d``, ``K_d`` or ``duration`` is not > 0.
    """
    # BEGIN SOLUTION
    import math

    import numpy as np
    from scipy.optimize import minimize_scalar

    M, D, K, f, T = (float(v) for v in (M_d, D_d, K_d, tau, duration))
    if not all(math.isfinite(v) for v in (M, D, K, f, T)):
        raise ValueError("M_d, D_d, K_d, tau and duration must be finite")
    if min(M, D, K, T) <= 0:
        raise ValueError("M_d, D_d, K_d and duration must be > 0")
    A = np.array([[0.0, 1.0], [-K / M, -D / M]])
    lam, V = np.linalg.eig(A.astype(complex))
    Vi = np.linalg.inv(V)

    def flow(t, x0):              # e^{At} x0 for an array of times t (through A's eigenvalues)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return ((V[None, :, :] * np.exp(np.outer(t, lam))[:, None, :]) @ (Vi @ x0)).real

    x_ss = np.array([f / K, 0.0])
    x_T = x_ss - flow(T, x_ss)[0]

    def e_at(t):                  # exact: the forced response, then the free one
        t = np.atleast_1d(np.asarray(t, dtype=float))
        during = x_ss[0] - flow(np.minimum(t, T), x_ss)[:, 0]
        after = flow(np.maximum(t - T, 0.0), x_T)[:, 0]
        return np.where(t <= T, during, after)

    # the free motion decays; sample densely, then refine the largest |e| where ė = 0
    horizon = T + 12.0 * max(M / D, 2 * math.pi / math.sqrt(K / M))
    ts = np.linspace(0.0, horizon, 40001)
    es = np.abs(e_at(ts))
    k = int(np.argmax(es))
    best = minimize_scalar(lambda t: -abs(float(e_at(t)[0])),
                           bounds=(ts[max(k - 1, 0)], ts[min(k + 1, ts.size - 1)]),
                           method="bounded", options={"xatol": 1e-12})
    return float(max(es[k], -best.fun))
    # END SOLUTION
