import numpy as np


def desired_velocity(e_q, eta, rho, rho_dot, qd_d, k1):
    e_q, eta, qd_d, k1 = (np.asarray(x, dtype=float) for x in (e_q, eta, qd_d, k1))
    if e_q.ndim != 1 or eta.shape != e_q.shape or qd_d.shape != e_q.shape:
        raise ValueError("shapes")
    if not (np.isfinite(e_q).all() and np.isfinite(eta).all() and np.isfinite(qd_d).all()):
        raise ValueError("not finite")
    if not rho > 0 or (k1 <= 0).any():
        raise ValueError("rho, k1")
    return qd_d - k1 * rho * eta + rho_dot * e_q / rho
