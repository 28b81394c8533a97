"""Sample submission (all correct, written differently from the reference)."""
import numpy as np


def _vec(name, v):
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name}: need a finite 3-vector")
    return v


def vector_angle(v1, v2):
    a, b = _vec("v1", v1), _vec("v2", v2)
    if not np.linalg.norm(a) or not np.linalg.norm(b):
        raise ValueError("zero vector")
    c = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def wrist_coefficients(BI, BK, AB):
    bi, bk, ab = _vec("BI", BI), _vec("BK", BK), _vec("AB", AB)
    # the other sign of the solution: accepted
    k = np.array([-(bk @ ab), bi @ ab])
    x = k[0] * bi + k[1] * bk
    if np.linalg.norm(x) <= 1e-9 * np.linalg.norm(bi) * np.linalg.norm(bk) * np.linalg.norm(ab):
        raise ValueError("not unique")
    k = k / np.linalg.norm(x)
    return float(k[0]), float(k[1])
