"""Exercise 08: overshoot and settling time of a tracking error (paper §IV-B).

Do not change the name, the inputs or the outputs of this function: the notebook's
``check(...)`` cell and the instructor's grader call it by keyword.

The paper compares controllers by the overshoot (8.7 %, 10.9 %) and the settling time
(2.2 s, 1.47 s) of the joint tracking errors; this exercise fixes what those numbers mean.
"""
from __future__ import annotations

import numpy as np

__all__ = ["error_metrics"]


def error_metrics(t, e, band=0.05):
    """Overshoot (%) and settling time (s) of an error signal that should decay to 0.

    With ``e0 = e[0]``:

    - overshoot: how far the error crosses zero to the other side, relative to ``|e0|``:
      ``100 · max(0, max_k(−sign(e0) · e_k)) / |e0|``;
    - settling time: ``t[k] − t[0]`` for the smallest ``k`` such that
      ``|e_j| <= band · |e0|`` for every ``j >= k``; ``inf`` if the last sample is outside
      the band (documented, never a NaN).

    Parameters
    ----------
    t : (N,) array_like
        Strictly increasing times, s; ``N >= 2``.
    e : (N,) array_like
        Error samples, rad.
    band : float
        Relative settling band, ``0 < band < 1`` (default 5 %).

    Returns
    -------
    (overshoot_pct, settling_time_s) : tuple of float

    Raises
    ------
    ValueError
        If shapes differ, ``N < 2``, a value is not finite, ``t`` is not strictly
        increasing, ``e[0] == 0`` (no reference amplitude) or ``band`` is outside (0, 1).
    """
    raise NotImplementedError("error_metrics: your solution goes here (see the docstring)")
