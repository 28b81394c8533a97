"""Exercise 10 (identify): what the regressor lacks — a two-link arm's torque, rotors included.

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own run
(``admit_course.grading.problems.my_problem("ex10_armature.predict_torque")``).

A two-link arm moves in a vertical plane: joint 1 at the origin, joint 2 at ``length`` along
link 1, both axes normal to the plane, ``q`` measured from the horizontal, gravity
``g = 9.81 m/s²`` downwards. Nothing of its links is known: not their masses, centres of mass
or inertias. Each joint also has viscous and Coulomb friction, ``F_v q̇ + F_c tanh(q̇ / v_s)``
(``v_s`` given), and each joint is driven by a motor through a gearbox, whose rotor adds its
reflected inertia ``I_a,k q̈_k`` to joint ``k``'s torque — a term the course's regressor of
notebook 10 does not have.

You get one excitation run without contact: ``q``, ``qd``, ``qdd`` (exact) and the joint torque
``tau`` (measured, with noise). Predict the torque the arm needs along another motion
``q_new``, ``qd_new``, ``qdd_new``. The check computes the plant's own torque along that motion
(independently, from the plant's parameters) and compares.
"""
from __future__ import annotations

__all__ = ["predict_torque"]


def predict_torque(q, qd, qdd, tau, q_new, qd_new, qdd_new, length, v_s):
    """The joint torques along ``(q_new, qd_new, qdd_new)``, N m.

    Parameters
    ----------
    q, qd, qdd : (N, 2) array_like
        The excitation run: joint angles (rad), velocities (rad/s), accelerations (rad/s²).
    tau : (N, 2) array_like
        The torque measured on that run, N m.
    q_new, qd_new, qdd_new : (M, 2) array_like
        The motion to predict the torque of.
    length : float
        Length of link 1 (joint 1 to joint 2), m, > 0.
    v_s : float
        Smooth-sign scale of the Coulomb friction, rad/s, > 0.

    Returns
    -------
    (M, 2) ndarray
        N m.

    Raises
    ------
    ValueError
        If an array is not (·, 2), the run's arrays differ in length or the new motion's do, a
        value is not finite, the run has fewer samples than there are unknowns to fit, or
        ``length`` or ``v_s`` is not > 0.
    """
    # BEGIN SOLUTION
    import numpy as np

    run = [np.asarray(v, dtype=float) for v in (q, qd, qdd, tau)]
    new = [np.asarray(v, dtype=float) for v in (q_new, qd_new, qdd_new)]
    for v in run + new:
        if v.ndim != 2 or v.shape[1] != 2:
            raise ValueError(f"every array must be (N, 2), got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError("the arrays must hold finite numbers")
    if len({v.shape for v in run}) != 1 or len({v.shape for v in new}) != 1:
        raise ValueError("q, qd, qdd, tau must have one length, and q_new, qd_new, qdd_new another")
    if not (np.isfinite(length) and length > 0 and np.isfinite(v_s) and v_s > 0):
        raise ValueError(f"length and v_s must be > 0, got {length}, {v_s}")
    g, l1 = 9.81, float(length)

    def regressor(q, qd, qdd):
        """(N, 2, 13): h_x1, h_y1, zz_1, m_2, h_x2, h_y2, zz_2 (notebook 10's columns), the rotors, the friction."""
        n = len(q)
        c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
        c12, s12 = np.cos(q.sum(axis=1)), np.sin(q.sum(axis=1))
        q2 = q[:, 1]
        c2, s2 = np.cos(q2), np.sin(q2)
        Y = np.zeros((n, 2, 13))
        Y[:, 0, 0], Y[:, 0, 1], Y[:, 0, 2] = g * c1, -g * s1, qdd[:, 0]                # h_x1, h_y1, zz_1
        Y[:, 0, 3] = l1 * (g * c1 + l1 * qdd[:, 0])                                   # m_2
        cor = 2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2
        Y[:, 0, 4] = g * c12 - l1 * cor * s2 + l1 * (2 * qdd[:, 0] + qdd[:, 1]) * c2  # h_x2
        Y[:, 1, 4] = g * c12 + l1 * qd[:, 0] ** 2 * s2 + l1 * qdd[:, 0] * c2
        Y[:, 0, 5] = -g * s12 - l1 * cor * c2 - l1 * (2 * qdd[:, 0] + qdd[:, 1]) * s2  # h_y2
        Y[:, 1, 5] = -g * s12 + l1 * qd[:, 0] ** 2 * c2 - l1 * qdd[:, 0] * s2
        Y[:, :, 6] = (qdd[:, 0] + qdd[:, 1])[:, None]                                 # zz_2
        for k in range(2):
            Y[:, k, 7 + k] = qdd[:, k]                  # the rotor: I_a,k qdd_k (I_a,1 merges with zz_1)
            Y[:, k, 9 + k] = qd[:, k]
            Y[:, k, 11 + k] = np.tanh(qd[:, k] / v_s)
        return Y

    Y = regressor(*run[:3])
    if Y.shape[0] * 2 < Y.shape[2]:
        raise ValueError(f"the run has {Y.shape[0]} samples: too few for {Y.shape[2]} unknowns")
    pi, *_ = np.linalg.lstsq(Y.reshape(-1, Y.shape[2]), run[3].reshape(-1), rcond=None)   # minimum norm
    return regressor(*new) @ pi
    # END SOLUTION
