"""Exercise 02 (identify): the payload a pendulum carries, from one run (paper eqs. (4)–(5)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own run
(``admit_course.grading.problems.my_problem("ex02_payload.payload_mass")``).

One joint swings a link (mass ``link_mass``, centre of mass ``link_com`` from the axis, inertia
``link_inertia`` about the axis) carrying an unknown point payload ``m_p`` at ``length``; ``q``
is measured from hanging, gravity ``g = 9.81 m/s²``, viscous friction ``damping``:

    (I_l + m_p L²) q̈ = τ − β q̇ − g (m_l c + m_p L) sin q.

You get the run: times ``t``, positions ``q``, velocities ``qd`` and the applied torque ``tau``
(no accelerations: differentiating a measured velocity amplifies its noise). Find ``m_p``. The
check simulates the pendulum with your mass under the same torque and compares the motion with
the run (and with a second run of the same plant that you do not see).
"""
from __future__ import annotations

__all__ = ["payload_mass"]


def payload_mass(t, q, qd, tau, link_mass, link_com, link_inertia, length, damping):
    """The payload mass ``m_p``, kg.

    Parameters
    ----------
    t, q, qd, tau : (N,) array_like
        Sample times (s, increasing), joint angle (rad), velocity (rad/s), torque (N m).
    link_mass, link_com, link_inertia, length, damping : float
        kg, m, kg m² (about the axis), m, N m s/rad (module docstring).

    Returns
    -------
    float
        kg.

    Raises
    ------
    ValueError
        If the arrays differ in length, hold fewer than 3 samples or a non-finite value, or
        ``t`` is not increasing.
    """
    # BEGIN SOLUTION
    import numpy as np
    from scipy.integrate import cumulative_trapezoid

    t, q, qd, tau = (np.asarray(v, dtype=float) for v in (t, q, qd, tau))
    if not (t.ndim == q.ndim == qd.ndim == tau.ndim == 1 and t.size == q.size == qd.size == tau.size):
        raise ValueError("t, q, qd and tau must be 1-D arrays of one length")
    if t.size < 3 or not all(np.isfinite(v).all() for v in (t, q, qd, tau)):
        raise ValueError("the run needs at least 3 finite samples")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t must be increasing")
    g = 9.81
    # the momentum p = J qd (eq. 5) changes by the integral of the net torque (eq. 4, one joint):
    # J (qd − qd0) = ∫τ − β (q − q0) − g (m_l c + m_p L) ∫sin q, linear in m_p through J too
    S = cumulative_trapezoid(np.sin(q), t, initial=0.0)
    Tq = cumulative_trapezoid(tau, t, initial=0.0)
    dqd, dq = qd - qd[0], q - q[0]
    a = length**2 * dqd + g * length * S                # coefficient of m_p
    b = Tq - damping * dq - g * link_mass * link_com * S - link_inertia * dqd
    return float(np.dot(a, b) / np.dot(a, a))
    # END SOLUTION
