"""Exercise 04 (design): an admittance with a given stiffness and settling time (paper §II-D).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

The mass–damper–spring ``M_d δ̈ + D_d δ̇ + K_d δ = τ_h`` of eq. (19) yields ``1/K_d`` rad per N m
once a push has lasted; how it gets there — how heavy and how viscous the arm feels — is set by
``M_d`` and ``D_d``. A designer specifies the stiffness, the damping ratio and how fast the bend
should settle; you turn that into ``M_d`` and ``D_d``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["design_admittance"]


def design_admittance(K_d, settling_time, zeta=1.0):
    """Virtual inertia and damping for stiffness ``K_d``, damping ratio ``ζ`` and settling time.

    For a constant push ``τ_h`` (from rest) the bend ``δ(t)`` must enter, and stay in, the band
    ``|e − τ_h/K_d| <= 0.05 |τ_h/K_d|`` exactly at ``t = settling_time`` (the 5 % settling time
    of the continuous-time step response), with damping ratio ``ζ = D_d / (2 √(K_d M_d))``.

    Hint: with ``ω_n = √(K_d/M_d)`` the step response is a function of ``ω_n t`` and ``ζ`` only,
    so the settling time is ``c(ζ)/ω_n``; find ``c(ζ)`` numerically (``c(1) ≈ 4.744``; for
    ``ζ < 1`` the last exit from the band may be a peak of the oscillation, not the envelope).

    Parameters
    ----------
    K_d : float
        Stiffness, N m/rad; > 0.
    settling_time : float
        5 % settling time, s; > 0.
    zeta : float
        Damping ratio, ``0.3 <= ζ <= 3``.

    Returns
    -------
    (M_d, D_d) : tuple of float
        kg m² and N m s/rad.

    Raises
    ------
    ValueError
        If a value is not finite, ``K_d <= 0``, ``settling_time <= 0`` or ``ζ`` is outside
        ``[0.3, 3]``.
    """
    # BEGIN SOLUTION
    from scipy.optimize import brentq

    K_d, ts, z = float(K_d), float(settling_time), float(zeta)
    for name, v in (("K_d", K_d), ("settling_time", ts), ("zeta", z)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v}")
    if K_d <= 0:
        raise ValueError(f"K_d must be > 0, got {K_d}")
    if ts <= 0:
        raise ValueError(f"settling_time must be > 0, got {ts}")
    if not 0.3 <= z <= 3.0:
        raise ValueError(f"zeta must be in [0.3, 3], got {z}")

    def y(x):  # unit step response at omega_n t = x (x scalar or array)
        x = np.asarray(x, dtype=float)
        if z < 1:
            wd = math.sqrt(1 - z * z)
            return 1 - np.exp(-z * x) * (np.cos(wd * x) + z / wd * np.sin(wd * x))
        if z == 1:
            return 1 - np.exp(-x) * (1 + x)
        s = math.sqrt(z * z - 1)
        r1, r2 = -z + s, -z - s
        return 1 + (r2 * np.exp(r1 * x) - r1 * np.exp(r2 * x)) / (r1 - r2)

    # the last exit from the 5 % band, on a dense grid, then refined
    xs = np.linspace(0.0, 40.0 * max(z, 1.0 / z), 40001)
    k = int(np.nonzero(np.abs(y(xs) - 1.0) > 0.05)[0][-1])
    c = brentq(lambda x: abs(float(y(x)) - 1.0) - 0.05, xs[k], xs[k + 1], xtol=1e-14)
    wn = c / ts
    M_d = K_d / wn**2
    D_d = 2.0 * z * math.sqrt(K_d * M_d)
    return M_d, D_d
    # END SOLUTION
