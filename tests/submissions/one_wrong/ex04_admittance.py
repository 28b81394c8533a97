import numpy as np


def admittance_step(e, ed, tau_h, M_d, D_d, K_d, dt):
    e, ed, tau_h, M_d, D_d, K_d = (np.asarray(x, dtype=float)
                                     for x in (e, ed, tau_h, M_d, D_d, K_d))
    if e.ndim != 1 or any(x.shape != e.shape for x in (ed, tau_h, M_d, D_d, K_d)):
        raise ValueError("shapes")
    if not all(np.isfinite(x).all() for x in (e, ed, tau_h, M_d, D_d, K_d)):
        raise ValueError("not finite")
    if (M_d <= 0).any() or (K_d <= 0).any() or (D_d < 0).any() or not dt > 0:
        raise ValueError("parameters")
    ed_new = ed + dt / M_d * (tau_h - D_d * ed - K_d * e)
    return e + dt * ed_new, ed_new
