"""The one argument checker of the package: name, shape and finiteness, one exception style.

Every block checks what it is given the same way, so every message reads the same:
``"q must have shape (2,), got (3,)"``, ``"q contains non-finite values: [nan 0.]"``, each
optionally followed by where it happened (``" at step 12 (t = 0.012 s)"``). The exception is
:class:`ArgumentError`, a ``ValueError``, or a subclass a module passes (e.g. its own
``ObserverError``), so callers can catch either.

>>> vector([0.1, 0.2], 2, "q")
array([0.1, 0.2])
>>> vector([0.1, float("nan")], 2, "q")  # doctest: +IGNORE_EXCEPTION_DETAIL
Traceback (most recent call last):
...
admit_course.checks.ArgumentError: q contains non-finite values: [0.1 nan]
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["ArgumentError", "vector", "array", "finite_vectors"]


class ArgumentError(ValueError):
    """An argument of the wrong shape or with non-finite values."""


def array(x, shape: tuple, name: str, *, where: str = "", error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` as a float array of exactly ``shape``, all finite, or ``error`` naming ``name``.

    ``where`` (e.g. ``"at step 3 (t = 0.003 s)"``) is appended to the message.
    """
    suffix = f" {where}" if where else ""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be numbers of shape {tuple(shape)}, got {x!r}{suffix}") from None
    if a.shape != tuple(shape):
        raise error(f"{name} must have shape {tuple(shape)}, got {a.shape}{suffix}")
    if not np.all(np.isfinite(a)):
        raise error(f"{name} contains non-finite values: {a}{suffix}")
    return a


def vector(x, n: int, name: str, *, where: str = "", error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` as a finite float vector of shape ``(n,)`` (see :func:`array`)."""
    return array(x, (n,), name, where=where, error=error)


def finite_vectors(xs, n: int) -> bool:
    """A quick test for a hot path: every item of ``xs`` is a float64 ndarray of shape ``(n,)``
    and all their values are finite. ``False`` means: call :func:`vector` on each, which
    converts a well-formed sequence or raises the full message."""
    total = 0.0
    shape = (n,)
    for x in xs:
        if type(x) is not np.ndarray or x.shape != shape or x.dtype != np.float64:
            return False
        total += sum(x.tolist())
    return math.isfinite(total)
