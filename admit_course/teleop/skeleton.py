"""Kinect v2 skeletons: the 25-joint schema, a :class:`Recording`, loaders and a writer.

The paper's desired trajectory starts from Kinect v2 skeleton points (§II-B, Fig. 4): every
frame gives 25 joints as 3-D points in the camera frame (metres, right-handed, ``z`` along the
sensor's optical axis, ``y`` up, ``x`` to the sensor's left) with a tracking state
(0 not tracked, 1 inferred, 2 tracked).

Three file formats are read (:func:`load_recording` detects the format from the content, or
takes ``fmt``):

``"kinect_csv"``
    The CSV of the real recordings in ``../shared/kinect/`` (Microsoft LabanotationSuite): one
    frame per line, no header, 101 fields: a timestamp in Kinect ticks (100 ns), then
    25 x (x, y, z, state). A trailing comma is allowed.
``"ntu"``
    The NTU RGB+D ``.skeleton`` text format: frame count, then per frame a body count and per
    body one line of 10 body fields, a joint count (25) and 25 lines of 12 joint fields
    (``x y z depthX depthY colorX colorY orientW orientX orientY orientZ state``). It has no
    timestamps: frames are taken 1/30 s apart.
``"admit"``
    The project's own format (files in ``data/recordings/``): ``#``-comment lines first (the
    first is ``# admit-course skeleton v1``; ``# key: value`` lines are metadata), one header
    line ``t,SpineBase_x,SpineBase_y,SpineBase_z,SpineBase_state,...`` and one line per frame
    (``t`` in seconds). Written by :func:`save_recording`.

Every loader raises :class:`SkeletonFormatError` (a ``ValueError``) naming the file, the line
and what was wrong (field count, non-numeric field, bad state, truncated file).
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "JOINTS", "JOINT_INDEX", "N_JOINTS", "NOT_TRACKED", "INFERRED", "TRACKED", "KINECT_TICK",
    "SkeletonFormatError", "Recording", "load_recording", "load_kinect_csv", "load_ntu",
    "load_admit", "save_recording", "detect_format",
]

#: Kinect v2 joint names, in the SDK's ``JointType`` order (index = position in this tuple).
JOINTS = (
    "SpineBase", "SpineMid", "Neck", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)
#: joint name -> index
JOINT_INDEX = {name: i for i, name in enumerate(JOINTS)}
N_JOINTS = len(JOINTS)
#: tracking states of the Kinect SDK (``TrackingState``)
NOT_TRACKED, INFERRED, TRACKED = 0, 1, 2
#: one Kinect timestamp tick, s (100 ns)
KINECT_TICK = 1e-7
#: frame period assumed for formats without timestamps (NTU RGB+D), s
NTU_FRAME_PERIOD = 1.0 / 30.0

_ADMIT_MAGIC = "# admit-course skeleton v1"


class SkeletonFormatError(ValueError):
    """A skeleton file or array that cannot be read; the message names file, line/frame, field."""


@dataclass(frozen=True)
class Recording:
    """A skeleton recording: ``T`` frames of the 25 Kinect v2 joints.

    Attributes
    ----------
    t : (T,) ndarray, s
        Frame times, strictly increasing (not necessarily uniform: Kinect frames jitter and
        drop).
    positions : (T, 25, 3) ndarray, m
        Joint positions in the Kinect camera frame, indexed by :data:`JOINTS`. May be
        non-finite (NaN) only where the state is :data:`NOT_TRACKED` (checked: a loader never
        invents coordinates, and :func:`save_recording` always writes a readable file).
    states : (T, 25) ndarray of int
        Tracking state per joint and frame: 0 not tracked, 1 inferred, 2 tracked.
    meta : dict
        Free metadata (source file, format, generator parameters).
    """

    t: np.ndarray
    positions: np.ndarray
    states: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.t, float)
        pos = np.asarray(self.positions, float)
        st = np.asarray(self.states)
        if t.ndim != 1 or t.size < 1:
            raise SkeletonFormatError(f"Recording t must be a non-empty 1-D array, got shape {t.shape}")
        if pos.shape != (t.size, N_JOINTS, 3):
            raise SkeletonFormatError(
                f"Recording positions must have shape ({t.size}, {N_JOINTS}, 3), got {pos.shape}")
        if st.shape != (t.size, N_JOINTS):
            raise SkeletonFormatError(f"Recording states must have shape ({t.size}, {N_JOINTS}), got {st.shape}")
        if not np.all(np.isfinite(t)):
            raise SkeletonFormatError("Recording t contains non-finite times")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 1
            raise SkeletonFormatError(f"Recording t must be strictly increasing (frame {k}: {t[k]} after {t[k-1]})")
        if not np.all(np.isin(st, (NOT_TRACKED, INFERRED, TRACKED))):
            k, j = np.argwhere(~np.isin(st, (NOT_TRACKED, INFERRED, TRACKED)))[0]
            raise SkeletonFormatError(f"frame {k}, joint {JOINTS[j]}: tracking state {st[k, j]} not in 0/1/2")
        bad = ~np.all(np.isfinite(pos), axis=-1) & (st != NOT_TRACKED)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise SkeletonFormatError(f"frame {k}, joint {JOINTS[j]}: non-finite coordinates {pos[k, j].tolist()} "
                                      f"with tracking state {st[k, j]} (only untracked joints may be NaN)")
        st = st.astype(np.int8)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "states", st)

    def __len__(self) -> int:
        return self.t.size

    @property
    def rate(self) -> float:
        """Mean frame rate, Hz (``nan`` for a single frame)."""
        return float((self.t.size - 1) / (self.t[-1] - self.t[0])) if self.t.size > 1 else float("nan")

    def joint(self, name: str) -> np.ndarray:
        """Positions ``(T, 3)`` (m) of joint ``name``."""
        return self.positions[:, _index(name)]

    def state(self, name: str) -> np.ndarray:
        """Tracking states ``(T,)`` of joint ``name``."""
        return self.states[:, _index(name)]


def _index(name: str) -> int:
    try:
        return JOINT_INDEX[name]
    except KeyError:
        raise ValueError(f"unknown Kinect joint {name!r}; known: {', '.join(JOINTS)}") from None


# ----------------------------------------------------------------------------- detection
def detect_format(path: str | Path) -> str:
    """``"admit"``, ``"ntu"`` or ``"kinect_csv"`` from the first non-blank line of ``path``."""
    path = Path(path)
    first = next((ln.strip() for ln in _read_text(path).splitlines() if ln.strip()), "")
    if first.startswith("#"):
        return "admit"
    if "," in first:
        return "kinect_csv"
    if first and all(tok.lstrip("-").isdigit() for tok in first.split()) and len(first.split()) == 1:
        return "ntu"
    raise SkeletonFormatError(f"{path}: cannot detect the skeleton format from its first line {first[:60]!r}")


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise FileNotFoundError(f"skeleton file not found: {path}")
    if path.stat().st_size == 0:
        raise SkeletonFormatError(f"{path}: file is empty")
    try:
        return path.read_text(encoding="utf-8-sig")  # a byte-order mark is dropped
    except UnicodeDecodeError as exc:
        raise SkeletonFormatError(f"{path}: not a text file ({exc.reason} at byte {exc.start})") from None


def load_recording(path: str | Path, fmt: str | None = None) -> Recording:
    """Read a skeleton recording, format detected (:func:`detect_format`) or named.

    Parameters
    ----------
    path : path-like
    fmt : {"kinect_csv", "ntu", "admit"}, optional
    """
    path = Path(path)
    fmt = fmt or detect_format(path)
    loaders = {"kinect_csv": load_kinect_csv, "ntu": load_ntu, "admit": load_admit}
    if fmt not in loaders:
        raise ValueError(f"unknown skeleton format {fmt!r}; known: {sorted(loaders)}")
    return loaders[fmt](path)


def _parse_fields(path: Path, lineno: int, fields: list[str], what: str) -> np.ndarray:
    try:
        return np.array([float(f) for f in fields])
    except ValueError:
        bad = next(f for f in fields if not _is_float(f))
        what = f" {what}" if what else ""
        raise SkeletonFormatError(f"{path}: line {lineno}: non-numeric{what} field {bad!r}") from None


def _hint(found: int, expected: int) -> str:
    return " (truncated line?)" if found < expected else ""


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _joint_block(path: Path, lineno: int, vals: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """``vals`` = 25 x (x, y, z, state) -> positions (25, 3), states (25,), checked."""
    block = vals.reshape(N_JOINTS, 4)
    pos, st = block[:, :3].copy(), np.zeros(N_JOINTS, np.int8)
    for j in range(N_JOINTS):
        pos[j], st[j] = _check_joint(path, lineno, frame, j, block[j, :3], block[j, 3])
    return pos, st


def _check_joint(path, lineno, frame, j, xyz, state) -> tuple[np.ndarray, int]:
    if state not in (0, 1, 2):
        raise SkeletonFormatError(
            f"{path}: line {lineno} (frame {frame}), joint {JOINTS[j]}: tracking state {state:g} not in 0/1/2")
    if not np.all(np.isfinite(xyz)) and state != NOT_TRACKED:
        raise SkeletonFormatError(
            f"{path}: line {lineno} (frame {frame}), joint {JOINTS[j]}: non-finite coordinates "
            f"{np.asarray(xyz).tolist()} with tracking state {int(state)} (only untracked joints may be NaN)")
    return np.asarray(xyz, float), int(state)


def _frame_lines(path: Path, lines: list[str], first_lineno: int, layout: str = "",
                 trailing_comma: bool = False) -> tuple[np.ndarray, list, list]:
    """Parse comma-separated frame lines ``time, 25 x (x, y, z, state)``; blank lines skipped.

    Returns the times (as written, (T,)), positions and states per frame. ``layout`` is added
    to the field-count message; ``trailing_comma`` allows one empty last field.
    """
    n_fields = 1 + 4 * N_JOINTS
    times, P, S = [], [], []
    for lineno, line in enumerate(lines, start=first_lineno):
        line = line.strip()
        if not line:
            continue
        fields = line.split(",")
        if trailing_comma and fields[-1].strip() == "":
            fields = fields[:-1]
        if len(fields) != n_fields:
            raise SkeletonFormatError(
                f"{path}: line {lineno}: expected {n_fields} fields{layout}, "
                f"found {len(fields)}{_hint(len(fields), n_fields)}")
        vals = _parse_fields(path, lineno, fields, "")
        if not np.isfinite(vals[0]):
            raise SkeletonFormatError(f"{path}: line {lineno} (frame {len(times)}): non-finite time {fields[0]!r}")
        pos, st = _joint_block(path, lineno, vals[1:], len(times))
        times.append(vals[0])
        P.append(pos)
        S.append(st)
    if not times:
        raise SkeletonFormatError(f"{path}: no frames")
    return np.array(times), P, S


def load_kinect_csv(path: str | Path) -> Recording:
    """Read the real-recording CSV (``../shared/kinect/``): ticks + 25 x (x, y, z, state).

    Times are ``(ticks - ticks[0]) * 1e-7`` s. Blank lines are skipped; a line with another
    field count (e.g. a truncated last line) raises :class:`SkeletonFormatError`.
    """
    path = Path(path)
    ticks, P, S = _frame_lines(path, _read_text(path).splitlines(), 1, " (timestamp + 25 joints x 4)",
                               trailing_comma=True)
    return _make(path, (ticks - ticks[0]) * KINECT_TICK, P, S, "kinect_csv")


def _make(path, t, P, S, fmt, meta=None) -> Recording:
    t = np.asarray(t, float)
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise SkeletonFormatError(f"{path}: frame {k}: time {t[k]:.6f} s does not increase (previous {t[k-1]:.6f} s)")
    m = {"source": str(path), "format": fmt}
    m.update(meta or {})
    return Recording(t, np.array(P), np.array(S), m)


def load_ntu(path: str | Path, body: int = 0) -> Recording:
    """Read an NTU RGB+D ``.skeleton`` file; frames 1/30 s apart.

    Parameters
    ----------
    body : int
        Which body of each frame to keep (0 = the first listed). A frame without that body
        becomes all joints :data:`NOT_TRACKED` with NaN positions (documented safe behaviour:
        the geometry marks those frames invalid, the conditioning bridges them).
    """
    path = Path(path)
    if not (isinstance(body, (int, np.integer)) and body >= 0):
        raise ValueError(f"body must be a non-negative integer index, got {body!r}")
    lines = [ln.strip() for ln in _read_text(path).splitlines()]
    pos_ = [0]

    def nxt(what: str) -> tuple[int, list[str]]:
        while pos_[0] < len(lines) and not lines[pos_[0]]:
            pos_[0] += 1
        if pos_[0] >= len(lines):
            raise SkeletonFormatError(f"{path}: truncated file: expected {what} after line {len(lines)}")
        pos_[0] += 1
        return pos_[0], lines[pos_[0] - 1].split()

    def ints(what: str) -> int:
        ln, f = nxt(what)
        if len(f) != 1 or not f[0].isdigit():
            raise SkeletonFormatError(f"{path}: line {ln}: expected {what} (one integer), found {' '.join(f)[:60]!r}")
        return int(f[0])

    n_frames = ints("the frame count")
    P, S = [], []
    for k in range(n_frames):
        n_bodies = ints(f"the body count of frame {k}")
        pos = np.full((N_JOINTS, 3), np.nan)
        st = np.zeros(N_JOINTS, np.int8)
        for b in range(n_bodies):
            ln, f = nxt(f"the body line of frame {k}")
            if len(f) != 10:
                raise SkeletonFormatError(f"{path}: line {ln} (frame {k}, body {b}): expected 10 body fields, found {len(f)}")
            n_j = ints(f"the joint count of frame {k}")
            if n_j != N_JOINTS:
                raise SkeletonFormatError(f"{path}: frame {k}, body {b}: expected {N_JOINTS} joints, found {n_j}")
            for j in range(N_JOINTS):
                ln, f = nxt(f"joint {JOINTS[j]} of frame {k}")
                if len(f) != 12:
                    raise SkeletonFormatError(
                        f"{path}: line {ln} (frame {k}), joint {JOINTS[j]}: expected 12 fields, found {len(f)} (truncated line?)")
                v = _parse_fields(path, ln, f, f"joint {JOINTS[j]}")
                if b == body:
                    pos[j], st[j] = _check_joint(path, ln, k, j, v[:3], v[11])
        P.append(pos)
        S.append(st)
    if n_frames == 0:
        raise SkeletonFormatError(f"{path}: no frames")
    return _make(path, np.arange(n_frames) * NTU_FRAME_PERIOD, P, S, "ntu", {"body": body})


def _admit_header() -> list[str]:
    cols = ["t"]
    for name in JOINTS:
        cols += [f"{name}_x", f"{name}_y", f"{name}_z", f"{name}_state"]
    return cols


def load_admit(path: str | Path) -> Recording:
    """Read the project's own format (see the module docstring); metadata into ``meta``."""
    path = Path(path)
    text = _read_text(path)
    lines = text.splitlines()
    if not lines or lines[0].strip() != _ADMIT_MAGIC:
        raise SkeletonFormatError(f"{path}: line 1: expected {_ADMIT_MAGIC!r}")
    meta: dict = {}
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        body = lines[i][1:].strip()
        if ":" in body:
            key, val = body.split(":", 1)
            meta[key.strip()] = val.strip()
        i += 1
    if i >= len(lines) or lines[i].strip().split(",") != _admit_header():
        raise SkeletonFormatError(f"{path}: line {i + 1}: expected the header line 't,SpineBase_x,...'")
    t, P, S = _frame_lines(path, lines[i + 1:], i + 2)
    return _make(path, t, P, S, "admit", meta)


def save_recording(rec: Recording, path: str | Path, *, meta: dict | None = None, decimals: int = 5) -> Path:
    """Write ``rec`` in the project's format (:func:`load_admit` reads it back).

    Positions are written with ``decimals`` decimals (m; 5 = 10 micrometres), times with 6.
    ``meta`` (merged over ``rec.meta``) is written as ``# key: value`` lines (one line each,
    values converted with ``str``).
    """
    path = Path(path)
    m = {k: v for k, v in rec.meta.items() if k not in ("source", "format")}
    m.update(meta or {})
    buf = io.StringIO()
    buf.write(_ADMIT_MAGIC + "\n")
    buf.write("# units: t in s, x y z in m (Kinect camera frame), state 0 not tracked / 1 inferred / 2 tracked\n")
    for k, v in m.items():
        buf.write(f"# {k}: {str(v).replace(chr(10), ' ')}\n")
    buf.write(",".join(_admit_header()) + "\n")
    for k in range(len(rec)):
        row = [f"{rec.t[k]:.6f}"]
        for j in range(N_JOINTS):
            row += [("nan" if not np.isfinite(c) else f"{c:.{decimals}f}") for c in rec.positions[k, j]]
            row.append(str(int(rec.states[k, j])))
        buf.write(",".join(row) + "\n")
    path.write_text(buf.getvalue(), encoding="utf-8")
    return path
