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


def plane_angle(axis, a, b):
    u, a, b = _vec("axis", axis), _vec("a", a), _vec("b", b)
    if not np.linalg.norm(u):
        raise ValueError("zero axis")
    u = u / np.linalg.norm(u)
    ap, bp = a - (a @ u) * u, b - (b @ u) * u
    if np.linalg.norm(ap) < 1e-9 * np.linalg.norm(a) or np.linalg.norm(bp) < 1e-9 * np.linalg.norm(b):
        raise ValueError("a vector along the axis: no plane")
    ang = np.arctan2(np.dot(u, np.cross(ap, bp)), np.dot(ap, bp))
    return float(ang % (2 * np.pi))   # in [0, 2 pi): equivalent to (-pi, pi], accepted


def wrist_coefficients(BI, BK, AB):
    bi, bk, ab = _vec("BI", BI), _vec("BK", BK), _vec("AB", AB)
    # the other sign of the solution: accepted
    k = np.array([-(bk @ ab), bi @ ab])
    x = k[0] * bi + k[1] * bk
    if np.linalg.norm(x) <= 1e-9 * np.linalg.norm(bi) * np.linalg.norm(bk) * np.linalg.norm(ab):
        raise ValueError("not unique")
    k = k / np.linalg.norm(x)
    return float(k[0]), float(k[1])
