"""The compiled step of :class:`~admit_course.estimation.corrections.LowPassEstimate`, private.

The same arithmetic as its readable line ``y + α (τ̂ − y)``, element by element in the same order
of operations, so that a step costs one call into compiled code; the tests hold the two equal bit
for bit.
"""
from __future__ import annotations

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernel below is decorated)


@njit(cache=True)
def _low_pass_into(out, y, alpha, x):  # pragma: no cover (compiled)
    """``out = y + α (x − y)``, all three (n,) float arrays of one length."""
    for i in range(y.shape[0]):
        out[i] = y[i] + alpha * (x[i] - y[i])


@njit(cache=True)
def _low_pass_step(y, alpha, x):  # pragma: no cover (compiled)
    """``y + α (x − y)``, both (n,) float arrays, as a new array (``None``: the lengths differ)."""
    n = y.shape[0]
    if x.shape[0] != n:
        return None
    out = np.empty(n)
    _low_pass_into(out, y, alpha, x)
    return out
