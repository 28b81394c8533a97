import numpy as np


def gaussian_basis(z, centres, widths):
    z, c, w = (np.asarray(x, dtype=float) for x in (z, centres, widths))
    if z.ndim != 1 or c.shape != (w.size, z.size) or w.ndim != 1:
        raise ValueError("shapes")
    if not (np.isfinite(z).all() and np.isfinite(c).all() and np.isfinite(w).all()):
        raise ValueError("not finite")
    if (w <= 0).any():
        raise ValueError("widths")
    return np.array([np.exp(-np.dot(z - ci, z - ci) / wi**2) for ci, wi in zip(c, w)])


def weight_update(W, S, e_v, theta, gamma, dt):
    W, S, e_v = (np.asarray(x, dtype=float) for x in (W, S, e_v))
    if W.ndim != 2 or S.shape != (W.shape[0],) or e_v.shape != (W.shape[1],):
        raise ValueError("shapes")
    if min(theta, gamma, dt) <= 0:
        raise ValueError("gains")
    return (1 - dt * theta * gamma) * W - dt * theta * S[:, None] * e_v[None, :]
