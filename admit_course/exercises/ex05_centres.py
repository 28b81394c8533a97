"""Exercise 05 (design): the fewest RBF centres for a stated accuracy (paper eqs. (20)–(21)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own function and
tolerance (``admit_course.grading.problems.my_problem("ex05_centres.fewest_centres")``).

The network must represent ``f(x) = sin(frequency · x) + curvature · x²`` on ``x ∈ [−1, 1]``.
With ``N`` centres spaced evenly on ``[−1, 1]`` (both ends included) and every width equal to
twice the spacing, ``b = 4/(N − 1)`` (eq. (21): ``S_j(x) = exp(−(x − c_j)²/b²)``), the best weights are the
least-squares fit on the 401 points ``numpy.linspace(−1, 1, 401)``. Return the smallest
``N >= 2`` whose fit has a largest error (on those points) ``<= tolerance``. More nodes cost
time in every control step (notebook 05 times it); fewer miss the accuracy.
"""
from __future__ import annotations

__all__ = ["fewest_centres"]


def fewest_centres(frequency, curvature, tolerance):
    """The smallest number of centres ``N`` (an int in ``[2, 200]``) meeting ``tolerance``.

    Raises
    ------
    ValueError
        If a value is not finite, ``tolerance <= 0``, or no ``N <= 200`` meets it.
    """
    # BEGIN SOLUTION
    import math

    import numpy as np

    w, c, tol = float(frequency), float(curvature), float(tolerance)
    if not all(math.isfinite(v) for v in (w, c, tol)) or tol <= 0:
        raise ValueError("frequency and curvature must be finite, tolerance finite and > 0")
    x = np.linspace(-1.0, 1.0, 401)
    f = np.sin(w * x) + c * x**2
    for n in range(2, 201):
        centres = np.linspace(-1.0, 1.0, n)
        b = 4.0 / (n - 1)
        S = np.exp(-((x[:, None] - centres[None, :]) / b) ** 2)
        W = np.linalg.lstsq(S, f, rcond=None)[0]
        if np.max(np.abs(S @ W - f)) <= tol:
            return n
    raise ValueError(f"no N <= 200 reaches the tolerance {tol}")
    # END SOLUTION
