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
    timestamps: frames are taken 1/30 s apart. A file holding more frames than its count says is
    refused, naming both (a count too high is a truncated file, also refused).
``"admit"``
    The project's own format (files in ``data/recordings/``): ``#``-comment lines first (the
    first is ``# admit-course skeleton v1``; ``# key: value`` lines are metadata), one header
    line ``t,SpineBase_x,SpineBase_y,SpineBase_z,SpineBase_state,...`` and one line per frame
    (``t`` in seconds). Written by :func:`save_recording`.

Every loader raises :class:`SkeletonFormatError` (a ``ValueError``) naming the file, the line
and what was wrong (field count, non-numeric field, bad state, truncated file). A file larger than
:data:`MAX_RECORDING_BYTES` is refused before it is read.

**Timestamps in the wrong unit.** A file's timestamps are read in its format's unit (Kinect
ticks of 100 ns for ``"kinect_csv"``, seconds for ``"admit"``) and the median frame interval is
checked against the sensor's frame rate (:data:`FRAME_RATE_RANGE`: a Kinect v2 records at 30 Hz,
15 Hz in low light). Timestamps written in another unit (milliseconds, microseconds, seconds
where ticks are expected, ...) are off by a factor of at least 10 and give 3 Hz or 300 kHz: the
loader refuses them (:class:`TimeUnitError`, its ``unit`` the unit that gives a Kinect frame
rate) and names that unit. ``time_unit`` (one of :data:`TIME_UNITS`) reads them in that unit
instead; an explicit unit is trusted (no rate check; :func:`frame_rate_problem` tells a caller
whether a recording read so has a Kinect's frame rate).

**Jumps.** :func:`reject_jumps` marks a joint sample *not tracked* where the joint would have
moved faster than :data:`MAX_JOINT_SPEED` (10 m/s) since its last plausible sample: a Kinect
joint that jumps to a wrong place for a frame (a one-frame coordinate outlier) is removed and
counted, and the conditioning bridges it like any untracked sample.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from admit_course import atomic, checks

__all__ = [
    "JOINTS", "JOINT_INDEX", "N_JOINTS", "NOT_TRACKED", "INFERRED", "TRACKED", "KINECT_TICK",
    "SkeletonFormatError", "TimeUnitError", "Recording", "load_recording", "load_kinect_csv", "load_ntu",
    "load_admit", "save_recording", "detect_format", "TIME_UNITS", "FRAME_RATE_RANGE", "MAX_JOINT_SPEED",
    "reject_jumps", "frame_rate_problem", "RESERVED_META", "MAX_RECORDING_BYTES",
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

#: timestamp units a file may use, in seconds per unit (``"tick"``: the Kinect SDK's 100 ns)
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "tick": KINECT_TICK, "ns": 1e-9}
_UNIT_NAMES = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "tick": "Kinect ticks (100 ns)",
               "ns": "nanoseconds"}
#: frame rates (Hz) a file's timestamps may give, from the median frame interval: a Kinect v2
#: records at 30 Hz (15 Hz in low light). A timestamp unit off by 10x or more from the true one
#: gives 3 Hz or 300 Hz and more, outside this range.
FRAME_RATE_RANGE = (5.0, 120.0)
#: fastest plausible motion of a point of the operator's arm, m/s. No point of the arm of an
#: operator standing in front of the sensor moves faster: a boxer's straight punch peaks near
#: 10 m/s and fast gestures stay below 5 m/s (the shipped real recordings: at most 6.2 m/s at a
#: hand, 9 m/s at the noisiest point, a hand tip); only a throw's last instants go beyond. A Kinect
#: joint that moves faster between two frames was mis-tracked (a jump to a wrong place, a
#: coordinate glitch). At 30 Hz the bound is 0.33 m per frame: smaller outliers cannot be told
#: from fast motion by speed (the Kalman filter's measurement noise attenuates them).
MAX_JOINT_SPEED = 10.0


class SkeletonFormatError(ValueError):
    """A skeleton file or array that cannot be read; the message names file, line/frame, field."""


class TimeUnitError(SkeletonFormatError):
    """A file's timestamps are not in the unit they are read in. ``unit`` is the key of
    :data:`TIME_UNITS` that gives a Kinect frame rate (``None``: no unit does)."""

    def __init__(self, message: str, unit: str | None = None):
        super().__init__(message)
        self.unit = unit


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
        _check_state_type(st)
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


def _check_state_type(st: np.ndarray) -> None:
    """Tracking states must be integers (an int array, or whole floats): a string ``"2"`` or a
    bool is refused, naming the first such entry."""
    if st.dtype.kind in "iu" or st.size == 0:
        return
    if st.dtype.kind == "f":
        bad = ~(np.isfinite(st) & (st == np.round(st)))
    else:
        flat = st.reshape(-1)
        bad = np.array([isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer))
                        and not (isinstance(v, (float, np.floating)) and float(v).is_integer())
                        for v in flat]).reshape(st.shape)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        v = st[k, j]
        raise SkeletonFormatError(f"frame {k}, joint {JOINTS[j]}: tracking state {v!r} ({type(v).__name__}) must be "
                                  f"an integer: 0 not tracked, 1 inferred, 2 tracked")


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


#: largest recording read (bytes): an hour of the Kinect CSV at 30 Hz is about 90 MB
MAX_RECORDING_BYTES = 512 << 20


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise FileNotFoundError(f"skeleton file not found: {path}")
    size = path.stat().st_size
    if size == 0:
        raise SkeletonFormatError(f"{path}: file is empty")
    if size > MAX_RECORDING_BYTES:
        raise SkeletonFormatError(f"{path}: {size / 2**20:.0f} MiB, more than a recording may be "
                                  f"({MAX_RECORDING_BYTES / 2**20:.0f} MiB, over five hours of Kinect frames): not read")
    try:
        return path.read_text(encoding="utf-8-sig")  # a byte-order mark is dropped
    except UnicodeDecodeError as exc:
        raise SkeletonFormatError(f"{path}: not a text file ({exc.reason} at byte {exc.start})") from None


def load_recording(path: str | Path, fmt: str | None = None, time_unit: str | None = None) -> Recording:
    """Read a skeleton recording, format detected (:func:`detect_format`) or named.

    Parameters
    ----------
    path : path-like
    fmt : {"kinect_csv", "ntu", "admit"}, optional
    time_unit : one of :data:`TIME_UNITS`, optional
        Unit of the file's timestamps; default the format's own (ticks, seconds), checked against
        :data:`FRAME_RATE_RANGE` (module docstring). NTU files have no timestamps.
    """
    path = Path(path)
    fmt = fmt or detect_format(path)
    loaders = {"kinect_csv": load_kinect_csv, "ntu": load_ntu, "admit": load_admit}
    if fmt not in loaders:
        raise ValueError(f"unknown skeleton format {fmt!r}; known: {sorted(loaders)}")
    if fmt == "ntu":
        if time_unit is not None:
            raise ValueError(f"{path}: an NTU .skeleton file has no timestamps (frames are 1/30 s apart): "
                             f"time_unit={time_unit!r} does not apply")
        return load_ntu(path)
    return loaders[fmt](path, time_unit=time_unit)


def _check_unit(time_unit: str | None, default: str) -> tuple[str, bool]:
    """``(unit, checked)``: the unit to read timestamps in and whether the frame rate is checked."""
    if time_unit is None:
        return default, True
    if time_unit not in TIME_UNITS:
        raise ValueError(f"time_unit must be one of {sorted(TIME_UNITS)}, got {time_unit!r}")
    return time_unit, False


def frame_rate_problem(t, unit: str) -> tuple[str, str | None] | None:
    """Whether timestamps read in ``unit`` give a Kinect's frame rate (:data:`FRAME_RATE_RANGE`).

    ``t`` are the frame times in seconds as read in ``unit`` (a :class:`Recording`'s ``t``, or
    the file's numbers times ``TIME_UNITS[unit]``). Returns ``None`` if the median frame interval
    gives a rate inside the range (or there are fewer than two increasing frames); otherwise
    ``(what is wrong, the unit that gives a Kinect frame rate or None)``.
    """
    if unit not in TIME_UNITS:
        raise ValueError(f"unit must be one of {sorted(TIME_UNITS)}, got {unit!r}")
    d = np.diff(np.asarray(t, float))
    d = d[d > 0]
    if d.size == 0:
        return None
    med = float(np.median(d))           # s, as read in unit
    lo, hi = FRAME_RATE_RANGE
    rate = 1.0 / med
    if lo <= rate <= hi:
        return None
    raw = med / TIME_UNITS[unit]        # the interval as written in the file
    fits = {u: 1.0 / (raw * f) for u, f in TIME_UNITS.items() if lo <= 1.0 / (raw * f) <= hi}
    problem = (f"the timestamps are not in {_UNIT_NAMES[unit]}: read so, the median frame interval is "
               f"{med:.3g} s ({rate:.3g} Hz), but a Kinect v2 records at 30 Hz (15 Hz in low light)")
    if not fits:
        return f"{problem}; no unit of {sorted(TIME_UNITS)} gives {lo:g}-{hi:g} Hz", None
    guess = min(fits, key=lambda u: abs(np.log(fits[u] / 30.0)))
    return (f"{problem}; read as {_UNIT_NAMES[guess]} they give {fits[guess]:.3g} Hz: the file's timestamps "
            f"are in {_UNIT_NAMES[guess]} (time unit {guess!r})"), guess


def _seconds(path: Path, raw: np.ndarray, unit: str, checked: bool) -> np.ndarray:
    """Timestamps ``raw`` (as written, in ``unit``) -> seconds from the first frame; the median
    frame interval checked against :data:`FRAME_RATE_RANGE` if ``checked`` (module docstring)."""
    t = (raw - raw[0]) * TIME_UNITS[unit]
    if not checked:
        return t
    found = frame_rate_problem(t, unit)   # not increasing: _make names the frame
    if found is not None:
        raise TimeUnitError(f"{path}: {found[0]}", found[1])
    return t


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


def load_kinect_csv(path: str | Path, time_unit: str | None = None) -> Recording:
    """Read the real-recording CSV (``../shared/kinect/``): ticks + 25 x (x, y, z, state).

    Times are ``(ticks - ticks[0]) * 1e-7`` s (``time_unit``: see :func:`load_recording`). Blank
    lines are skipped; a line with another field count (e.g. a truncated last line) raises
    :class:`SkeletonFormatError`.
    """
    path = Path(path)
    unit, checked = _check_unit(time_unit, "tick")
    ticks, P, S = _frame_lines(path, _read_text(path).splitlines(), 1, " (timestamp + 25 joints x 4)",
                               trailing_comma=True)
    return _make(path, _seconds(path, ticks, unit, checked), P, S, "kinect_csv",
                 {"time_unit": unit} if unit != "tick" else None)


def _make(path, t, P, S, fmt, meta=None) -> Recording:
    t = np.asarray(t, float)
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise SkeletonFormatError(f"{path}: frame {k}: time {t[k]:.6f} s does not increase (previous {t[k-1]:.6f} s)")
    m = dict(meta or {})
    m.update({"source": str(path), "format": fmt})   # the file read, whatever its comments say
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
    if n_frames > len(lines):   # every frame takes at least one line (its body count)
        raise SkeletonFormatError(f"{path}: line 1 says {n_frames} frame(s), but the file has {len(lines)} lines: "
                                  f"truncated file, or a wrong count")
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
    rest = next((k for k in range(pos_[0], len(lines)) if lines[k]), None)
    if rest is not None:   # more content than the header's frame count: count the frames it holds
        raise SkeletonFormatError(f"{path}: line 1 says {n_frames} frame(s), but the file holds "
                                  f"{_count_ntu_frames(lines)} (line {rest + 1} starts what the count leaves out)")
    return _make(path, np.arange(n_frames) * NTU_FRAME_PERIOD, P, S, "ntu", {"body": body})


def _count_ntu_frames(lines: list[str]) -> str:
    """The number of frames an NTU file's lines hold (after its count line), read by structure
    (a body count, then per body a body line, a joint count and that many joint lines); a number
    with ``"at least"`` if the lines stop making frames part-way."""
    n = 0
    body = [ln for ln in lines[1:] if ln]
    k = 0
    while k < len(body):
        f = body[k].split()
        if len(f) != 1 or not f[0].isdigit():
            return f"at least {n}"
        k += 1
        for _ in range(int(f[0])):
            if k + 1 >= len(body):
                return f"at least {n}"
            jf = body[k + 1].split()
            if len(jf) != 1 or not jf[0].isdigit():
                return f"at least {n}"
            k += 2 + int(jf[0])
        if k > len(body):
            return f"at least {n}"
        n += 1
    return str(n)


def _admit_header() -> list[str]:
    cols = ["t"]
    for name in JOINTS:
        cols += [f"{name}_x", f"{name}_y", f"{name}_z", f"{name}_state"]
    return cols


def load_admit(path: str | Path, time_unit: str | None = None) -> Recording:
    """Read the project's own format (see the module docstring); metadata into ``meta``.

    ``t`` is in seconds (``time_unit``: see :func:`load_recording`; another unit is converted, and
    the times start where the file's do, scaled)."""
    path = Path(path)
    unit, checked = _check_unit(time_unit, "s")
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
    _seconds(path, t, unit, checked)  # the frame-rate check
    if unit != "s":
        t = t * TIME_UNITS[unit]
        meta["time_unit"] = unit
    return _make(path, t, P, S, "admit", meta)


#: metadata keys :func:`save_recording` does not take from ``meta``: set by the loader (the file
#: read, its format, the unit its timestamps were read in) or written by the writer (the units line)
RESERVED_META = ("source", "format", "time_unit", "units")
#: the characters ``str.splitlines`` breaks a line at: a metadata line must hold none of them
_LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"


def _meta_key(key) -> str:
    if not isinstance(key, str):
        raise ValueError(f"save_recording: meta key {key!r} must be a str, got {type(key).__name__}")
    if key != key.strip() or not key or ":" in key or any(c in key for c in _LINE_BREAKS) or key.startswith("#"):
        raise ValueError(f"save_recording: meta key {key!r} cannot be written as a '# key: value' line and read "
                         f"back: a key must be non-empty, without ':', line breaks, a leading '#' or "
                         f"surrounding spaces")
    if key in RESERVED_META:
        raise ValueError(f"save_recording: meta key {key!r} is reserved (set when the file is read or written: "
                         f"{', '.join(RESERVED_META)}); choose another key")
    return key


def _meta_value(value) -> str:
    text = str(value)
    for c in _LINE_BREAKS:
        text = text.replace(c, " ")
    return text.strip()


def save_recording(rec: Recording, path: str | Path, *, meta: dict | None = None, decimals: int = 5) -> Path:
    """Write ``rec`` in the project's format (:func:`load_admit` reads it back).

    Positions are written with ``decimals`` decimals (an integer >= 0; m; 5 = 10 micrometres),
    times with 6. ``meta`` (merged over ``rec.meta``) is written as ``# key: value`` lines, one
    line each, and read back as ``{key: value}`` of strings: a value is converted with ``str``,
    its line breaks written as spaces and its surrounding spaces dropped (what the loader
    returns). A key must be a non-empty ``str`` without ``:``, line breaks, a leading ``#`` or
    surrounding spaces, and not one of :data:`RESERVED_META` (``ValueError`` naming the key);
    ``rec.meta``'s reserved keys are not written (the loader sets them again).

    Raises ``IsADirectoryError`` if ``path`` is a folder. The file is written atomically
    (:mod:`admit_course.atomic`): an interrupted write leaves the previous file or none.
    """
    path = Path(path)
    decimals = checks.integer(decimals, "save_recording: decimals", minimum=0)
    if path.is_dir():
        raise IsADirectoryError(f"save_recording: {path} is a folder; name the file to write")
    m = {_meta_key(k): v for k, v in rec.meta.items() if k not in RESERVED_META}   # t is written in s
    m.update({_meta_key(k): v for k, v in (meta or {}).items()})
    buf = io.StringIO()
    buf.write(_ADMIT_MAGIC + "\n")
    buf.write("# units: t in s, x y z in m (Kinect camera frame), state 0 not tracked / 1 inferred / 2 tracked\n")
    for k, v in m.items():
        buf.write(f"# {k}: {_meta_value(v)}\n")
    buf.write(",".join(_admit_header()) + "\n")
    for k in range(len(rec)):
        row = [f"{rec.t[k]:.6f}"]
        for j in range(N_JOINTS):
            row += [("nan" if not np.isfinite(c) else f"{c:.{decimals}f}") for c in rec.positions[k, j]]
            row.append(str(int(rec.states[k, j])))
        buf.write(",".join(row) + "\n")
    atomic.write_text(path, buf.getvalue())
    return path


# ----------------------------------------------------------------------------- jumps
def reject_jumps(rec: Recording, joints=None, max_speed: float = MAX_JOINT_SPEED,
                 max_gap: float = 0.2) -> tuple[Recording, dict]:
    """Remove the samples where a joint would have moved faster than ``max_speed`` (m/s).

    For each joint of ``joints`` (default all 25), its tracked samples are walked from an anchor
    (of its first 31 samples, the one nearest their median) forwards and backwards; a sample
    farther from the last accepted one than ``max_speed`` times the time between them is
    *rejected*: its state becomes :data:`NOT_TRACKED` and its position NaN, so the geometry marks
    the angles that use it invalid and the conditioning bridges them (:mod:`admit_course.teleop.conditioning`).
    See :data:`MAX_JOINT_SPEED` for the bound and its reason.

    A displacement that stays is accepted once the time since the last accepted sample allows it
    at ``max_speed`` (the samples between are rejected and bridged, as if the joint had moved
    there at that speed); one that cannot be reached within ``max_gap`` seconds (farther than
    ``max_speed * max_gap``, 2 m) is not an outlier but another body or a cut recording:
    :class:`SkeletonFormatError` names the joint, the frame, the time and the speed.

    Returns the cleaned recording and ``{"max_speed_m_s", "n_rejected", "rejected": {joint:
    count}, "samples": [[frame, t, joint, speed], ...] (first 20)}``.
    """
    max_speed = checks.number(max_speed, "max_speed", minimum=0.0, exclusive=True)
    max_gap = checks.number(max_gap, "max_gap", minimum=0.0, exclusive=True)
    names = list(JOINTS) if joints is None else list(dict.fromkeys(joints))
    t = rec.t
    pos, st = rec.positions.copy(), rec.states.copy()
    rejected: dict[str, int] = {}
    samples: list = []
    source = rec.meta.get("source", "recording")
    for name in names:
        j = _index(name)
        k = np.flatnonzero((st[:, j] != NOT_TRACKED) & np.all(np.isfinite(pos[:, j]), axis=1))
        if k.size < 2:
            continue
        p, tk = pos[k, j], t[k]
        step = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(tk)
        if not np.any(step > max_speed):
            continue
        # anchor: of the first second's samples, the one nearest their median position
        head = p[: min(k.size, 31)]
        anchor = int(np.argmin(np.linalg.norm(head - np.median(head, axis=0), axis=1)))
        bad = np.zeros(k.size, bool)
        speed = np.zeros(k.size)
        for order in (range(anchor + 1, k.size), range(anchor - 1, -1, -1)):
            last = anchor
            for m in order:
                dt = abs(tk[m] - tk[last])
                v = float(np.linalg.norm(p[m] - p[last]) / dt)
                if v <= max_speed:
                    last = m
                    continue
                if dt > max_gap:
                    raise SkeletonFormatError(
                        f"{source}: joint {name} at frame {k[m]} (t = {tk[m]:.3f} s) is {np.linalg.norm(p[m] - p[last]):.2f} m "
                        f"from frame {k[last]} (t = {tk[last]:.3f} s): {v:.3g} m/s, faster than a human joint moves "
                        f"(max {max_speed:g} m/s), and it has not come back within {max_gap:g} s: not a one-off outlier "
                        f"(the sensor tracked another body, or the recording is cut)")
                bad[m], speed[m] = True, v
        if bad.any():
            rejected[name] = int(bad.sum())
            st[k[bad], j] = NOT_TRACKED
            pos[k[bad], j] = np.nan
            samples += [[int(k[m]), float(tk[m]), name, round(float(speed[m]), 3)] for m in np.flatnonzero(bad)]
    samples.sort()
    info = {"max_speed_m_s": float(max_speed), "n_rejected": int(sum(rejected.values())), "rejected": rejected,
            "samples": samples[:20]}
    if not rejected:
        return rec, info
    return Recording(t, pos, st, dict(rec.meta)), info
