import numpy as np


def momentum_input(tau, C, qd, G):
    tau, C, qd, G = (np.asarray(x, dtype=float) for x in (tau, C, qd, G))
    n = tau.size
    if tau.shape != (n,) or C.shape != (n, n) or qd.shape != (n,) or G.shape != (n,):
        raise ValueError("shapes")
    if not all(np.isfinite(x).all() for x in (tau, C, qd, G)):
        raise ValueError("not finite")
    return tau + np.einsum("ji,j->i", C, qd) - G
