import numpy as np


def performance_bound(t, rho0, rho_inf, p):
    t = np.asarray(t, dtype=float)
    if not (0 < rho_inf < rho0) or not p > 0 or (t < 0).any() or not np.isfinite(t).all():
        raise ValueError("bad parameters")
    return rho_inf + (rho0 - rho_inf) * np.exp(-p * t)


def transformed_error(e, rho, sigma, positive):
    e, rho = np.asarray(e, dtype=float), np.asarray(rho, dtype=float)
    if not sigma > 0 or (rho <= 0).any():
        raise ValueError("sigma, rho")
    x = e / rho
    if positive:
        if ((x <= -sigma) | (x >= 1)).any():
            raise ValueError("outside the funnel")
        return np.log(x + sigma) - np.log(1 - x) - np.log(sigma)
    if ((x <= -1) | (x >= sigma)).any():
        raise ValueError("outside the funnel")
    return np.log1p(x) - np.log(sigma - x) + np.log(sigma)
