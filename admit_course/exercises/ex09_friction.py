"""Exercise 09 (identify): the joint friction behind the observer's lag (notebook 09, section 3).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own arm's run
(``admit_course.grading.problems.my_problem("ex09_friction.fit_friction")``).

A momentum observer built on the nominal model reads everything the model does not explain as
external torque. On a run without contact that is model error only: joint friction
``F_v q̇ + F_c tanh(q̇/v_s)`` plus a constant ``b`` (an unknown load's weight, a bias). But the
observer does not report it as it is: its estimate ``r`` follows the torque through a first-order
lag of rate ``K`` (eq. (13) with the classic residual's gain ``K``, 1/s),

    ṙ = K (F_v q̇ + F_c tanh(q̇/v_s) + b − r),

so a fit of ``r`` itself returns the friction of a lagging copy of the joint, not the joint's. The
slower the observer and the faster the arm accelerates, the larger the error.

You get the run: the measured velocities ``qd`` and the observer's estimate ``residual``, sampled
every ``dt`` seconds, the smooth-sign scale ``v_s`` and the observer's rate ``observer_rate``. Find
the arm's own ``F_v``, ``F_c`` (both ``>= 0``: friction dissipates) and ``b``, per joint. The check
compares them with the plant's, and predicts the friction of another run with them.
"""
from __future__ import annotations

import numpy as np

__all__ = ["fit_friction"]


def fit_friction(qd, residual, v_s, dt, observer_rate):
    """The joint friction ``(F_v, F_c, b)`` per joint behind the observer's lagging ``residual``.

    Parameters
    ----------
    qd : (N, n) array_like
        Measured joint velocities, rad/s, one row every ``dt``.
    residual : (N, n) array_like
        The observer's estimate on that run, N m.
    v_s : float
        Velocity scale of the smooth sign, rad/s; > 0.
    dt : float
        Time between two samples, s; > 0.
    observer_rate : float
        The observer's rate ``K``, 1/s; > 0.

    Returns
    -------
    (F_v, F_c, b) : tuple of (n,) ndarray
        N m s/rad (>= 0), N m (>= 0), N m.

    Raises
    ------
    ValueError
        If the shapes differ or are not (N, n), a value is not finite, ``v_s``, ``dt`` or
        ``observer_rate`` is not > 0, or the run has fewer than 10 samples.
    """
    # BEGIN SOLUTION
    from scipy.optimize import lsq_linear

    qd, r = np.asarray(qd, dtype=float), np.asarray(residual, dtype=float)
    if not (qd.ndim == 2 and qd.shape == r.shape):
        raise ValueError(f"qd and residual must both be (N, n), got {qd.shape} and {r.shape}")
    if not np.isfinite(qd).all() or not np.isfinite(r).all():
        raise ValueError("qd and residual must hold finite numbers")
    for name, v in (("v_s", v_s), ("dt", dt), ("observer_rate", observer_rate)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be > 0, got {v}")
    if qd.shape[0] < 10:
        raise ValueError(f"the run has {qd.shape[0]} samples, needs >= 10")
    # undo the lag: the torque the observer follows is r + ṙ/K (ṙ by central differences; their
    # noise is white and enters only the regressand, so least squares averages it out)
    torque = r + np.gradient(r, float(dt), axis=0) / float(observer_rate)
    out = np.zeros((3, qd.shape[1]))
    for j in range(qd.shape[1]):
        v = qd[:, j]
        X = np.stack([v, np.tanh(v / v_s), np.ones(v.size)], axis=1)
        out[:, j] = lsq_linear(X, torque[:, j], bounds=([0.0, 0.0, -np.inf], [np.inf] * 3), tol=1e-12).x
    return out[0], out[1], out[2]
    # END SOLUTION
