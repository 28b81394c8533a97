"""Figures of the teleoperation front end (notebook 01, §IV-A of [1]). Each returns a Figure.

Agg-safe (no ``plt.show``); the notebook displays them.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from admit_course.drawing import tight_layout
from admit_course.teleop.geometry import ANGLE_NAMES, ARM_POINTS
from admit_course.teleop.skeleton import JOINT_INDEX
from admit_course.robot.urdf import ARM_JOINTS

__all__ = ["plot_skeleton", "plot_angles", "plot_elbow", "plot_filter", "plot_tuning", "plot_baxter_targets",
           "plot_capstone"]

_BONES = [("SpineBase", "SpineMid"), ("SpineMid", "SpineShoulder"), ("SpineShoulder", "Neck"), ("Neck", "Head"),
          ("SpineShoulder", "ShoulderLeft"), ("SpineShoulder", "ShoulderRight"),
          ("SpineBase", "HipLeft"), ("SpineBase", "HipRight"), ("HipLeft", "KneeLeft"), ("HipRight", "KneeRight"),
          ("KneeLeft", "AnkleLeft"), ("KneeRight", "AnkleRight"), ("AnkleLeft", "FootLeft"), ("AnkleRight", "FootRight")]
for _s in ("Left", "Right"):
    _BONES += [(f"Shoulder{_s}", f"Elbow{_s}"), (f"Elbow{_s}", f"Wrist{_s}"), (f"Wrist{_s}", f"Hand{_s}"),
               (f"Hand{_s}", f"HandTip{_s}"), (f"Wrist{_s}", f"Thumb{_s}")]


def plot_skeleton(positions, side: str = "right", title: str = "", dpi: int = 80) -> Figure:
    """One frame ``(25, 3)`` seen from the sensor (x-y) and from above (x-z), with the points
    O, E, A, B, D, I, K of Fig. 3 labelled."""
    P = np.asarray(positions, float)
    fig = Figure(figsize=(9, 4.2), dpi=dpi)
    axes = fig.subplots(1, 2)
    for ax, (i, j, lab) in zip(axes, ((0, 1, "front (camera x, y)"), (0, 2, "top (camera x, z)"))):
        for a, b in _BONES:
            pa, pb = P[JOINT_INDEX[a]], P[JOINT_INDEX[b]]
            ax.plot([pa[i], pb[i]], [pa[j], pb[j]], color="0.6", lw=1.5)
        ax.plot(P[:, i], P[:, j], ".", color="0.3")
        for c, name in ARM_POINTS[side].items():
            p = P[JOINT_INDEX[name]]
            ax.plot(p[i], p[j], "o", color="C3", ms=5)
            ax.annotate(f"{c}", (p[i], p[j]), xytext=(4, 4), textcoords="offset points", color="C3", fontsize=11, weight="bold")
        ax.set_aspect("equal", adjustable="datalim")
        ax.invert_xaxis()  # as the sensor sees it: camera +x to the left
        ax.set_xlabel(f"camera {'xyz'[i]} (m)")
        ax.set_ylabel(f"camera {'xyz'[j]} (m)")
        ax.set_title(lab, fontsize=10)
    fig.suptitle(title or f"Fig. 3 points on the Kinect skeleton ({side} arm)")
    tight_layout(fig)
    return fig


def plot_angles(t, q, truth=None, t_truth=None, filtered=None, t_filtered=None, title: str = "",
                frames: bool = True, dpi: int = 80) -> Figure:
    """The seven angles over a recording, one panel each (Fig. 8 of [1]: angle vs frame).

    ``q`` (T, 7) raw per-frame angles (rad); optional ``truth`` and ``filtered`` (with their own
    times). With ``frames`` the x axis is the frame index, as in the paper.
    """
    t = np.asarray(t, float)
    fig = Figure(figsize=(10, 7), dpi=dpi)
    axes = fig.subplots(4, 2, sharex=True).ravel()
    x = np.arange(t.size) if frames else t
    rate = (t.size - 1) / (t[-1] - t[0]) if t.size > 1 else 1.0
    conv = (lambda tt: (np.asarray(tt) - t[0]) * rate) if frames else (lambda tt: np.asarray(tt))
    for i, name in enumerate(ANGLE_NAMES):
        ax = axes[i]
        ax.plot(x, np.degrees(q[:, i]), ".", ms=2.5, color="C0", label="geometry (raw)")
        if filtered is not None:
            ax.plot(conv(t_filtered), np.degrees(filtered[:, i]), color="C1", lw=1.2, label="filtered")
        if truth is not None:
            ax.plot(conv(t_truth if t_truth is not None else t), np.degrees(truth[:, i]), "k--", lw=1, label="truth")
        ax.set_ylabel(f"{name}\n(deg)", fontsize=8)
        ax.tick_params(labelsize=8)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].axis("off")
    axes[-2].set_xlabel("frame" if frames else "t (s)")
    axes[-3].set_xlabel("frame" if frames else "t (s)")
    fig.suptitle(title)
    tight_layout(fig)
    return fig


def plot_elbow(t, elbow, t_truth=None, truth=None, t_f=None, filtered=None, title: str = "", dpi: int = 80) -> Figure:
    """Fig. 9 of [1]: the elbow pitch (deg) over time, raw per-frame, filtered and true."""
    fig = Figure(figsize=(9, 3.4), dpi=dpi)
    ax = fig.subplots()
    ax.plot(t, np.degrees(elbow), ".", ms=3, label="geometry (raw)")
    if filtered is not None:
        ax.plot(t_f, np.degrees(filtered), color="C1", lw=1.5, label="filtered")
    if truth is not None:
        ax.plot(t_truth, np.degrees(truth), "k--", lw=1, label="truth")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("elbow pitch ∠EAB (deg)")
    ax.legend(fontsize=8)
    ax.set_title(title or "Fig. 9: reciprocating elbow rotation")
    tight_layout(fig)
    return fig


def plot_filter(t_raw, raw, t_f, q_f, qd_f, qdd_f, t_truth=None, truth=None, name: str = "", dpi: int = 80) -> Figure:
    """The filter's effect on one angle: position (raw, filtered, true), velocity, acceleration."""
    fig = Figure(figsize=(9, 6), dpi=dpi)
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].plot(t_raw, raw, ".", ms=3, label="raw (30 Hz)")
    ax[0].plot(t_f, q_f, lw=1.3, color="C1", label="filtered, resampled")
    if truth is not None:
        ax[0].plot(t_truth, truth, "k--", lw=1, label="truth")
    ax[0].set_ylabel(f"{name} (rad)")
    ax[0].legend(fontsize=8)
    fd = np.gradient(raw, t_raw)
    ax[1].plot(t_raw, fd, ".", ms=2, color="0.6", label="finite difference of raw")
    ax[1].plot(t_f, qd_f, color="C1", lw=1.3, label="filter")
    ax[1].set_ylabel("rate (rad/s)")
    ax[1].set_ylim(*(np.array([-1.5, 1.5]) * max(np.abs(qd_f).max(), 1e-3) * 2))
    ax[1].legend(fontsize=8)
    ax[2].plot(t_f, qdd_f, color="C1", lw=1.3)
    ax[2].set_ylabel("accel. (rad/s²)")
    ax[2].set_xlabel("t (s)")
    tight_layout(fig)
    return fig


def plot_tuning(q_cs, rms, labels, max_qdd=None, dpi: int = 80) -> Figure:
    """RMS angle error (vs truth) against the white-jerk density ``q_c`` (log scale)."""
    fig = Figure(figsize=(8, 3.4), dpi=dpi)
    axes = fig.subplots(1, 2 if max_qdd is not None else 1)
    axes = np.atleast_1d(axes)
    for r, lab in zip(rms, labels):
        axes[0].loglog(q_cs, r, "o-", label=lab)
    axes[0].set_xlabel("q_c (rad²/s⁵)")
    axes[0].set_ylabel("RMS error (rad)")
    axes[0].legend(fontsize=7)
    if max_qdd is not None:
        for m, lab in zip(max_qdd, labels):
            axes[1].loglog(q_cs, m, "o-", label=lab)
        axes[1].set_xlabel("q_c (rad²/s⁵)")
        axes[1].set_ylabel("max |q̈_d| (rad/s²)")
    tight_layout(fig)
    return fig


def plot_baxter_targets(t, q, limits: dict, joints=ARM_JOINTS, title: str = "", dpi: int = 80) -> Figure:
    """Baxter joint targets (rad) over time with the URDF joint limits shaded out."""
    joints = list(joints)
    fig = Figure(figsize=(10, 1.3 * len(joints) + 1), dpi=dpi)
    axes = np.atleast_1d(fig.subplots(len(joints), 1, sharex=True))
    for k, (ax, j) in enumerate(zip(axes, joints)):
        lo, hi = limits[j]
        ax.plot(t, q[:, k], lw=1.2)
        span = max(q[:, k].max() - q[:, k].min(), 0.2)
        y0, y1 = q[:, k].min() - 0.3 * span, q[:, k].max() + 0.3 * span
        ax.axhspan(min(y0, lo) - 1, lo, color="0.85")
        ax.axhspan(hi, max(y1, hi) + 1, color="0.85")
        # show a limit when the trajectory comes within 0.3 rad of it
        ax.set_ylim(lo - 0.2 if y0 < lo + 0.3 else y0, hi + 0.2 if y1 > hi - 0.3 else y1)
        ax.set_ylabel(j)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    tight_layout(fig)
    return fig


def plot_capstone(res, traj, joints, funnel, dpi: int = 80) -> Figure:
    """The capstone run: the operator's angles, then per joint ``q_d``, ``q_r``, ``q`` with the
    funnel around ``q_r`` (``q_r − σρ … q_r + ρ`` by the run's case), then ``τ̂`` against the truth."""
    from admit_course.control.performance import funnel_bounds

    n = len(joints)
    fig = Figure(figsize=(8, 2.2 * (2 * n + 1)), dpi=dpi)
    axes = fig.subplots(2 * n + 1, 1, sharex=True)
    t = res.t
    keep = traj.t <= t[-1] + 1e-9
    for i, name in enumerate(ANGLE_NAMES):
        axes[0].plot(traj.t[keep], traj.human[keep, i], lw=1, label=name)
    axes[0].set_ylabel("operator (rad)")
    axes[0].legend(fontsize=6, ncol=4, loc="upper right")
    sign = np.asarray(res.meta.get("funnel_sign") or np.ones(n))
    lo, hi = funnel_bounds(funnel, t, sign)
    for f in res.meta.get("forces", []):
        for ax in axes[1:]:
            ax.axvspan(f["t_start"], f["t_end"], color="0.9", zorder=0)
    for j, name in enumerate(joints):
        ax = axes[1 + j]
        ax.fill_between(t, res["q_r"][:, j] + lo[:, j], res["q_r"][:, j] + hi[:, j], color="C2", alpha=0.2, label="funnel")
        ax.plot(t, res["q_d"][:, j], "k--", lw=1, label="q_d (operator)")
        ax.plot(t, res["q_r"][:, j], "C1", lw=1, label="q_r (admittance)")
        ax.plot(t, res["q"][:, j], "C0", lw=1, label="q (Baxter)")
        ax.set_ylabel(f"{name} (rad)")
        ax.legend(fontsize=6, loc="best")
        ax = axes[1 + n + j]
        ax.plot(t, res["tau_ext"][:, j], "k", lw=1, label="true τ_ext (push)")
        ax.plot(t, res["tau_ext_hat"][:, j], "C3", lw=1, label="τ̂_ext (tared)")
        if "tau_ext_hat_raw" in res:
            ax.plot(t, res["tau_ext_hat_raw"][:, j], "C7", lw=0.8, alpha=0.7, label="τ̂_ext (raw)")
        ax.set_ylabel(f"{name} (N m)")
        ax.legend(fontsize=6, loc="best")
    axes[-1].set_xlabel("t (s)")
    tight_layout(fig)
    return fig
