"""Figures of Experiment B (Figs. 10–13 of [1]) from :class:`~admit_course.loop.simulate.SimResult` s.

Every function takes ``results``, a dict ``{label: SimResult}`` (one column per controller), and
returns a matplotlib Figure (no ``plt.show``; Agg-safe). The figures of notebooks 05 and 06 follow
(the RBF networks' fits and σ-modification; the error transformation and its funnel), with the
inputs named in their docstrings.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from admit_course.control.performance import Funnel, funnel_bounds

__all__ = ["fig_tracking", "fig_errors", "fig_weights", "fig_torques", "fig_lyapunov",
           "fig_rbf_widths", "fig_fit_errors", "fig_sigma_modification", "fig_transformation"]

JOINT_NAMES = ("e1", "w0")


def _grid(results: dict, n: int, height: float = 2.0):
    fig = Figure(figsize=(3.6 * len(results), height * n + 0.6), dpi=90, constrained_layout=True)
    axes = fig.subplots(n, len(results), squeeze=False, sharex=True)
    return fig, axes


def _names(res, n):
    act = res.meta.get("active") or JOINT_NAMES
    return list(act)[:n] if len(act) >= n else [f"q{j + 1}" for j in range(n)]


def fig_tracking(results: dict) -> Figure:
    """Fig. 10: actual q and desired q_d per joint (rows) and controller (columns)."""
    n = next(iter(results.values()))["q"].shape[1]
    fig, axes = _grid(results, n)
    for c, (label, res) in enumerate(results.items()):
        for j, name in enumerate(_names(res, n)):
            ax = axes[j, c]
            ax.plot(res.t, res["q_r"][:, j], "k--", lw=1.2, label="desired $q_d$")
            ax.plot(res.t, res["q"][:, j], "C0", lw=1.0, label="actual $q$")
            ax.set_title(f"{label}: joint {name}", fontsize=9)
            ax.set_ylabel("rad")
            ax.grid(alpha=0.3)
        axes[-1, c].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    return fig


def fig_errors(results: dict, funnel: Funnel, zoom: float | None = None) -> Figure:
    """Fig. 11: tracking error e = q − q_d with the prescribed bounds (eq. 29)."""
    n = next(iter(results.values()))["q"].shape[1]
    fig, axes = _grid(results, n)
    for c, (label, res) in enumerate(results.items()):
        e = res["q"] - res["q_r"]
        lo, hi = funnel_bounds(funnel, res.t, funnel.signs(e[0]))
        for j, name in enumerate(_names(res, n)):
            ax = axes[j, c]
            ax.fill_between(res.t, lo[:, j], hi[:, j], color="C2", alpha=0.12, label="prescribed bounds")
            ax.plot(res.t, lo[:, j], "C2", lw=0.8)
            ax.plot(res.t, hi[:, j], "C2", lw=0.8)
            ax.plot(res.t, e[:, j], "C3", lw=1.0, label="error $e$")
            ax.axhline(0, color="k", lw=0.5)
            lim = zoom if zoom is not None else 1.2 * max(np.abs(e[:, j]).max(), funnel.rho0)
            ax.set_ylim(-lim, lim)
            ax.set_title(f"{label}: error of {name}", fontsize=9)
            ax.set_ylabel("rad")
            ax.grid(alpha=0.3)
        axes[-1, c].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    return fig


def fig_weights(results: dict) -> Figure:
    """Fig. 12: norm of the NN weights acting on each joint (controllers that have them)."""
    have = {k: r for k, r in results.items() if "weight_norm" in r}
    fig = Figure(figsize=(7.5, 2.8), dpi=90, constrained_layout=True)
    axes = fig.subplots(1, max(1, len(have)), squeeze=False)[0]
    for ax, (label, res) in zip(axes, have.items()):
        for j, name in enumerate(_names(res, res["weight_norm"].shape[1])):
            ax.plot(res.t, res["weight_norm"][:, j], label=f"joint {name}")
        ax.set_title(f"{label}: weight norms", fontsize=9)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def fig_torques(results: dict, effort=None) -> Figure:
    """Fig. 13: commanded joint torques, with the effort limits if given."""
    n = next(iter(results.values()))["q"].shape[1]
    fig, axes = _grid(results, n, height=1.8)
    for c, (label, res) in enumerate(results.items()):
        for j, name in enumerate(_names(res, n)):
            ax = axes[j, c]
            ax.plot(res.t, res["tau"][:, j], "C1", lw=0.8)
            if effort is not None:
                for s in (-1, 1):
                    ax.axhline(s * effort[j], color="k", ls=":", lw=0.8)
            ax.set_title(f"{label}: torque of {name}", fontsize=9)
            ax.set_ylabel("N m")
            ax.grid(alpha=0.3)
        axes[-1, c].set_xlabel("t (s)")
    return fig


def fig_lyapunov(L: dict, vdot_tmax: float | None = None) -> Figure:
    """V along a run (eqs. 32, 39, 41) and V̇ with the samples outside Ω_b (eq. 49) marked.

    ``L`` is the dict of :func:`admit_course.control.lyapunov.lyapunov_along_run`. Panels: the tracking
    parts V1 = ½ηᵀη and V2 = ½e_vᵀMe_v (log scale); the weight part V_W − V_W(end); V̇ from
    finite differences beside the exact expression, outside samples in red, over
    ``[0, vdot_tmax]`` if given (the outside samples lie at the start of a run).
    """
    t, vd = np.asarray(L["t"]), np.asarray(L["Vdot"])
    outside = np.asarray(L["outside"], bool)
    fig = Figure(figsize=(12, 3.2), dpi=80, constrained_layout=True)
    a, b, c = fig.subplots(1, 3)
    a.semilogy(t, L["V1"], label="V1 = ½ηᵀη")
    a.semilogy(t, L["V2"], label="V2 = ½e_vᵀMe_v")
    a.set_title("tracking parts of V", fontsize=9)
    a.legend(fontsize=8)
    b.plot(t, L["VW"] - L["VW"][-1])
    b.set_title("weight part V_W − V_W(end)", fontsize=9)
    c.plot(t, vd, lw=0.8, label="dV/dt (finite differences)")
    c.plot(t, L["Vdot_exact"], "--", lw=0.8, label="exact (section 3)")
    if outside.any():
        c.plot(t[outside], vd[outside], "r.", ms=4, label="outside Ω_b")
    c.set_ylim(np.percentile(vd, 1) * 1.2, max(0.05, np.percentile(vd, 99) * 1.2))
    if vdot_tmax is not None:
        c.set_xlim(0, vdot_tmax)
    c.axhline(0, color="k", lw=0.5)
    c.legend(fontsize=7)
    c.set_title("dV/dt" if vdot_tmax is None else f"dV/dt, first {vdot_tmax:g} s", fontsize=9)
    for ax in (a, b, c):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    return fig


def fig_rbf_widths(x, target, fits: dict) -> Figure:
    """1-D RBF fits of one function, one panel per node width (notebook 05, section 2).

    ``x`` (N,) inputs, ``target`` (N,) the function; ``fits`` maps a width (× the grid spacing) to
    ``(nodes, fit)``: the node outputs ``S(x)`` (N, l), drawn in grey, and the fitted ``S(x) W`` (N,).
    Each panel's title gives the largest error of its fit.
    """
    x, target = np.ravel(x), np.asarray(target)
    fig = Figure(figsize=(11, 2.8), dpi=80, constrained_layout=True)
    axes = fig.subplots(1, len(fits), sharey=True, squeeze=False)[0]
    for ax, (width, (nodes, fit)) in zip(axes, fits.items()):
        ax.plot(x, nodes, lw=0.8, color="0.6")
        ax.plot(x, target, "k", lw=1.5, label="target")
        ax.plot(x, fit, "C3--", label="fit")
        ax.set_title(f"width = {width:g} × spacing, max err {np.abs(np.asarray(fit) - target).max():.3f}", fontsize=9)
        ax.set_xlabel("x")
    axes[0].legend(fontsize=8)
    return fig


def fig_fit_errors(nodes, errors: dict, units: dict) -> Figure:
    """Largest held-out error of least-squares RBF fits against the number of nodes (notebook 05, section 3).

    ``nodes`` (k,) node counts; ``errors`` maps a panel title (``"G(q)"``) to ``{width: (k,) errors}``
    with ``width`` in grid spacings; ``units`` maps the same titles to the unit of the error.
    """
    fig = Figure(figsize=(10, 3.2), dpi=80, constrained_layout=True)
    axes = fig.subplots(1, len(errors), squeeze=False)[0]
    for ax, (name, by_width) in zip(axes, errors.items()):
        for width, err in by_width.items():
            ax.semilogy(nodes, err, "o-", label=f"width {width:g}×spacing")
        ax.set_title(f"{name}: max held-out error ({units[name]})", fontsize=9)
        ax.set_xlabel("nodes l = k²")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def fig_sigma_modification(runs: dict) -> Figure:
    """The weights and the tracking error of the proposed controller for several leaks (notebook 05, section 6).

    ``runs`` maps γ (the σ-modification gain of eq. (40)) to a SimResult with ``weight_norm``: left
    the sum of the per-joint weight norms, right ``max_j |q_j − q_r,j|`` in mrad.
    """
    fig = Figure(figsize=(10, 3), dpi=80, constrained_layout=True)
    a, b = fig.subplots(1, 2)
    for gamma, res in runs.items():
        a.plot(res.t, res["weight_norm"].sum(1), label=f"γ = {gamma:g}")
        b.plot(res.t, np.abs(res["q"] - res["q_r"]).max(1) * 1e3, label=f"γ = {gamma:g}")
    a.set_title("sum of per-joint weight norms", fontsize=9)
    b.set_title("max |e| (mrad)", fontsize=9)
    for ax in (a, b):
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return fig


def fig_transformation(funnel: Funnel, printed, corrected, t_end: float = 8.0) -> Figure:
    """The printed and the corrected transformation P, and the bounds of eq. (29) (notebook 06, section 2).

    ``printed`` and ``corrected`` are callables ``x -> η`` (x = e/ρ) for the case e(0) > 0, drawn
    over ``(−σ, 1)`` with the zero of the printed one, x = (1 − σ)/2, marked. Right: the bounds of
    eq. (29), ``(−σρ, ρ)`` for e(0) > 0 and ``(−ρ, σρ)`` for e(0) < 0, over ``[0, t_end]``.
    """
    sig = funnel.sigma
    xx = np.linspace(-sig + 1e-3 * (1 + sig), 1 - 1e-3 * (1 + sig), 600)
    fig = Figure(figsize=(10, 3.2), dpi=80, constrained_layout=True)
    a, b = fig.subplots(1, 2)
    a.plot(xx, printed(xx), label="printed P (eq. 28)")
    a.plot(xx, corrected(xx), label="corrected P (P(0) = 0)")
    a.axhline(0, color="k", lw=0.5)
    a.axvline(0, color="k", lw=0.5)
    x0 = (1 - sig) / 2
    a.plot([x0], [0], "C0o")
    a.annotate("printed: η=0 at x=(1−σ)/2", (x0, 0), (-sig + 0.1 * (1 + sig), 2), fontsize=8)
    a.set_xlabel("x = e/ρ")
    a.set_ylabel("η")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    tt = np.linspace(0, t_end, 400)
    for sgn, color in ((1.0, "C2"), (-1.0, "C4")):
        lo, hi = funnel_bounds(funnel, tt, [sgn])
        b.fill_between(tt, lo[:, 0], hi[:, 0], color=color, alpha=0.15,
                       label=f"bounds, e(0) {'>' if sgn > 0 else '<'} 0")
    lim = 1.05 * max(1.0, sig) * funnel.rho0
    b.set_ylim(-lim, lim)
    b.set_xlabel("t (s)")
    b.set_ylabel("e (rad)")
    b.set_title("eq. (29): (−σρ, ρ) or (−ρ, σρ)", fontsize=9)
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
    return fig


def fig_ablation(rows, titles, labels: dict | None = None) -> Figure:
    """The ablation table as bars (experiment ``ablation``): one panel per metric, one group of bars
    per variant, one bar per scenario.

    ``rows``: ``[variant, scenario, value_1, …]`` with a value per entry of ``titles`` (a list per
    joint, shown as its largest entry; violations and clipped steps on a log scale, 0 drawn at the
    panel's floor); ``labels`` maps a variant to its long name (the x tick labels).
    """
    variants = list(dict.fromkeys(r[0] for r in rows))
    scenarios = list(dict.fromkeys(r[1] for r in rows))
    fig = Figure(figsize=(3.3 * len(titles), 3.6), dpi=80, constrained_layout=True)
    axes = fig.subplots(1, len(titles), squeeze=False)[0]
    width = 0.8 / max(1, len(scenarios))
    x = np.arange(len(variants))
    for k, (ax, title) in enumerate(zip(axes, titles)):
        counts = "violations" in title or "clipped" in title
        for i, s in enumerate(scenarios):
            vals = []
            for v in variants:
                cell = next((r[2 + k] for r in rows if r[0] == v and r[1] == s), None)
                if isinstance(cell, (list, tuple)):
                    cell = max((c for c in cell if c is not None), default=None)
                vals.append(np.nan if cell is None else float(cell))
            vals = np.array(vals)
            if counts:
                vals = np.where(vals > 0, vals, 0.5)
            ax.bar(x + (i - (len(scenarios) - 1) / 2) * width, vals, width, label=s)
        if counts:
            ax.set_yscale("log")
            ax.set_ylim(0.4, None)
        ax.set_title(title + (" (0 drawn at 0.5)" if counts else ""), fontsize=9)
        ax.set_xticks(x)
        ax.set_xticklabels([(labels or {}).get(v, v) for v in variants], rotation=60, ha="right", fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8, title="scenario", title_fontsize=8)
    return fig


def fig_prescribed_vs_achieved(points, joints=JOINT_NAMES) -> Figure:
    """Achieved against prescribed performance (experiment ``ablation``'s sweep over ρ∞ and p).

    ``points``: dicts with ``rho_inf``, ``sigma_rho_inf``, ``p``, ``T_s`` (prescribed) and
    ``steady_max_abs_error_rad``, ``settling_time_s`` (achieved, per joint). Left: steady max |e|
    against ρ∞ with the diagonal (the near bound) and σρ∞ (the far bound); right: the settling
    time to 1.05 ρ∞ against ``T_s``, with the diagonal. One marker per joint, one colour per p.
    """
    fig = Figure(figsize=(10, 3.8), dpi=80, constrained_layout=True)
    a, b = fig.subplots(1, 2)
    ps = sorted({pt["p"] for pt in points})
    markers = "os^v"
    for ci, p in enumerate(ps):
        sel = [pt for pt in points if pt["p"] == p]
        for j, name in enumerate(joints):
            a.loglog([pt["rho_inf"] for pt in sel], [pt["steady_max_abs_error_rad"][j] for pt in sel],
                     markers[j % 4], color=f"C{ci}", label=f"{name}, p = {p:g}")
            xs = [pt["T_s"] for pt in sel if pt["settling_time_s"][j] is not None]
            ys = [pt["settling_time_s"][j] for pt in sel if pt["settling_time_s"][j] is not None]
            b.plot(xs, ys, markers[j % 4], color=f"C{ci}", label=f"{name}, p = {p:g}")
    r = np.array(sorted({pt["rho_inf"] for pt in points}))
    sig = points[0]["sigma_rho_inf"] / points[0]["rho_inf"]
    a.loglog(r, r, "k-", lw=1, label="achieved = prescribed ρ∞")
    a.loglog(r, sig * r, "k--", lw=1, label=f"σρ∞ (far bound, σ = {sig:g})")
    a.set_xlabel("prescribed ρ∞ (rad)")
    a.set_ylabel("achieved steady max |e| (rad)")
    a.set_title("steady error against ρ∞", fontsize=9)
    tmax = max(pt["T_s"] for pt in points)
    b.plot([0, tmax], [0, tmax], "k-", lw=1, label="achieved = prescribed")
    b.set_xlabel("prescribed settling time T_s (s)")
    b.set_ylabel("achieved: |e| ≤ 1.05ρ∞ from then on (s)")
    b.set_title("settling time against T_s", fontsize=9)
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    return fig


def fig_robustness(rows, joints, ref49, effort=None) -> Figure:
    """Histograms of the robustness runs (experiment ``robustness``).

    ``rows``: one dict per run with ``overshoot_pct_<joint>``, ``steady_max_abs_error_rad_<joint>``,
    ``max_abs_torque_nm_<joint>``, ``funnel_violations_<joint>``; ``ref49`` the paper's [49]
    overshoot per joint (drawn as lines); ``effort`` the effort limits (torques shown as a fraction).
    """
    fig = Figure(figsize=(13, 3.2), dpi=80, constrained_layout=True)
    axes = fig.subplots(1, 4)

    def col(key, j):
        return np.array([np.nan if r[f"{key}_{j}"] is None else float(r[f"{key}_{j}"]) for r in rows])

    for j, name in enumerate(joints):
        axes[0].hist(col("overshoot_pct", name), bins=20, alpha=0.6, color=f"C{j}", label=name)
        axes[0].axvline(ref49[j], color=f"C{j}", ls="--", lw=1, label=f"[49] {name}: {ref49[j]:g} %")
        axes[1].hist(1e3 * col("steady_max_abs_error_rad", name), bins=20, alpha=0.6, color=f"C{j}", label=name)
        tau = col("max_abs_torque_nm", name) / (effort[j] if effort is not None else 1.0)
        axes[2].hist(tau, bins=20, alpha=0.6, color=f"C{j}", label=name)
        axes[3].hist(col("funnel_violations", name), bins=20, alpha=0.6, color=f"C{j}", label=name)
    axes[0].set_title("overshoot (% of |e(0)|)", fontsize=9)
    axes[1].set_title("steady max |e| (mrad)", fontsize=9)
    axes[2].set_title("max |τ| / effort limit" if effort is not None else "max |τ| (N m)", fontsize=9)
    if effort is not None:
        axes[2].axvline(1.0, color="k", ls=":", lw=1)
    axes[3].set_title("funnel violations (samples)", fontsize=9)
    for ax in axes:
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{len(rows)} runs", fontsize=9)
    return fig


__all__ += ["fig_ablation", "fig_prescribed_vs_achieved", "fig_robustness"]
