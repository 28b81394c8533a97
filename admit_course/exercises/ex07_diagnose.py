"""Exercise 07 (diagnose): where and when a logged run left its funnel (eqs. (26)–(29)).

Do not change the name, the inputs or the output of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword, with your own log
(``admit_course.grading.problems.my_problem("ex07_diagnose.first_violation")``).

A three-joint run's log holds the times ``t`` and, per sample and joint, the tracking error
``e`` and the funnel's two bounds ``lo < 0 < hi``. The proof of notebook 07 holds only while
every error stays strictly inside its bounds; the transformed error of eq. (28) is undefined
from the first sample on or outside them. Find that sample: its time and its joint. A plot
tells you roughly; the check wants the sample.
"""
from __future__ import annotations

__all__ = ["first_violation"]


def first_violation(t, e, lo, hi):
    """``(time, joint)`` of the first sample with ``e <= lo`` or ``e >= hi`` on some joint.

    Parameters
    ----------
    t : (N,) array_like
        s, increasing.
    e, lo, hi : (N, n) array_like
        rad.

    Returns
    -------
    (float, int)
        The time (s) and the joint index (the smallest index if several leave at that sample);
        ``(nan, -1)`` if the run never leaves its funnel.

    Raises
    ------
    ValueError
        If the shapes disagree or a value is not finite.
    """
    # BEGIN SOLUTION
    import numpy as np

    t, e, lo, hi = (np.asarray(v, dtype=float) for v in (t, e, lo, hi))
    if t.ndim != 1 or e.ndim != 2 or e.shape != lo.shape or e.shape != hi.shape or e.shape[0] != t.size:
        raise ValueError("t must be (N,), e, lo and hi (N, n) of one shape")
    if not all(np.isfinite(v).all() for v in (t, e, lo, hi)):
        raise ValueError("t, e, lo and hi must be finite")
    out = (e <= lo) | (e >= hi)
    rows = np.nonzero(out.any(axis=1))[0]
    if rows.size == 0:
        return float("nan"), -1
    k = int(rows[0])
    return float(t[k]), int(np.nonzero(out[k])[0][0])
    # END SOLUTION
