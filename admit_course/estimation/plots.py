"""Figures of the observer and admittance topic (notebooks 02, 03, 04, 09; Experiment C).

Every function returns a :class:`matplotlib.figure.Figure` (no ``plt.show()``); results are
:class:`admit_course.loop.simulate.SimResult` objects keyed by a label (e.g. ``"riccati"``,
``"baseline"``). Figures 14–17 regenerate the paper's Figs. 14–17 of §IV-C.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from admit_course.drawing import tight_layout

__all__ = [
    "fig_modified_trajectory",
    "fig_tracking",
    "fig_tracking_error",
    "fig_torque_estimate",
    "fig_estimate_zoom",
    "fig_responses",
    "fig_bode",
    "fig_momentum_prediction",
]

_STYLES = {"riccati": dict(color="C0"), "baseline": dict(color="C3", ls="--")}
DPI = 90


def _joint_names(res) -> list[str]:
    return list(res.meta.get("active", [])) or [f"joint {j + 1}" for j in range(res["q"].shape[1])]


def _axes(n: int, title: str, height: float = 2.4):
    fig = Figure(figsize=(8, height * n), dpi=DPI)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


def _shade(ax, res):
    for f in res.meta.get("forces", []):
        t_end = f["t_end"] if f["t_end"] is not None else res.t[-1]
        ax.axvspan(f["t_start"], t_end, color="0.9", zorder=0)


def _per_joint(results: dict, title: str, unit: str, draw, **legend):
    """One axis per joint, shaded while a force acts; ``draw(ax, j, first)`` plots joint ``j``."""
    first = next(iter(results.values()))
    names = _joint_names(first)
    fig, axes = _axes(len(names), title)
    for j, ax in enumerate(axes):
        _shade(ax, first)
        draw(ax, j, first)
        ax.set_ylabel(f"{names[j]} ({unit})")
        ax.legend(loc="best", fontsize=8, **legend)
    axes[-1].set_xlabel("t (s)")
    tight_layout(fig)
    return fig


def fig_modified_trajectory(results: dict):
    """Fig. 14: desired ``q_d`` and modified ``q_r`` per joint (shaded: force on)."""

    def draw(ax, j, first):
        ax.plot(first.t, first["q_d"][:, j], color="k", lw=1.0, label="$q_d$")
        for label, res in results.items():
            ax.plot(res.t, res["q_r"][:, j], lw=1.2, label=f"$q_r$ ({label})", **_STYLES.get(label, {}))

    return _per_joint(results, "Fig. 14 — modified trajectory $q_r$ and desired trajectory $q_d$", "rad", draw)


def fig_tracking(results: dict):
    """Fig. 15: tracking of the modified trajectory, ``q`` against ``q_r``."""

    def draw(ax, j, first):
        for label, res in results.items():
            st = _STYLES.get(label, {})
            ax.plot(res.t, res["q_r"][:, j], lw=2.0, alpha=0.35, color=st.get("color"), label=f"$q_r$ ({label})")
            ax.plot(res.t, res["q"][:, j], lw=1.0, label=f"$q$ ({label})", **st)

    return _per_joint(results, "Fig. 15 — tracking performance under admittance control", "rad", draw, ncol=2)


def fig_tracking_error(results: dict):
    """Fig. 16: tracking error ``q − q_r`` under admittance control."""

    def draw(ax, j, first):
        for label, res in results.items():
            ax.plot(res.t, res["q"][:, j] - res["q_r"][:, j], lw=1.0, label=label, **_STYLES.get(label, {}))
        ax.axhline(0.0, color="k", lw=0.5)

    return _per_joint(results, "Fig. 16 — tracking error $q - q_r$ under admittance control", "rad", draw)


def fig_torque_estimate(results: dict, title: str = "Fig. 17 — estimation of the external torque"):
    """Fig. 17: true ``τ_ext`` (sign of eq. (4)) and each observer's estimate."""

    def draw(ax, j, first):
        for label, res in reversed(list(results.items())):  # the first (ours) drawn on top
            ax.plot(res.t, res["tau_ext_hat"][:, j], lw=0.9, label=r"$\hat\tau_{ext}$ " + f"({label})", **_STYLES.get(label, {}))
        ax.plot(first.t, first["tau_ext"][:, j], color="k", lw=1.0, ls=":", label=r"true $\tau_{ext}$")

    return _per_joint(results, title, "N m", draw)


def fig_estimate_zoom(results: dict, t_on: float, width: float = 0.12, joint: int = 1):
    """The estimate around the force step (rise time), with the 90 % level of the true torque."""
    fig = Figure(figsize=(7, 3.2), dpi=DPI)
    ax = fig.subplots()
    first = next(iter(results.values()))
    m = first.window(t_on - 0.2 * width, t_on + width)
    for label, res in results.items():
        ax.plot(res.t[m] - t_on, res["tau_ext_hat"][m, joint], lw=1.2, label=label, **_STYLES.get(label, {}))
    ax.plot(first.t[m] - t_on, first["tau_ext"][m, joint], color="k", ls=":", label=r"true $\tau_{ext}$")
    ax.plot(first.t[m] - t_on, 0.9 * first["tau_ext"][m, joint], color="0.5", lw=0.8, label="90 % of true")
    ax.axvline(0.05, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel(f"t − {t_on:g} s (s)")
    ax.set_ylabel(f"{_joint_names(first)[joint]} (N m)")
    ax.set_title("Estimate after the force steps on (dashed line: 50 ms)")
    ax.legend(fontsize=8)
    tight_layout(fig)
    return fig


def fig_responses(t, curves: dict, title: str, ylabel: str, reference=None):
    """Time responses: ``curves`` maps a label to ``y`` (len(t),) or to ``(t, y)``."""
    fig = Figure(figsize=(7, 3.4), dpi=DPI)
    ax = fig.subplots()
    for label, y in curves.items():
        tt, yy = (y if isinstance(y, tuple) else (t, y))
        ax.plot(tt, yy, lw=1.2, label=label)
    if reference is not None:
        ax.plot(t, reference, color="k", ls=":", lw=1.0, label="true")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    tight_layout(fig)
    return fig


def fig_bode(systems: dict, omega=None, title: str = "Bode magnitude"):
    """Magnitude (dB) and phase of python-control LTI systems keyed by label."""
    import control

    omega = np.logspace(0, 4, 400) if omega is None else omega
    fig = Figure(figsize=(7, 4.6), dpi=DPI)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for label, sys in systems.items():
        resp = control.frequency_response(sys, omega)
        mag, phase = np.squeeze(resp.magnitude), np.squeeze(resp.phase)
        a1.semilogx(omega, 20 * np.log10(mag), label=label)
        a2.semilogx(omega, np.degrees(phase), label=label)
    a1.set_ylabel("|G| (dB)")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("ω (rad/s)")
    a1.set_title(title)
    a1.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
    tight_layout(fig)
    return fig


def fig_momentum_prediction(t, p, p_pred, joint_names):
    """The measured momentum ``p = M q̇`` against its prediction ``p(0) + ∫u dt`` (eq. (9)), one panel per joint.

    ``t`` (N,), ``p`` and ``p_pred`` (N, n) in kg m²/s, ``joint_names`` n labels (notebook 02, section 4).
    """
    p, p_pred = np.asarray(p), np.asarray(p_pred)
    fig = Figure(figsize=(8, 4.2), dpi=DPI)
    axes = np.atleast_1d(fig.subplots(p.shape[1], 1, sharex=True))
    for j, ax in enumerate(axes):
        ax.plot(t, p[:, j], label="$p = M\\dot q$ (measured)")
        ax.plot(t, p_pred[:, j], "--", label="$p(0) + \\int u\\,dt$, eq. (9)")
        ax.set_ylabel(f"{joint_names[j]} (kg m²/s)")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Generalized momentum predicted without accelerations (no external force)")
    tight_layout(fig)
    return fig
