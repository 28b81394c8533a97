"""Exercise 04: one step of the mass–damper–spring admittance (paper §II-D, eq. 19).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

The paper's static model ``K_d (q_r − q_d) = τ̂_ext`` is the limit ``M_d, D_d → 0`` of
``M_d δ̈ + D_d δ̇ + K_d δ = τ_h`` with the bend ``δ = q_r − q_d``, integrated here by one
semi-implicit (symplectic) Euler step. The driving torque is ``τ_h = −τ̂_ext``: with eq. (4)'s
sign (``M q̈ + C q̇ + G + τ_ext = τ``) the printed ``+τ̂_ext`` would move the arm *against* a
push (the course's erratum E4.1, notebook 04); the course's
``admit_course.admittance.models.MassDamperSpringAdmittance`` uses the same convention.
"""
from __future__ import annotations

import numpy as np

__all__ = ["admittance_step"]


def admittance_step(e, ed, tau_h, M_d, D_d, K_d, dt):
    """Advance the admittance ``M_d δ̈ + D_d δ̇ + K_d δ = τ_h`` by one step ``dt``.

    Semi-implicit Euler, per joint (all arrays element-wise)::

        ë      = (τ_h − D_d ė − K_d e) / M_d
        ė_next = ė + dt · ë
        e_next = e + dt · ė_next

    Parameters
    ----------
    e, ed : (n,) array_like
        The bend ``δ = q_r − q_d`` (rad) and its rate (rad/s), as ``e`` and ``ed`` (the frozen names).
    tau_h : (n,) array_like
        Driving torque ``τ_h = −τ̂_ext`` (the estimated external torque with the sign of
        the force the operator applies), N m.
    M_d, D_d, K_d : (n,) array_like
        Desired inertia (> 0, kg m²), damping (>= 0, N m s/rad), stiffness (> 0, N m/rad).
    dt : float
        Time step, s; > 0.

    Returns
    -------
    (e_next, ed_next) : tuple of (n,) ndarray
        The modification and its rate after the step.

    Raises
    ------
    ValueError
        If shapes differ, a value is not finite, ``M_d <= 0``, ``D_d < 0``, ``K_d <= 0`` or
        ``dt <= 0``.
    """
    # BEGIN SOLUTION
    arrs = {}
    for name, v in (("e", e), ("ed", ed), ("tau_h", tau_h), ("M_d", M_d),
                    ("D_d", D_d), ("K_d", K_d)):
        v = np.asarray(v, dtype=float)
        if v.ndim != 1:
            raise ValueError(f"{name} must have shape (n,), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite")
        arrs[name] = v
    shapes = {v.shape for v in arrs.values()}
    if len(shapes) != 1:
        raise ValueError(f"e, ed, tau_h, M_d, D_d, K_d must share one shape, got {shapes}")
    if np.any(arrs["M_d"] <= 0):
        raise ValueError("M_d must be > 0")
    if np.any(arrs["D_d"] < 0):
        raise ValueError("D_d must be >= 0")
    if np.any(arrs["K_d"] <= 0):
        raise ValueError("K_d must be > 0")
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    # M_d edd + D_d ed + K_d e = tau_h  (eq. 19 with inertia and damping, tau_h = -tau_ext_hat)
    edd = (arrs["tau_h"] - arrs["D_d"] * arrs["ed"] - arrs["K_d"] * arrs["e"]) / arrs["M_d"]
    ed_next = arrs["ed"] + dt * edd
    e_next = arrs["e"] + dt * ed_next
    return e_next, ed_next
    # END SOLUTION
