"""Exercise 01: the geometry-vector angles of the teleoperation front end (paper §II-B).

Do not change the names, the inputs or the outputs of these functions: the notebook's
``check(...)`` cell and the instructor's grader call them by keyword.

Reference: C. Yang et al., "Force Sensorless Admittance Control for Teleoperation of
Uncertain Robot Manipulator Using Neural Networks", IEEE T-SMC, eqs. (1)–(3d).
"""
from __future__ import annotations

import numpy as np

__all__ = ["vector_angle", "plane_angle", "wrist_coefficients"]


def vector_angle(v1, v2):
    """Angle between two vectors by the vector-angle formula, eq. (2).

    Parameters
    ----------
    v1, v2 : (3,) array_like
        The two vectors (e.g. built from two skeleton points by eq. (1)), any length unit.

    Returns
    -------
    float
        The angle in rad, in ``[0, pi]``: ``arccos(v1 . v2 / (|v1| |v2|))``.

    Raises
    ------
    ValueError
        If a vector is not of shape (3,), is not finite, or has zero length (the angle is
        undefined).

    Notes
    -----
    Round-off can push the cosine slightly outside ``[-1, 1]``; clip it (or use the more
    accurate ``atan2(|v1 x v2|, v1 . v2)``, which is equal).
    """
    raise NotImplementedError("vector_angle: your solution goes here (see the docstring)")


def plane_angle(axis, a, b):
    """Signed angle between two planes through a common line (the paper's plane angles).

    The half-planes ``(axis, a)`` and ``(axis, b)`` share the line ``axis``; the angle is the
    rotation about ``axis`` (right-hand rule) that takes the first onto the second, i.e. the
    angle from ``a_⊥`` to ``b_⊥``, the components of ``a`` and ``b`` perpendicular to ``axis``:
    ``atan2(axiŝ · (a_⊥ × b_⊥), a_⊥ · b_⊥)``. Its sign carries meaning (which way the arm
    rolls), which ``arccos`` alone loses.

    Parameters
    ----------
    axis, a, b : (3,) array_like
        The common line and one vector in each plane.

    Returns
    -------
    float
        The angle, rad, in ``(-pi, pi]``; an answer differing by a multiple of ``2 pi`` (e.g.
        in ``[0, 2 pi)``) is accepted.

    Raises
    ------
    ValueError
        If an input is not a finite (3,) vector, ``axis`` has zero length, or ``a`` or ``b``
        is parallel to ``axis`` (``|sin| < 1e-9``: the plane is undefined).
    """
    raise NotImplementedError("plane_angle: your solution goes here (see the docstring)")


def wrist_coefficients(BI, BK, AB):
    """Coefficients ``k1, k2`` of the wrist construction, eqs. (3b)–(3d).

    The wrist vector ``X5 = k1 BI + k2 BK`` (eq. 3b) lies in the hand plane spanned by
    ``BI`` (wrist -> hand tip) and ``BK`` (wrist -> thumb), is perpendicular to the forearm
    ``AB`` (eq. 3c: ``X5 . AB = 0``) and has unit length (eq. 3d: ``|X5| = 1``).

    Parameters
    ----------
    BI, BK, AB : (3,) array_like
        The three vectors, m.

    Returns
    -------
    (k1, k2) : tuple of float
        One solution, 1/m. The two solutions differ only in sign, ``(k1, k2)`` and
        ``(-k1, -k2)``; either is accepted.

    Raises
    ------
    ValueError
        If an input is not a finite (3,) vector, or the solution is not unique (``AB``
        perpendicular to the hand plane, or ``BI`` parallel to ``BK``), up to a relative
        tolerance of 1e-9.
    """
    raise NotImplementedError("wrist_coefficients: your solution goes here (see the docstring)")
