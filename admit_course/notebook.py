"""The notebooks' plumbing: where their files are, their tables as text, a changed configuration.

A notebook stays about its equations and results; the chores it needs live here:

* :func:`data_path` names a file of the repository's ``data/`` folder (the shipped recordings,
  the real Kinect v2 recordings, the experiments' configurations), wherever the notebook runs from.
* :func:`animation_path` names a file in a folder the package owns, under the cache folder of
  :func:`admit_course.cache.cache_dir` (``$ADMIT_COURSE_CACHE``, else
  ``$XDG_CACHE_HOME/admit_course``, else ``~/.cache/admit_course``), so a notebook writes its
  GIF without temporary folders or paths of its own.
* :func:`format_table` lays out rows of numbers as a fixed-width text table.
* :func:`override` returns a copy of an experiment's configuration with some values changed,
  and refuses a key the configuration does not have (a misspelt key would otherwise change nothing).
* :func:`time_per_call_us` times a call, for the cost figures the notebooks print (never assert).
* :func:`pybullet_dynamics` asks the simulator itself for ``M(q)`` and ``C(q, q̇) q̇ + G(q)``, for
  the chapter that compares the nominal model with it.
* :func:`show_replay` writes a run's interactive 3-D replay (one offline page) to the animation
  folder and displays the link the book follows (:mod:`admit_course.book.replays`).
* :func:`tracking_requirements` names the requirements experiment B checks on every run and
  whether each run meets them.

>>> from admit_course.notebook import animation_path, data_path, format_table, override
>>> animation_path("teleop.gif").name
'teleop.gif'
>>> data_path("recordings", "fig9_elbow.csv").name
'fig9_elbow.csv'
>>> print(format_table(["run", "clip steps"], [["printed", 13933], ["proposed", 0]]))
run       clip steps
--------  ----------
printed        13933
proposed           0
>>> override({"duration": 20.0, "network": {"gamma_G": 0.001, "theta_G": 200.0}}, network={"gamma_G": 0.5})
{'duration': 20.0, 'network': {'gamma_G': 0.5, 'theta_G': 200.0}}
"""
from __future__ import annotations

import copy
import math
import numbers
import statistics
import time
from pathlib import Path

__all__ = ["ANIMATIONS", "DATA", "animation_path", "data_path", "format_table", "override",
           "time_per_call_us", "pybullet_dynamics", "tracking_requirements", "show_replay"]

#: sub-folder of the cache folder that holds the animations
ANIMATIONS = "animations"

#: the repository's data folder: ``recordings/`` (synthetic, with ground truth), ``kinect/`` (real
#: Kinect v2 recordings), ``experiments/`` (the experiments' TOML configurations)
DATA = Path(__file__).resolve().parents[1] / "data"


def data_path(*parts: str) -> Path:
    """Path of a file or folder under the repository's ``data/`` folder (:data:`DATA`).

    Parameters
    ----------
    *parts : str
        Path components below ``data/``, e.g. ``("recordings", "fig8_static.csv")`` or
        ``("kinect",)``; at least one. The result does not depend on the working directory.

    Returns
    -------
    pathlib.Path
        ``DATA.joinpath(*parts)``, which exists.

    Raises
    ------
    ValueError
        No part, an empty part, an absolute part or one that climbs out of ``data/`` (``..``).
    FileNotFoundError
        The path does not exist (the message lists what the folder above it holds).
    """
    if not parts:
        raise ValueError("data_path needs at least one path component, e.g. data_path('recordings')")
    for part in parts:
        if not isinstance(part, str) or not part.strip():
            raise ValueError(f"every path component must be a non-empty string, got {part!r}")
        if Path(part).is_absolute() or ".." in Path(part).parts:
            raise ValueError(f"path components must stay inside data/, got {part!r}")
    path = DATA.joinpath(*parts)
    if not path.exists():
        parent = path.parent
        while not parent.is_dir() and parent != DATA.parent:
            parent = parent.parent
        held = sorted(p.name for p in parent.iterdir()) if parent.is_dir() else []
        raise FileNotFoundError(f"{path} does not exist; {parent} holds {held}")
    return path


def animation_path(name: str) -> Path:
    """Path of the animation file ``name`` in the package's animation folder (created if missing).

    Parameters
    ----------
    name : str
        A bare file name with its suffix (``"teleop.gif"``); the suffix picks the writer of
        :func:`admit_course.teleop.animation.write_teleop_animation`.

    Returns
    -------
    pathlib.Path
        ``cache_dir() / "animations" / name``, with
        :func:`admit_course.cache.cache_dir` the package's cache folder.

    Raises
    ------
    ValueError
        ``name`` is empty, has no suffix, or holds a folder (``/``, ``\\``, ``..``).
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name must be a non-empty file name such as 'teleop.gif', got {name!r}")
    if "/" in name or "\\" in name or name in (".", "..") or Path(name).name != name:
        raise ValueError(f"name must be a bare file name without a folder, got {name!r}")
    if not Path(name).suffix or Path(name).stem == "":
        raise ValueError(f"name must have a stem and a suffix (e.g. '.gif'), got {name!r}")
    from admit_course.cache import cache_dir  # the package's one cache folder

    folder = cache_dir() / ANIMATIONS
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


def _cell(value, digits: int) -> str:
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()              # a NumPy array or scalar
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        value = float(value)
        if math.isnan(value) or math.isinf(value):
            return str(value)
        if value != 0 and (abs(value) < 10 ** (-digits + 1) or abs(value) >= 1e5):
            return f"{value:.{digits - 1}e}"
        return f"{value:.{digits}g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_cell(v, digits) for v in value)
    return str(value)


def format_table(header, rows, digits: int = 3, align: str | None = None) -> str:
    """A fixed-width text table; by default the first column left-aligned, the others right-aligned.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequences
        One sequence per row, as long as ``header``. Cells: ``None`` (printed ``—``), bool
        (``yes``/``no``), int, float (``digits`` significant digits; scientific notation
        below ``10**(1 - digits)`` or from ``1e5``), a list or tuple (its cells joined by
        ``", "``; a NumPy array or scalar counts as its ``tolist()``) or anything else (``str``).
    digits : int
        Significant digits of a float, ≥ 1.
    align : str, optional
        One character per column, ``"<"`` (left) or ``">"`` (right); default ``"<"`` then ``">"``.

    Raises
    ------
    ValueError
        A row whose length differs from the header's, ``digits < 1``, or a bad ``align``.
    """
    header = [str(h) for h in header]
    if not isinstance(digits, int) or digits < 1:
        raise ValueError(f"digits must be an integer >= 1, got {digits!r}")
    align = "<" + ">" * (len(header) - 1) if align is None else align
    if not isinstance(align, str) or len(align) != len(header) or set(align) - {"<", ">"}:
        raise ValueError(f"align must be one '<' or '>' per column ({len(header)}), got {align!r}")
    cells = []
    for i, row in enumerate(rows):
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"row {i} has {len(row)} cells, the header {len(header)}: {row!r}")
        cells.append([_cell(v, digits) for v in row])
    widths = [max([len(h)] + [len(r[j]) for r in cells]) for j, h in enumerate(header)]

    def line(items):
        return "  ".join(s.ljust(w) if a == "<" else s.rjust(w) for s, w, a in zip(items, widths, align)).rstrip()

    out = [line(header), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in cells]
    return "\n".join(out)



def override(config: dict, **changes) -> dict:
    """A copy of ``config`` with ``changes`` applied; ``config`` itself is left as it was.

    Parameters
    ----------
    config : dict
        A configuration as :func:`admit_course.experiments.load_config` returns it: values and
        nested tables (dicts).
    **changes
        Top-level keys of ``config`` with their new values. The value of a key whose current
        value is a table may be a dict: it changes only the keys it names, recursively
        (``network={"gamma_G": 0.5}`` keeps every other entry of ``config["network"]``); any other
        value replaces the current one.

    Returns
    -------
    dict
        A deep copy of ``config`` with the changes.

    Raises
    ------
    KeyError
        A key (at any depth) that the configuration does not have; the message names its path and
        the keys available there.
    """
    out = copy.deepcopy(config)
    _merge(out, changes, "")
    return out


def _merge(target: dict, changes: dict, where: str) -> None:
    for key, value in changes.items():
        path = f"{where}{key}"
        if key not in target:
            raise KeyError(f"{path!r} is not in the configuration; keys there: {sorted(target)}")
        if isinstance(target[key], dict) and isinstance(value, dict):
            _merge(target[key], value, f"{path}.")
        else:
            target[key] = copy.deepcopy(value)


def time_per_call_us(fn, *args, reps: int = 2000, rounds: int = 5) -> float:
    """Microseconds per call of ``fn(*args)``: the median over ``rounds`` of the mean of ``reps`` calls.

    The median of a few rounds is robust to a round slowed down by other work on the machine; the
    result depends on the machine and its load, so notebooks print it and never assert on it.

    Raises
    ------
    ValueError
        ``reps`` or ``rounds`` is not a positive integer.
    """
    for name, value in (("reps", reps), ("rounds", rounds)):
        if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn(*args)
        times.append((time.perf_counter() - t0) / reps * 1e6)
    return float(statistics.median(times))


def pybullet_dynamics(plant, q, qd):
    """PyBullet's own ``(M, C q̇ + G)`` of ``plant`` (a :class:`~admit_course.robot.baxter.Baxter`)
    at ``q, q̇`` of its active joints: the mass matrix and the inverse dynamics at zero
    acceleration, in the simulator's client."""
    import numpy as np
    import pybullet as p

    cid = plant._client
    M = np.array(p.calculateMassMatrix(plant.body, list(q), physicsClientId=cid))
    h = np.array(p.calculateInverseDynamics(plant.body, list(q), list(qd), [0.0] * len(q),
                                            physicsClientId=cid))
    return M, h


def tracking_requirements(metrics: dict) -> tuple[list[str], dict]:
    """``(names, met)``: the requirements experiment B checks (in order) and, per run, whether it
    meets each (``True``, ``False`` or ``None`` where a requirement does not apply), from the
    metrics of :func:`admit_course.experiments.tracking.all_metrics`."""
    from admit_course.experiments import tracking

    return list(tracking.ACCEPTANCE_LINES), metrics["acceptance"]


def block_diagram():
    """The paper's scheme as a drawn block diagram (a matplotlib figure): operator and Kinect,
    geometry-vector angles, admittance, controller with the funnel, Baxter, momentum observer."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    fig, ax = plt.subplots(figsize=(11, 4.2))
    ax.set_xlim(0, 11)
    ax.set_ylim(0, 4.2)
    ax.axis("off")
    boxes = {
        "kinect": (0.1, 2.6, "operator +\nKinect v2", "#dddddd"),
        "angles": (2.0, 2.6, "geometry-vector\nangles, eqs. (1)–(3)", "#cfe2f3"),
        "adm": (4.2, 2.6, "admittance\neq. (19)", "#d9ead3"),
        "ctrl": (6.4, 2.6, "RBF-NN controller +\nfunnel, eqs. (20)–(40)", "#fce5cd"),
        "robot": (8.9, 2.6, "Baxter\neq. (4)", "#eeeeee"),
        "obs": (6.4, 0.4, "momentum observer,\nRiccati gain, eqs. (4)–(18)", "#ead1dc"),
    }
    w, h = 1.8, 1.0
    for key, (x, y, text, colour) in boxes.items():
        width = 2.1 if key in ("ctrl", "obs") else w
        ax.add_patch(FancyBboxPatch((x, y), width, h, boxstyle="round,pad=0.05", fc=colour, ec="0.3"))
        ax.text(x + width / 2, y + h / 2, text, ha="center", va="center", fontsize=9)

    def arrow(p0, p1, label="", where=(0, 0.12)):
        ax.add_patch(FancyArrowPatch(p0, p1, arrowstyle="-|>", mutation_scale=12, lw=1.2, color="0.2"))
        if label:
            ax.text((p0[0] + p1[0]) / 2 + where[0], (p0[1] + p1[1]) / 2 + where[1], label,
                    ha="center", fontsize=10)

    arrow((1.9, 3.1), (2.0, 3.1), "")
    arrow((3.8, 3.1), (4.2, 3.1), r"$q_d$")
    arrow((6.0, 3.1), (6.4, 3.1), r"$q_r$")
    arrow((8.5, 3.1), (8.9, 3.1), r"$\tau$")
    arrow((10.7, 3.1), (10.85, 3.1))
    ax.text(10.6, 2.35, r"$q,\ \dot q$", fontsize=10)
    arrow((9.8, 2.6), (8.5, 0.9), r"$q,\dot q,\tau$", where=(0.45, 0.0))
    arrow((6.4, 0.9), (5.1, 2.6), r"$\hat\tau_{ext}$", where=(-0.45, 0.0))
    arrow((9.9, 3.9), (9.9, 3.6), r"$\tau_{ext}$ (a push)", where=(0.0, 0.15))
    ax.set_title("The paper's scheme: the loop closes on the robot at 1 kHz; the Kinect's skeletons arrive at 30 Hz", fontsize=11)
    return fig


def sliders(draw, **ranges):
    """Draw ``draw(**defaults)`` once as a plain figure (what the book shows), then the same
    figure under ipywidgets sliders (what a reader moves in Jupyter).

    ``ranges``: per keyword argument of ``draw``, ``(low, high)`` or ``(low, high, step)``; the
    slider starts at ``draw``'s default value. Headless (nbval, nbconvert) the sliders are built
    and drawn once; nothing waits for input.
    """
    import inspect

    import ipywidgets as widgets
    from IPython.display import display

    defaults = {k: v.default for k, v in inspect.signature(draw).parameters.items()
                if v.default is not inspect.Parameter.empty}
    for name in ranges:
        if name not in defaults:
            raise ValueError(f"sliders: {name!r} is not a keyword argument of {draw.__name__} with a default")
    draw(**defaults)
    controls = {}
    for name, r in ranges.items():
        lo, hi = float(r[0]), float(r[1])
        step = float(r[2]) if len(r) > 2 else (hi - lo) / 100.0
        controls[name] = widgets.FloatSlider(value=float(defaults[name]), min=lo, max=hi, step=step,
                                             description=name, continuous_update=False,
                                             readout_format=".3g")
    display(widgets.interactive(draw, **controls))


def show_replay(name: str, res, arm: str, active, gripper: str, fps: float = 15.0, rate: float = 100.0, model=None):
    """Write the interactive 3-D replay of the run ``res`` to the animation folder as ``name`` (one
    self-contained page) and return its link for ``display``; see
    :func:`admit_course.book.replays.show_replay`."""
    from admit_course.book.replays import show_replay as _show

    return _show(name, res, arm, active, gripper, fps=fps, rate=rate, model=model)
