"""Figures of the observer benchmark (``experiment observers``, notebook 03b).

Every function returns a :class:`matplotlib.figure.Figure`; a run is a
:class:`~admit_course.loop.simulate.SimResult` holding ``tau_ext`` and ``tau_hat__<observer>``.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["fig_scenario", "fig_tradeoff"]

DPI = 90


def fig_scenario(res, title: str = "", observers=None) -> Figure:
    """The true external torque of each joint and every observer's estimate over the run."""
    observers = observers or res.meta["observers"]
    joints = res.meta.get("active") or [f"joint {j + 1}" for j in range(res["tau_ext"].shape[1])]
    fig = Figure(figsize=(9, 2.6 * len(joints)), dpi=DPI, layout="constrained")
    axes = fig.subplots(len(joints), 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        ax.plot(res.t, res["tau_ext"][:, j], color="k", lw=2.0, label="true τ_ext")
        for i, name in enumerate(observers):
            ax.plot(res.t, res[f"tau_hat__{name}"][:, j], color=f"C{i}", lw=1.0, label=name)
        ax.set_ylabel(f"{joints[j]} torque (N m)")
        ax.grid(alpha=0.3)
    axes[0].legend(ncols=4, fontsize=8, loc="lower right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{res.meta.get('scenario', '')}: {title}" if title else res.meta.get("scenario", ""))
    return fig


def fig_tradeoff(omegas, noise_rms, rise_ms, label: str = "") -> Figure:
    """Bandwidth against noise: the estimate's noise (RMS, N m) and its rise time (ms) per ω."""
    fig = Figure(figsize=(7, 3.2), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    ax.plot(omegas, noise_rms, "o-", color="C0", label="noise in τ̂ (RMS, N m)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bandwidth ω (rad/s)")
    ax.set_ylabel("noise in τ̂ (N m)", color="C0")
    ax2 = ax.twinx()
    ax2.plot(omegas, rise_ms, "s--", color="C3", label="90 % rise time (ms)")
    ax2.set_yscale("log")
    ax2.set_ylabel("90 % rise time (ms)", color="C3")
    ax.grid(alpha=0.3, which="both")
    if label:
        ax.set_title(label)
    return fig
