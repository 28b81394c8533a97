"""Drivers: loops that call a student's step function, for checks that need a closed loop.

A case with ``driver="observer_run"`` does not call the exercise once per input: the grader
(or ``check`` in a notebook) calls ``observer_run(step, **inputs)``, which iterates ``step`` and
returns the whole trajectory, judged in the grader's process. In the grader, ``step`` sends
each call to the sandbox through the worker's protocol and gets back only the step's numbers:
the loop itself never runs in the student's process, so patching it changes nothing.

A driver is any ``f(step, **inputs)`` that calls ``step(**keyword arguments)`` with numbers
and arrays and returns numbers and arrays; a step that raises makes the driver raise.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DRIVERS", "observer_run"]


def observer_run(step, p, u, L1, L2, a_tau, dt):
    """Iterate ``step(p_hat, tau_hat, p, u, L1, L2, a_tau, dt)`` over measured ``p``, ``u`` (N, n).

    Starts from ``p̂ = p[0]``, ``τ̂ = 0``; returns ``τ̂`` at every sample, (N, n). Once ``τ̂`` stops
    being finite the rest of the trajectory is NaN (a diverging observer is judged as one).
    """
    p, u = np.asarray(p, dtype=float), np.asarray(u, dtype=float)
    N, n = p.shape
    out = np.full((N, n), np.nan)
    p_hat, tau_hat = p[0].copy(), np.zeros(n)
    out[0] = tau_hat
    for k in range(N - 1):
        res = step(p_hat=p_hat, tau_hat=tau_hat, p=p[k].copy(), u=u[k].copy(), L1=L1, L2=L2,
                   a_tau=a_tau, dt=dt)
        p_hat, tau_hat = (np.asarray(x, dtype=float).reshape(n) for x in res)
        if not (np.all(np.isfinite(p_hat)) and np.all(np.isfinite(tau_hat))):
            break
        out[k + 1] = tau_hat
    return out


DRIVERS = {"observer_run": observer_run}
