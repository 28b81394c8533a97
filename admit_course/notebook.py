"""Plumbing of notebook 09 (the capstone): where its animation goes, and its tables as text.

The notebook stays about the scheme; the two chores it needs live here:

* :func:`animation_path` names a file in a folder the package owns, under the cache folder of
  :func:`admit_course.robot.dynamics_symbolic.cache_dir` (``$ADMIT_COURSE_CACHE``, else
  ``$XDG_CACHE_HOME/admit_course``, else ``~/.cache/admit_course``), so a notebook writes its
  GIF without temporary folders or paths of its own.
* :func:`format_table` lays out rows of numbers as a fixed-width text table.

>>> from admit_course.notebook import animation_path, format_table
>>> animation_path("teleop.gif").name
'teleop.gif'
>>> print(format_table(["run", "clip steps"], [["printed", 13933], ["proposed", 0]]))
run       clip steps
--------  ----------
printed        13933
proposed           0
"""
from __future__ import annotations

import math
import numbers
from pathlib import Path

__all__ = ["ANIMATIONS", "animation_path", "format_table"]

#: sub-folder of the cache folder that holds the animations
ANIMATIONS = "animations"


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
        :func:`admit_course.robot.dynamics_symbolic.cache_dir` the package's cache folder.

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
    from admit_course.robot.dynamics_symbolic import cache_dir  # the package's one cache folder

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
