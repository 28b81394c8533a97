"""Exercise 09 (identify): joint friction from the observer's residual (notebook 09, section 3).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

A momentum observer built on the nominal model reads everything the model does not explain as
external torque. On a run without contact that residual is model error only: joint friction
``F_v q̇ + F_c tanh(q̇/v_s)`` plus a constant (an unknown load's weight, a bias). Fitting it gives
the friction model the corrected observer subtracts (``CorrectedObserver(friction=...)``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["fit_friction"]


def fit_friction(qd, residual, v_s, min_speed=0.0):
    """Least-squares fit of ``residual ≈ F_v q̇ + F_c tanh(q̇/v_s) + b`` per joint, ``F_v, F_c >= 0``.

    Per joint ``j``, over the samples with ``|q̇_j| >= min_speed``: minimise
    ``Σ (F_v q̇ + F_c tanh(q̇/v_s) + b − residual)²`` subject to ``F_v >= 0``, ``F_c >= 0``
    (``b`` free). Friction dissipates: a negative coefficient is not a friction model, and
    clipping the unconstrained solution is not the constrained one.

    Parameters
    ----------
    qd : (N, n) array_like
        Measured joint velocities, rad/s.
    residual : (N, n) array_like
        The observer's estimate on that run, N m.
    v_s : float
        Velocity scale of the smooth sign, rad/s; > 0.
    min_speed : float
        Samples slower than this (rad/s) are left out; >= 0.

    Returns
    -------
    (F_v, F_c, b) : tuple of (n,) ndarray
        N m s/rad, N m, N m.

    Raises
    ------
    ValueError
        If the shapes differ or are not (N, n), a value is not finite, ``v_s <= 0``,
        ``min_speed < 0``, or a joint keeps fewer than 3 samples.
    """
    # BEGIN SOLUTION
    from scipy.optimize import lsq_linear

    qd = np.asarray(qd, dtype=float)
    residual = np.asarray(residual, dtype=float)
    if qd.ndim != 2 or qd.shape != residual.shape:
        raise ValueError(f"qd and residual must be (N, n) of one shape, got {qd.shape}, {residual.shape}")
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(residual))):
        raise ValueError("qd and residual must be finite")
    v_s, min_speed = float(v_s), float(min_speed)
    if not (np.isfinite(v_s) and v_s > 0):
        raise ValueError(f"v_s must be > 0, got {v_s}")
    if not (np.isfinite(min_speed) and min_speed >= 0):
        raise ValueError(f"min_speed must be >= 0, got {min_speed}")
    out = np.zeros((3, qd.shape[1]))
    for j in range(qd.shape[1]):
        keep = np.abs(qd[:, j]) >= min_speed
        if keep.sum() < 3:
            raise ValueError(f"joint {j} keeps {int(keep.sum())} samples, needs >= 3")
        v = qd[keep, j]
        X = np.column_stack([v, np.tanh(v / v_s), np.ones_like(v)])
        fit = lsq_linear(X, residual[keep, j], bounds=([0.0, 0.0, -np.inf], [np.inf] * 3),
                         tol=1e-12)
        out[:, j] = fit.x
    return out[0], out[1], out[2]
    # END SOLUTION
