"""Exercise 01 (predict): how much a Kinect's jitter shakes an arm angle (paper eq. (2)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own problem
(``admit_course.grading.problems.my_problem("ex01_noise.angle_jitter")``).

The elbow angle is the vector angle of eq. (2) between ``B − A`` (elbow to shoulder, length
``length_a``) and ``C − A`` (elbow to wrist, ``length_b``), at the true angle ``angle``. The
sensor adds independent Gaussian noise of standard deviation ``sigma`` to each coordinate of
each of the three points A, B, C. Predict the standard deviation of the measured angle before
measuring it: linearise eq. (2) (how far does the angle move when one end of one segment moves
by a small amount perpendicular to it? what does the shared point A do to both segments?).
"""
from __future__ import annotations

__all__ = ["angle_jitter"]


def angle_jitter(length_a, length_b, angle, sigma):
    """Predicted standard deviation of the measured elbow angle, rad.

    Parameters
    ----------
    length_a, length_b : float
        Segment lengths ``|B − A|``, ``|C − A|``, m; > 0.
    angle : float
        True angle between the segments, rad, in ``(0, π)``.
    sigma : float
        Per-coordinate jitter of each point, m; ``>= 0`` and small against the lengths.

    Returns
    -------
    float
        Standard deviation of the angle, rad (first order in ``sigma``).

    Raises
    ------
    ValueError
        If a length is not > 0, ``angle`` is outside ``(0, π)`` or ``sigma < 0`` (or a value is
        not finite).
    """
    # BEGIN SOLUTION
    import math

    a, b, th, s = (float(v) for v in (length_a, length_b, angle, sigma))
    if not all(math.isfinite(v) for v in (a, b, th, s)):
        raise ValueError("length_a, length_b, angle and sigma must be finite")
    if a <= 0 or b <= 0:
        raise ValueError(f"length_a and length_b must be > 0, got {a}, {b}")
    if not 0.0 < th < math.pi:
        raise ValueError(f"angle must be in (0, pi), got {th}")
    if s < 0:
        raise ValueError(f"sigma must be >= 0, got {s}")
    # dθ = g_u·δB + g_v·δC − (g_u + g_v)·δA, |g_u| = 1/a, |g_v| = 1/b, g_u·g_v = −cos θ/(ab);
    # only the in-plane perpendicular components count, each with variance σ²
    var = s * s * (2.0 / a**2 + 2.0 / b**2 - 2.0 * math.cos(th) / (a * b))
    return math.sqrt(var)
    # END SOLUTION
