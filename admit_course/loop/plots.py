"""Figures of a closed-loop run (:class:`admit_course.loop.simulate.SimResult`).

Each function returns a matplotlib ``Figure`` and never calls ``plt.show()``; save it with
``admit_course.atomic.save_figure(fig, path)`` (a complete file or none). Joint labels come from
``res.meta["active"]``.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["tracking_figure", "image_figure"]


def _labels(res) -> list[str]:
    names = res.meta.get("active") or [f"q{i + 1}" for i in range(res["q"].shape[1])]
    return list(names)


def tracking_figure(res, title: str = "Joint tracking", show_reference: bool = True) -> Figure:
    """Three rows per joint column: angle ``q`` against ``q_r`` (and ``q_d`` when the admittance
    bends it), tracking error ``q − q_r``, and the commanded and applied torque."""
    names = _labels(res)
    n = len(names)
    fig = Figure(figsize=(4.2 * n, 7.0), dpi=90, layout="constrained")
    axes = fig.subplots(3, n, sharex=True, squeeze=False)
    t = res.t
    bent = not np.array_equal(res["q_r"], res["q_d"])
    for j, name in enumerate(names):
        ax = axes[0, j]
        ax.plot(t, res["q"][:, j], label="q (plant)")
        if show_reference:
            ax.plot(t, res["q_r"][:, j], "--", label="q_r (reference)")
            if bent:
                ax.plot(t, res["q_d"][:, j], ":", label="q_d (operator)")
        ax.set_title(f"{name}")
        ax.set_ylabel("angle (rad)")
        ax.legend(fontsize=7, loc="best")
        axes[1, j].plot(t, res["q"][:, j] - res["q_r"][:, j], color="C3")
        axes[1, j].set_ylabel("error q − q_r (rad)")
        axes[2, j].plot(t, res["tau"][:, j], label="commanded", alpha=0.7)
        axes[2, j].plot(t, res["tau_applied"][:, j], "--", label="applied (clipped)")
        axes[2, j].set_ylabel("torque (N m)")
        axes[2, j].set_xlabel("t (s)")
        axes[2, j].legend(fontsize=7, loc="best")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def image_figure(rgb: np.ndarray, title: str = "") -> Figure:
    """An RGB image (e.g. :meth:`admit_course.robot.baxter.Baxter.render`) without axes."""
    h, w = rgb.shape[:2]
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(rgb)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    return fig
