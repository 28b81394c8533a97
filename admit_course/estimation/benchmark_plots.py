"""Figures of the observer benchmark (``experiment observers``, notebook 03b).

Every function returns a :class:`matplotlib.figure.Figure`; a run is a
:class:`~admit_course.loop.simulate.SimResult` holding ``tau_ext`` and ``tau_hat__<observer>``.
"""
from __future__ import annotations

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


def fig_tradeoff(omegas, curves: dict, title: str = "") -> Figure:
    """Bandwidth against noise: per observer (``curves[name] = (noise_rms, rise_ms)``), the noise its
    estimate passes (RMS, N m; left) and its 90 % rise time (ms; right) at each bandwidth ω (rad/s)."""
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(9, 3.4), dpi=DPI, layout="constrained")
    ax_noise, ax_rise = fig.subplots(1, 2, sharex=True)
    for i, (name, (noise_rms, rise_ms)) in enumerate(curves.items()):
        ax_noise.plot(omegas, noise_rms, "o-", color=f"C{i}", label=name)
        ax_rise.plot(omegas, rise_ms, "s--", color=f"C{i}", label=name)
    for ax, label in ((ax_noise, "noise in τ̂, no contact (N m RMS)"), (ax_rise, "90 % rise time (ms)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(list(omegas))
        ax.set_xticklabels([f"{w:g}" for w in omegas])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("bandwidth ω (rad/s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
