"""Animations of a teleoperation run: the simulated Baxter beside the operator's skeleton.

:func:`write_teleop_animation` turns a logged run (times ``t`` and the active joints ``q`` of
the plant) into an animated GIF: each frame shows, on the left, the robot posed at that time
(:meth:`admit_course.robot.baxter.Baxter.render`, PyBullet's TinyRenderer, headless) and, on the
right, a stick figure of the operator's Kinect skeleton at the same time, seen from the sensor
(camera ``x``-``y``; the operator's right side on the image's left, as in
:func:`admit_course.teleop.plots.plot_skeleton`), with the time as a caption.

>>> from admit_course.teleop.animation import write_teleop_animation
>>> info = write_teleop_animation("run.gif", plant, res.t, res.q, skeleton=rec)   # doctest: +SKIP
>>> info["frames"], info["bytes"]                                                 # doctest: +SKIP
"""
from __future__ import annotations

import importlib.util
import math
import os
import secrets
from pathlib import Path

import numpy as np

from admit_course.drawing import LOCK

__all__ = ["write_teleop_animation", "write_capstone_animation", "camera_matrices", "project",
           "animation_writers", "GIF_MAX_FPS"]

#: Highest frame rate written to a GIF, Hz. GIF delays are whole centiseconds, and browsers
#: replace delays under 2 cs by 10 cs: above 50 fps a GIF would play slowly.
GIF_MAX_FPS = 50.0

_TRUNK = ("SpineBase", "SpineMid", "SpineShoulder", "Neck", "Head")


def animation_writers() -> tuple[str, ...]:
    """File suffixes :func:`write_teleop_animation` can write here: ``".gif"`` always (imageio's
    pillow plugin) and ``".mp4"`` when the ``imageio-ffmpeg`` plugin is importable."""
    return (".gif", ".mp4") if importlib.util.find_spec("imageio_ffmpeg") is not None else (".gif",)


# ----------------------------------------------------------------------------- input checks
def _check_path(path) -> Path:
    path = Path(path)
    writers = animation_writers()
    suffix = path.suffix.lower()
    if suffix not in writers:
        extra = "" if ".mp4" in writers else " (.mp4 needs the imageio-ffmpeg plugin, which is not installed)"
        raise ValueError(f"path {str(path)!r}: no animation writer for the suffix {path.suffix!r}; "
                         f"available: {', '.join(writers)}{extra}")
    if not path.parent.is_dir():
        raise ValueError(f"path {str(path)!r}: the folder {str(path.parent)!r} does not exist")
    return path


def _check_series(t, q, n: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times, got shape {t.shape}")
    if q.ndim == 1 and n == 1:
        q = q[:, None]
    if q.ndim != 2 or q.shape != (t.size, n):
        raise ValueError(f"q must have shape (len(t), n) = ({t.size}, {n}) for the plant's {n} active joints, "
                         f"got {q.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"t contains non-finite times (first at sample {int(np.argmin(np.isfinite(t)))})")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise ValueError(f"t must be strictly increasing (sample {k}: {t[k]} after {t[k - 1]})")
    if not np.all(np.isfinite(q)):
        k = int(np.argmax(~np.all(np.isfinite(q), axis=1)))
        raise ValueError(f"q contains non-finite values (first at sample {k}, t = {t[k]} s: {q[k].tolist()})")
    return t, q


def _check_skeleton(skeleton):
    """``None``, a path (read with :func:`admit_course.teleop.skeleton.load_recording`) or an object with
    ``.t`` (F,) in s and ``.joint(name)`` -> (F, 3) such as a :class:`~admit_course.teleop.skeleton.Recording`."""
    if skeleton is None:
        return None
    if isinstance(skeleton, (str, os.PathLike)):
        from admit_course.teleop.skeleton import load_recording

        skeleton = load_recording(skeleton)
    if not (hasattr(skeleton, "t") and callable(getattr(skeleton, "joint", None))):
        raise ValueError(f"skeleton must be None, a recording path or a Recording (with .t and .joint(name)), "
                         f"got {type(skeleton).__name__}")
    ts = np.asarray(skeleton.t, dtype=float)
    if ts.ndim != 1 or ts.size == 0 or not np.all(np.isfinite(ts)):
        raise ValueError(f"skeleton.t must be a non-empty 1-D array of finite times, got shape {ts.shape}")
    if np.any(np.diff(ts) <= 0):
        raise ValueError("skeleton.t must be strictly increasing")
    return skeleton


def _nearest(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the sample of sorted ``times`` nearest to each of ``at`` (clamped at the ends)."""
    hi = np.clip(np.searchsorted(times, at), 1, max(times.size - 1, 1))
    lo = hi - 1
    if times.size == 1:
        return np.zeros(at.shape, dtype=int)
    return np.where(np.abs(at - times[lo]) <= np.abs(times[hi] - at), lo, hi)


# ----------------------------------------------------------------------------- panels
def _agg_figure(width: int, height: int):
    """A matplotlib figure of exactly ``width`` x ``height`` pixels on its own Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100.0
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
    return fig, FigureCanvasAgg(fig)


def _canvas_rgb(canvas, width: int, height: int, draw: bool = True) -> np.ndarray:
    if draw:
        with LOCK:
            canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3]
    out = np.full((height, width, 3), 255, dtype=np.uint8)  # guard against a one-pixel rounding
    h, w = min(height, img.shape[0]), min(width, img.shape[1])
    out[:h, :w] = img[:h, :w]
    return out


class _Blit:
    """Frames of a figure whose moving artists are ``animated`` (left out of a full draw): the
    figure without them is drawn once and kept; each frame restores that picture and draws the
    given artists over it, in the order given (matplotlib's blitting)."""

    def __init__(self, fig, canvas, width: int, height: int):
        self.fig, self.canvas, self.size, self.background = fig, canvas, (width, height), None

    def render(self, artists) -> np.ndarray:
        with LOCK:
            if self.background is None:
                self.canvas.draw()
                self.background = self.canvas.copy_from_bbox(self.fig.bbox)
            else:
                self.canvas.restore_region(self.background)
            for a in artists:
                if a is not None:
                    self.fig.draw_artist(a)
        return _canvas_rgb(self.canvas, *self.size, draw=False)


def _stick_panel(skeleton, arm: str, rec_idx: np.ndarray, width: int, height: int):
    """A reusable stick-figure panel: returns ``draw(k, caption) -> (height, width, 3) uint8``
    showing recording frame ``k``."""
    side = "Right" if arm == "right" else "Left"
    other = "Left" if side == "Right" else "Right"
    chains = {
        "trunk": _TRUNK,
        "shoulders": ("ShoulderLeft", "SpineShoulder", "ShoulderRight"),
        "arm": tuple(f"{j}{side}" for j in ("Shoulder", "Elbow", "Wrist", "Hand")),
        "other": tuple(f"{j}{other}" for j in ("Shoulder", "Elbow", "Wrist", "Hand")),
    }
    pts = {name: np.asarray(skeleton.joint(name), dtype=float)[:, :2]
           for chain in chains.values() for name in chain}
    used = np.concatenate([p[np.unique(rec_idx)] for p in pts.values()])
    used = used[np.all(np.isfinite(used), axis=1)]
    if used.size == 0:
        raise ValueError("skeleton has no finite joint positions at the animation's times")
    lo, hi = used.min(axis=0), used.max(axis=0)
    centre, span = (lo + hi) / 2, np.maximum(hi - lo, 0.2) * 1.1
    box = (0.0, 0.08, 1.0, 0.8)  # the figure's axes: room for the caption above, the label below
    ax_w, ax_h = width * box[2], height * box[3]
    scale = max(span[0] / ax_w, span[1] / ax_h)  # metres per pixel, equal aspect
    half = np.array([ax_w, ax_h]) * scale / 2

    fig, canvas = _agg_figure(width, height)
    ax = fig.add_axes(box)
    ax.set_axis_off()
    ax.set_xlim(centre[0] + half[0], centre[0] - half[0])  # as the sensor sees it: camera +x to the left
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    px = 72.0 / fig.dpi  # points per pixel
    lw = max(1.0, height / 120)
    style = {"trunk": dict(color="0.35", lw=lw), "shoulders": dict(color="0.35", lw=lw),
             "other": dict(color="0.65", lw=lw * 0.8),
             "arm": dict(color="C3", lw=lw * 1.6, marker="o", ms=max(2.0, height / 60))}
    lines = {c: ax.plot([], [], solid_capstyle="round", animated=True, **style[c])[0] for c in chains}
    head, = ax.plot([], [], "o", color="0.35", ms=max(4.0, height / 18), mfc="white", mew=lw, animated=True)
    cap = max(8.0, height * 0.07) * px  # caption font size, pt (7 % of the height)
    caption = fig.text(0.04, 0.985, "", ha="left", va="top", fontsize=cap, animated=True)
    fig.text(0.04, 0.015, f"operator ({arm} arm)", ha="left", va="bottom", fontsize=cap * 0.8, color="0.4")
    frame = _Blit(fig, canvas, width, height)

    def draw(k: int, text: str) -> np.ndarray:
        for c, chain in chains.items():
            xy = np.array([pts[name][k] for name in chain])
            lines[c].set_data(xy[:, 0], xy[:, 1])  # NaN (untracked) joints break the line
        h = pts["Head"][k]
        head.set_data([h[0]], [h[1]])
        caption.set_text(text)
        return frame.render([*lines.values(), head, caption])

    return draw


def _caption_strip(width: int, height: int):
    """A reusable caption strip (white, ``height`` px): ``draw(text) -> (height, width, 3) uint8``."""
    fig, canvas = _agg_figure(width, height)
    text = fig.text(0.02, 0.5, "", ha="left", va="center", fontsize=height * 0.7 * 72.0 / fig.dpi)

    def draw(s: str) -> np.ndarray:
        text.set_text(s)
        return _canvas_rgb(canvas, width, height)

    return draw


# ----------------------------------------------------------------------------- writer
def _write(tmp: str, suffix: str, frames: list[np.ndarray], fps: float) -> tuple[int, int]:
    """Write ``frames`` to ``tmp``; returns the written frame size ``(width, height)``."""
    h, w = frames[0].shape[:2]
    if suffix == ".gif":
        import imageio.v3 as iio

        # whole centiseconds that add up to the exact frame times (no drift at e.g. 30 fps)
        edges = np.round(np.arange(len(frames) + 1) * 100.0 / fps) * 10
        iio.imwrite(tmp, np.stack(frames), extension=".gif", duration=np.diff(edges).astype(int).tolist(), loop=0)
        return w, h
    import imageio.v2 as iio2  # ".mp4", checked importable before rendering

    pad = ((0, h % 2), (0, w % 2), (0, 0))  # H.264 in yuv420p needs even sizes
    iio2.mimwrite(tmp, [np.pad(f, pad, mode="edge") for f in frames], format="FFMPEG", fps=fps, macro_block_size=1)
    return w + w % 2, h + h % 2


def _temp_beside(path: Path) -> str:
    """A new empty file next to ``path`` (hidden, same suffix, the usual permissions)."""
    for _ in range(100):
        tmp = path.parent / f".{path.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix.lower()}"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return str(tmp)
    raise FileExistsError(f"cannot create a temporary file next to {str(path)!r}")


def write_teleop_animation(path, plant, t, q, skeleton=None, fps: float = 10.0, size=(320, 240),
                           max_bytes: int | None = 5_000_000, *, skeleton_offset: float = 0.0,
                           arm: str | None = None, camera: dict | None = None) -> dict:
    """Write an animation of a logged run: the robot and (optionally) the operator's skeleton.

    Frames are taken every ``1 / fps`` s of the run, from ``t[0]`` to ``t[-1]`` (both shown:
    ``floor((t[-1] - t[0]) * fps) + 1`` frames, each shown ``1 / fps`` s); each frame uses the
    logged sample nearest to its time (no interpolation). Every argument is checked before
    anything is rendered. The file is written to a temporary file in the same folder and moved
    into place at the end: no half-written file is ever left at ``path``.

    Parameters
    ----------
    path : path-like
        Output file; the suffix picks the writer: ``.gif`` (imageio's pillow plugin), or
        ``.mp4`` when the ``imageio-ffmpeg`` plugin is importable (:func:`animation_writers`).
        The folder must exist.
    plant : admit_course.robot.baxter.Baxter
        The simulated robot; posed with ``plant.render(width, height, q=q_k)``, which leaves the
        simulation untouched. The first render loads the visual meshes (a few seconds).
    t : (N,) array_like, s
        Strictly increasing sample times of the run.
    q : (N, n) array_like, rad
        The plant's ``n`` active joints at ``t`` (``(N,)`` is accepted when ``n == 1``).
    skeleton : Recording or path-like, optional
        The operator's skeleton (:class:`admit_course.teleop.skeleton.Recording`, or any object with
        ``.t`` in s and ``.joint(name)`` -> ``(F, 3)`` positions in m; a path is read with
        :func:`admit_course.teleop.skeleton.load_recording`). The recording frame nearest to
        ``t_k + skeleton_offset`` is drawn (the first / last frame before / after the
        recording). ``None``: the robot only, with the time as a caption strip on it.
    fps : float
        Frames per second of the animation, ``0 < fps <= GIF_MAX_FPS`` for a GIF.
    size : (int, int)
        ``(width, height)`` of the robot image, px. The skeleton panel has the same height and
        ``round(0.75 * height)`` px width, on the right.
    max_bytes : int or None
        Largest file accepted, bytes; a larger file is removed and ``ValueError`` is raised.
        ``None``: no limit.
    skeleton_offset : float, s
        Recording time minus run time (``t_rec = t + skeleton_offset``); 0 when the run's
        reference starts at the recording's first frame, as
        :func:`admit_course.teleop.pipeline.teleop_reference` builds it.
    arm : {"right", "left"}, optional
        The operator's arm drawn highlighted (shoulder, elbow, wrist, hand); default the
        plant's ``arm``.
    camera : dict, optional
        Extra keyword arguments of ``plant.render`` (``distance``, ``yaw``, ``pitch``, ``target``).

    Returns
    -------
    dict
        ``path`` (str), ``frames`` (int), ``fps`` (float), ``bytes`` (int, file size) and
        ``size`` ((width, height) of a whole frame as written, px; an MP4 frame is padded to even sizes).

    Raises
    ------
    ValueError
        A bad argument (named in the message): ``fps``, empty or mismatched ``t`` / ``q``,
        ``size``, ``max_bytes``, ``skeleton``, ``arm``, a ``path`` whose suffix has no writer
        or whose folder is missing; or a written file larger than ``max_bytes``.
    """
    path = _check_path(path)
    if isinstance(fps, bool) or not (isinstance(fps, (int, float, np.integer, np.floating))
                                     and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
    fps = float(fps)
    if path.suffix.lower() == ".gif" and fps > GIF_MAX_FPS:
        raise ValueError(f"fps = {fps:g} is above {GIF_MAX_FPS:g}, the most a GIF plays at its speed")
    try:
        width, height = (int(v) for v in size)
        ok = all(float(v) == int(v) for v in size)
    except (TypeError, ValueError):
        ok = False
    if not ok or width < 16 or height < 16:
        raise ValueError(f"size must be (width, height) in whole pixels, each >= 16, got {size!r}")
    if max_bytes is not None and not (isinstance(max_bytes, (int, np.integer)) and max_bytes > 0):
        raise ValueError(f"max_bytes must be a positive integer or None, got {max_bytes!r}")
    if not (hasattr(plant, "render") and hasattr(plant, "n")):
        raise ValueError(f"plant must be an admit_course.robot.baxter.Baxter (with .render and .n), got {type(plant).__name__}")
    t, q = _check_series(t, q, int(plant.n))
    arm = arm or getattr(plant, "arm", "right")
    if arm not in ("right", "left"):
        raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
    if not (isinstance(skeleton_offset, (int, float, np.integer, np.floating)) and math.isfinite(skeleton_offset)):
        raise ValueError(f"skeleton_offset must be a finite number of seconds, got {skeleton_offset!r}")
    skeleton = _check_skeleton(skeleton)
    camera = dict(camera or {})
    if {"width", "height", "q"} & camera.keys():
        raise ValueError(f"camera must not set width, height or q (given by size and q), got {sorted(camera)}")
    if camera.keys() - {"distance", "yaw", "pitch", "target"}:
        raise ValueError(f"camera takes distance, yaw, pitch and target only, got {sorted(camera)}")

    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    t_frames = t[0] + np.arange(n_frames) / fps
    q_idx = _nearest(t, t_frames)
    decimals = 2 if fps <= 50 else 3
    captions = [f"t = {tk:.{decimals}f} s" for tk in t_frames]

    if skeleton is not None:
        rec_t = np.asarray(skeleton.t, dtype=float)
        rec_idx = _nearest(rec_t, t_frames + float(skeleton_offset))
        panel_w = max(16, round(0.75 * height))
        stick = _stick_panel(skeleton, arm, rec_idx, panel_w, height)
    else:
        strip_h = max(10, round(0.08 * height))
        strip = _caption_strip(width, strip_h)

    frames = []
    for k in range(n_frames):
        robot = plant.render(width, height, q=q[q_idx[k]], **camera)
        if skeleton is not None:
            frames.append(np.concatenate([robot, stick(int(rec_idx[k]), captions[k])], axis=1))
        else:
            robot[:strip_h] = np.minimum(robot[:strip_h], strip(captions[k]))  # dark text over the image
            frames.append(robot)
    return _save(path, frames, fps, max_bytes)


# ----------------------------------------------------------------------------- the capstone's animation
def camera_matrices(width: int, height: int, distance: float = 2.2, yaw: float = 60.0, pitch: float = -20.0,
                    target=(0.4, -0.3, 0.3)) -> tuple[np.ndarray, np.ndarray]:
    """The view and projection matrices (4, 4) of :meth:`admit_course.robot.baxter.Baxter.render`'s
    camera (PyBullet's, column-major there, row-major here), so points can be drawn on its image."""
    import pybullet as p

    view = np.asarray(p.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0.0, 2), float)
    proj = np.asarray(p.computeProjectionMatrixFOV(50.0, width / height, 0.05, 10.0), float)
    return view.reshape(4, 4).T, proj.reshape(4, 4).T


def project(points, view: np.ndarray, proj: np.ndarray, width: int, height: int) -> np.ndarray:
    """World points (k, 3), m → image pixels (k, 2) (``x`` right, ``y`` down) of that camera:
    ``clip = P V [X, 1]``, normalised device coordinates ``clip[:3] / clip[3]``."""
    X = np.c_[np.asarray(points, float).reshape(-1, 3), np.ones(len(np.asarray(points).reshape(-1, 3)))]
    clip = X @ (proj @ view).T
    ndc = clip[:, :3] / clip[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height]


def write_capstone_animation(path, plant, res, model, skeleton, *, gripper: str, push_link: str, push_point,
                             joint: int, operator_arm: str, fps: float = 15.0, size=(960, 540),
                             max_bytes: int | None = None, t_end: float | None = None, gif=None) -> dict:
    """The capstone run as a film: Baxter (PyBullet's TinyRenderer) with the gripper's desired and
    actual paths traced up to the frame's time and the push drawn as an arrow at its point while
    it acts; the operator's skeleton with the mapped arm highlighted; a strip of one joint's ``τ̂``
    against the true external torque with a moving time cursor.

    Parameters
    ----------
    path : ``.mp4`` or ``.gif`` (:func:`animation_writers`); res : the run's SimResult;
    model : a rigid-body model of the plant's joints (kinematics only: the paths and the push point);
    skeleton : the recording; gripper, push_link : URDF links; push_point : (3,) m in the push link's frame;
    joint : index of the joint whose torque the strip shows; fps, size : frames per second and (width, height) px;
    t_end : the last time shown (default the run's end);
    gif : optional ``(path, width, fps, max_bytes)``: the same frames, every ``round(fps_film / fps)``-th,
    scaled to ``width`` px (Pillow's Lanczos), as a GIF for the book.

    Returns ``path``, ``frames``, ``fps``, ``bytes``, ``size``, ``robot_box`` (the robot panel's
    pixel box ``(x0, y0, x1, y1)`` in a frame) and, with ``gif``, ``gif`` (the same for it).
    """
    path = _check_path(path)
    width, height = (int(v) for v in size)
    if width < 160 or height < 90:
        raise ValueError(f"size must be at least (160, 90) px, got {size!r}")
    t = np.asarray(res.t, float)
    t_end = float(t[-1]) if t_end is None else min(float(t_end), float(t[-1]))
    n_frames = int(math.floor((t_end - t[0]) * fps + 1e-9)) + 1
    t_frames = t[0] + np.arange(n_frames) / fps
    idx = _nearest(t, t_frames)
    q, q_d = res["q"], res["q_d"]
    rw, rh = int(round(0.62 * width)), int(round(0.78 * height))        # the robot panel
    view, proj = camera_matrices(rw, rh)
    every = max(1, len(t) // 600)
    ks = np.arange(0, len(t), every)
    actual = project([model.link_pose(q[k], gripper)[:3, 3] for k in ks], view, proj, rw, rh)
    desired = project([model.link_pose(q_d[k], gripper)[:3, 3] for k in ks], view, proj, rw, rh)
    forces = res.meta.get("forces") or []
    F = np.asarray(forces[0]["force"], float) if forces else np.zeros(3)
    t_on, t_off = (forces[0]["t_start"], forces[0]["t_end"] or math.inf) if forces else (math.inf, math.inf)
    rec_idx = _nearest(np.asarray(skeleton.t, float), t_frames)
    panel_w = width - rw
    stick = _stick_panel(skeleton, operator_arm, rec_idx, panel_w, rh)

    # the torque strip's axes, ticks and curves do not move: drawn once (_Blit); what moves is
    # ``animated`` and drawn over them each frame in the order of a full draw (each panel's image,
    # then its lines, the arrow and its legend; the cursor under the strip's spines and legend)
    fig, canvas = _agg_figure(width, height)
    ax_r = fig.add_axes((0, 1 - rh / height, rw / width, rh / height))
    ax_r.set_axis_off()
    image = ax_r.imshow(np.zeros((rh, rw, 3), np.uint8), extent=(0, rw, rh, 0), animated=True)
    ax_r.set_xlim(0, rw)
    ax_r.set_ylim(rh, 0)
    line_d, = ax_r.plot([], [], "--", color="C0", lw=2, label="desired gripper path (q_d)", animated=True)
    line_a, = ax_r.plot([], [], "-", color="C3", lw=2, label="actual gripper path (q)", animated=True)
    legend_r = ax_r.legend(loc="lower left", fontsize=9, framealpha=0.8)
    legend_r.set_animated(True)
    arrow = [None]
    ax_s = fig.add_axes((rw / width, 1 - rh / height, panel_w / width, rh / height))
    ax_s.set_axis_off()
    skel = ax_s.imshow(np.zeros((rh, panel_w, 3), np.uint8), extent=(0, panel_w, rh, 0), animated=True)
    ax_t = fig.add_axes((0.07, 0.06, 0.9, 1 - rh / height - 0.11))
    ax_t.plot(t, res["tau_ext"][:, joint], color="k", lw=1.5, label="true external torque")
    ax_t.plot(t, res["tau_ext_hat"][:, joint], color="C1", lw=1.2, label="estimate τ̂ (no force sensor)")
    ax_t.set_xlim(t[0], t_end)
    name = res.meta.get("active", [f"joint {joint}"] * (joint + 1))[joint]
    ax_t.set_ylabel(f"{name}, N m", fontsize=9)
    ax_t.tick_params(labelsize=8)
    legend_t = ax_t.legend(loc="upper right", fontsize=8, ncol=2)
    legend_t.set_animated(True)
    cursor = ax_t.axvline(t[0], color="C2", lw=1.5, animated=True)
    spines = list(ax_t.spines.values())
    for spine in spines:
        spine.set_animated(True)
    caption = fig.text(0.01, 0.99, "", ha="left", va="top", fontsize=12, animated=True)
    blit = _Blit(fig, canvas, width, height)

    frames = []
    for k, tk in enumerate(t_frames):
        i = int(idx[k])
        image.set_data(plant.render(rw, rh, q=q[i]))
        upto = ks <= i
        line_d.set_data(desired[upto, 0], desired[upto, 1])
        line_a.set_data(actual[upto, 0], actual[upto, 1])
        if arrow[0] is not None:
            arrow[0].remove()
            arrow[0] = None
        pushing = t_on <= tk < t_off
        if pushing:
            T = model.link_pose(q[i], push_link)
            at = T[:3, :3] @ np.asarray(push_point, float) + T[:3, 3]
            tail, head = project([at - 0.03 * F, at], view, proj, rw, rh)       # 3 cm per newton
            arrow[0] = ax_r.annotate("", xy=head, xytext=tail, animated=True,
                                     arrowprops=dict(arrowstyle="-|>", color="C2", lw=3, mutation_scale=25))
        skel.set_data(stick(int(rec_idx[k]), ""))
        cursor.set_xdata([tk, tk])
        caption.set_text(f"t = {tk:.2f} s" + (f"   push {np.linalg.norm(F):.0f} N" if pushing else ""))
        frames.append(blit.render([image, line_d, line_a, arrow[0], legend_r, skel, cursor,
                                   *spines, legend_t, caption]))
    out = _save(path, frames, fps, max_bytes)
    out["robot_box"] = (0, 0, rw, rh)
    if gif is not None:
        from PIL import Image

        gpath, gwidth, gfps, gmax = gif
        gpath = _check_path(gpath)
        step = max(1, int(round(fps / gfps)))
        small = []
        for fr in frames[::step]:
            h = int(round(fr.shape[0] * gwidth / fr.shape[1]))
            small.append(np.asarray(Image.fromarray(fr).resize((int(gwidth), h), Image.LANCZOS)))
        out["gif"] = _save(gpath, small, fps / step, gmax)
    return out


def _save(path: Path, frames: list, fps: float, max_bytes: int | None) -> dict:
    """Write ``frames`` to ``path`` through a temporary file beside it (no half-written file left)."""
    tmp = _temp_beside(path)
    try:
        written = _write(tmp, path.suffix.lower(), frames, fps)
        n_bytes = os.path.getsize(tmp)
        if max_bytes is not None and n_bytes > max_bytes:
            raise ValueError(f"animation {str(path)!r} would be {n_bytes} bytes, more than max_bytes = {max_bytes} "
                             f"(lower fps or size); nothing written")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return {"path": str(path), "frames": len(frames), "fps": float(fps), "bytes": int(n_bytes), "size": written}
