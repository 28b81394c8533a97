import numpy as np


def error_metrics(t, e, band=0.05):
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    if t.ndim != 1 or t.size < 2 or e.shape != t.shape or not (np.diff(t) > 0).all():
        raise ValueError("t, e")
    if e[0] == 0 or not 0 < band < 1:
        raise ValueError("e[0], band")
    s = np.sign(e[0])
    over = max(0.0, -(s * e).min()) / abs(e[0]) * 100
    inside = np.abs(e) <= band * abs(e[0])
    settle = float("inf")
    for k in range(len(e) - 1, -1, -1):
        if not inside[k]:
            break
        settle = t[k] - t[0]
    return float(over), float(settle)
