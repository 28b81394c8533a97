"""The closed-loop runner: plant, controller, reference, observer and admittance in one loop.

:func:`simulate` runs one fixed-step loop that reads top to bottom. At step ``k``
(``t = k dt``)::

    q_m, q̇_m      = measure(q, q̇)                       plant state (+ seeded noise)
    τ̂_ext          = observer.update(q_m, q̇_m, τ_{k−1})  momentum observer, eqs. (13)–(18)
    q_d, q̇_d, q̈_d = reference(t)                         operator's desired trajectory
    q_r, q̇_r, q̈_r = admittance.step(q_d, …, τ̂_ext)      eq. (19)
    τ              = controller(t, q_m, q̇_m, q_r, q̇_r, q̈_r)
    log everything; τ_k = plant.step(τ)                  (clipped to the effort limits)

Without an observer ``τ̂_ext = 0``; without an admittance ``q_r = q_d``. The result is a
:class:`SimResult` that saves to ``stem.npz`` (signals) + ``stem.json`` (metadata).

On the capstones' own blocks (the compiled momentum observer, with a friction model in its
balance or not, tared or not, the guarded mass–damper–spring admittance, the neural controller
reading ``τ̂`` through its low-pass) steps
2–5 and their record are one call into compiled code that calls the blocks' own kernels
(:mod:`admit_course.loop._fast_chain`, private): the same values bit for bit, without the Python
around each block. ``simulate(..., fused=False)`` takes every step through the blocks' methods.

Protocols (duck-typed, see :mod:`admit_course.control`):

- controller: ``__call__(t, q, qd, q_r, qd_r, qdd_r) -> tau``; optional ``reset(q, qd)`` and
  ``signals() -> dict`` (logged every step under those names);
- observer: ``reset(q, qd)``, ``update(q, qd, tau) -> tau_hat``; optional ``signals()``;
- admittance: ``reset(q_d)``, ``step(q_d, qd_d, qdd_d, tau_hat) -> (q_r, qd_r, qdd_r)``;
  optional ``signals()``.

Bad values stop the run: a block returning a vector of the wrong length or with NaN raises
:class:`admit_course.checks.ArgumentError` (a ``ValueError``) naming the output, the step and
the time, e.g. ``"controller torque contains non-finite values: [nan 0.] at step 3 (t = 0.003 s)"``;
a diverging plant raises :class:`admit_course.robot.baxter.SimulationDiverged`. The log never
holds NaN.
"""
from __future__ import annotations

import hashlib
import io
import json
import math
import os
import struct
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from admit_course import atomic
from admit_course.checks import FLOAT64, ArgumentError, array, finite_vectors, integer, number, same_step, vector

__all__ = ["MeasurementNoise", "SimResult", "ResultFileError", "FINGERPRINT", "META_FINGERPRINT", "simulate"]


@dataclass(frozen=True)
class MeasurementNoise:
    """White Gaussian noise on the measured joint angles and velocities (seeded).

    q_std : float, rad; qd_std : float, rad/s; seed : int.
    """

    q_std: float = 0.0
    qd_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("q_std", "qd_std"):
            object.__setattr__(self, name, number(getattr(self, name), f"MeasurementNoise.{name}", minimum=0.0))
        # numpy's generators take a seed >= 0
        object.__setattr__(self, "seed", integer(self.seed, "MeasurementNoise.seed", minimum=0))

    def sampler(self, n: int):
        """``measure(q, q̇) -> (q + noise, q̇ + noise)``: new arrays, read-only as the plant's own
        ``q`` and ``q̇`` are, so the blocks see one kind of measurement with or without noise (and
        each compiled kernel is compiled for that one kind only)."""
        rng = np.random.default_rng(self.seed)

        def measure(q: np.ndarray, qd: np.ndarray):
            q_m, qd_m = q + self.q_std * rng.standard_normal(n), qd + self.qd_std * rng.standard_normal(n)
            q_m.flags.writeable = qd_m.flags.writeable = False
            return q_m, qd_m

        return measure


class ResultFileError(ValueError):
    """A saved run that cannot be read back as one consistent result; the message names the file."""


#: the key of a run's JSON that records the SHA-256 of the signals file it belongs to
FINGERPRINT = "npz_sha256"
#: the array of a run's ``.npz`` that records the SHA-256 of its metadata (:func:`_meta_digest`)
META_FINGERPRINT = "meta_sha256"


def _meta_digest(meta: dict) -> str:
    """SHA-256 of the metadata as JSON with sorted keys (the same before saving and after loading)."""
    canonical = json.loads(json.dumps(meta, default=_jsonable))
    return hashlib.sha256(json.dumps(canonical, sort_keys=True).encode()).hexdigest()


@dataclass
class SimResult:
    """Logged signals of one run: ``t`` (N,) and ``signals[name]`` (N, ...) arrays.

    ``res["q"]`` is a shortcut for ``res.signals["q"]``; ``meta`` is JSON-serialisable.

    A result is consistent (:meth:`check`): ``t`` finite, strictly increasing and evenly spaced
    by ``meta["dt"]`` (when given), every signal ``N`` rows of finite numbers (or booleans), and
    ``meta["steps"]`` (when given) equal to ``N``. :meth:`save` writes only a consistent result
    and :meth:`load` returns only one; a saved run is two files, ``stem.npz`` (signals) and
    ``stem.json`` (metadata), each written atomically and each recording the other's SHA-256
    (the JSON the ``.npz``'s under :data:`FINGERPRINT`, the ``.npz`` the metadata's under
    :data:`META_FINGERPRINT`), so a JSON beside the signals of another run, even of a run with
    the same signals, or a file changed after saving, is refused with :class:`ResultFileError`
    naming the file.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r} in this result; have {sorted(self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name == "t" or name in self.signals

    @property
    def dt(self) -> float:
        if "dt" in self.meta:
            return float(self.meta["dt"])
        if self.t.size < 2:
            raise ValueError("a result of one sample without meta['dt'] has no step")
        return float(self.t[1] - self.t[0])

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of samples with ``t0 <= t < t1``."""
        return (self.t >= t0) & (self.t < t1)

    def check(self, where: str = "result") -> None:
        """Raise ``ValueError`` (:class:`ResultFileError` for a file) naming ``where`` and what is
        inconsistent; see the class docstring for what is checked."""
        def fail(msg):
            raise ResultFileError(f"{where}: {msg}")

        t = np.asarray(self.t)
        if t.ndim != 1 or t.size < 1 or not np.issubdtype(t.dtype, np.number):
            fail(f"t must be a 1-D array of times with at least one sample, got shape {t.shape}, dtype {t.dtype}")
        if not np.all(np.isfinite(t)):
            fail(f"t contains non-finite times (first at sample {int(np.argmin(np.isfinite(t)))})")
        steps = np.diff(t)
        if steps.size and not np.all(steps > 0):
            k = int(np.argmin(steps > 0))
            fail(f"t must be strictly increasing, but t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]}")
        if "dt" in self.meta:
            dt = self.meta["dt"]
            if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (math.isfinite(dt) and dt > 0):
                fail(f"meta dt must be a number > 0, got {dt!r}")
            if steps.size and np.max(np.abs(steps - dt)) > 1e-9 * dt:
                k = int(np.argmax(np.abs(steps - dt)))
                fail(f"the times are not spaced by dt = {dt} s: t[{k + 1}] - t[{k}] = {steps[k]} s")
        if "steps" in self.meta and self.meta["steps"] != t.size:
            fail(f"meta steps = {self.meta['steps']!r} but t has {t.size} samples")
        for name, x in self.signals.items():
            x = np.asarray(x)
            if x.ndim < 1 or x.shape[0] != t.size:
                fail(f"signal {name!r} has shape {x.shape}: it must have {t.size} rows, one per sample of t")
            if x.dtype == bool:
                continue
            if not np.issubdtype(x.dtype, np.number):
                fail(f"signal {name!r} must hold numbers, got dtype {x.dtype}")
            if not np.all(np.isfinite(x)):
                k = int(np.argwhere(~np.isfinite(x))[0][0])
                fail(f"signal {name!r} contains non-finite values (first at sample {k}, t = {t[k]} s)")

    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``stem.npz`` (all signals) and ``stem.json`` (metadata and the signals file's
        SHA-256), each atomically; returns both paths. An inconsistent result is refused before
        anything is written."""
        stem = Path(stem)
        data, text = self.files(where=f"result to save as {stem}")
        stem.parent.mkdir(parents=True, exist_ok=True)
        npz, js = _with_ext(stem, ".npz"), _with_ext(stem, ".json")
        with atomic.OutputSet([npz, js], what="saved run") as atomic_set:   # both replaced, or neither
            atomic_set.write_bytes(npz, data)
            atomic_set.write_text(js, text)
        return npz, js

    def files(self, where: str = "result to save") -> tuple[bytes, str]:
        """The two files :meth:`save` writes, ``(stem.npz bytes, stem.json text)``, for a caller
        that writes them as part of a larger set (:class:`admit_course.atomic.OutputSet`); an
        inconsistent result is refused first, ``where`` naming it in the message."""
        self.check(where=where)
        if FINGERPRINT in self.meta:
            raise ValueError(f"meta may not hold the key {FINGERPRINT!r} (save records it)")
        _check_meta(self.meta)
        for reserved in ("t", META_FINGERPRINT):
            if reserved in self.signals:
                raise ValueError(f"a signal may not be named {reserved!r} (save writes its own array of that name)")
        buf = io.BytesIO()
        np.savez_compressed(buf, t=self.t, **{META_FINGERPRINT: np.array(_meta_digest(self.meta))}, **self.signals)
        data = buf.getvalue()
        text = json.dumps({**self.meta, FINGERPRINT: hashlib.sha256(data).hexdigest()}, indent=2, default=_jsonable)
        return data, text

    @classmethod
    def load(cls, stem: str | Path) -> "SimResult":
        """The run saved as ``stem.npz`` + ``stem.json`` by :meth:`save`, checked (:meth:`check`).
        ``stem`` may also name one of the two files (``run.npz`` or ``run.json``).

        Raises
        ------
        FileNotFoundError
            If either file is missing (the message names it).
        ResultFileError
            If the signals file is not a readable ``.npz`` (truncated, not a zip, pickled data),
            the JSON is not a run's metadata, the JSON's SHA-256 is not the signals file's (the
            metadata of another run, or a file changed after saving), or the result is
            inconsistent; the message names the file.

        Reads are bounded: each file's size is checked first (:data:`MAX_NPZ_BYTES`,
        :data:`MAX_META_BYTES`), then the metadata is read and the signals file's SHA-256
        checked against it *before* any array is parsed, then every array's declared shape and
        type against the bytes it holds and the machine's memory; only then are the arrays read.
        """
        if isinstance(stem, bytes) or not isinstance(stem, (str, os.PathLike)):
            raise TypeError(f"SimResult.load needs a path (str or os.PathLike) naming a saved run (STEM, STEM.npz or "
                            f"STEM.json), got {stem!r} ({type(stem).__name__})")
        if not str(stem).strip() or Path(stem).name in ("", ".", ".."):
            raise ValueError(f"SimResult.load needs a path naming a saved run (STEM, STEM.npz or STEM.json), got "
                             f"{str(stem)!r}")
        stem = Path(stem)
        if stem.suffix in (".npz", ".json") and not _with_ext(stem, ".npz").is_file():
            stem = stem.with_suffix("")      # one of the two files named: the run it belongs to
        npz, js = _with_ext(stem, ".npz"), _with_ext(stem, ".json")
        if not npz.exists() and stem.exists():   # a folder or another file named, not a saved run
            what = "a folder" if stem.is_dir() else "not a saved run's file"
            raise ResultFileError(f"{stem}: {what}: a saved run is STEM.npz + STEM.json (name the stem or one of "
                                  f"the two files; here {npz.name} does not exist)")
        for f in (npz, js):
            if f.is_dir():
                raise ResultFileError(f"{f}: a folder, not a saved run's file (a saved run is {npz.name} + {js.name})")
            if not f.is_file():
                raise FileNotFoundError(f"{f}: no such file (a saved run is {npz.name} + {js.name})")
        for f, limit in ((npz, MAX_NPZ_BYTES), (js, MAX_META_BYTES)):
            size = f.stat().st_size
            if size > limit:
                raise ResultFileError(f"{f}: {size / 2**20:.1f} MiB, more than a saved run's file may be "
                                      f"({limit / 2**20:.0f} MiB): not read")
        try:
            meta = json.loads(js.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise ResultFileError(f"{js}: not a run's metadata (invalid JSON: {exc})") from None
        if not isinstance(meta, dict):
            raise ResultFileError(f"{js}: not a run's metadata (a JSON object), got {type(meta).__name__}")
        want = meta.pop(FINGERPRINT, None)
        if want is None:
            raise ResultFileError(f"{js}: no {FINGERPRINT!r} (not written by SimResult.save), so nothing says it "
                                  f"belongs to {npz.name}")
        raw = npz.read_bytes()
        if not raw:
            raise ResultFileError(f"{npz}: not a readable saved run (EOFError: the file is empty)")
        # the checksum before any array is read: a changed or foreign file is never parsed further
        if want != hashlib.sha256(raw).hexdigest():
            try:
                zipfile.ZipFile(io.BytesIO(raw)).close()
            except _ZIP_ERRORS as exc:
                raise ResultFileError(f"{npz}: not a readable saved run ({type(exc).__name__}: {exc}; truncated, or "
                                      f"not a .npz)") from None
            raise ResultFileError(f"{js} does not belong to {npz.name}: the SHA-256 it records is not the signals "
                                  f"file's (the metadata of another run, or a file changed after saving)")
        arrays = _read_arrays(npz, raw)
        if "t" not in arrays:
            raise ResultFileError(f"{npz}: no time vector 't' (not written by SimResult.save)")
        recorded = arrays.pop(META_FINGERPRINT, None)
        if recorded is None or str(recorded) != _meta_digest(meta):
            raise ResultFileError(f"{js} does not belong to {npz.name}: its metadata is not the one saved with "
                                  f"these signals (another run's metadata, or edited after saving)")
        t = arrays.pop("t")
        res = cls(t=t, signals=arrays, meta=meta)
        res.check(where=str(npz))
        return res


#: what reading a damaged zip archive can raise (a bad version field: NotImplementedError; a
#: damaged stream: zlib.error; a short header: struct.error)
_ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, struct.error, OSError, ValueError, EOFError, RuntimeError, KeyError,
               OverflowError, IndexError)
#: largest signals file :meth:`SimResult.load` reads (bytes): an hour at 1 kHz of a 7-joint arm's
#: signals, compressed, is far below
MAX_NPZ_BYTES = 4 << 30
#: largest metadata file it reads (bytes)
MAX_META_BYTES = 64 << 20


def _read_arrays(npz: Path, raw: bytes) -> dict:
    """The arrays of a saved run's ``.npz`` (``raw``, its checksum already checked), each
    member's declared header (shape, dtype) checked against the bytes the member holds and their
    total against the machine's memory before any array is read (an absurd header, such as 5e12
    rows in a 1 kB file, is refused naming the file and the array)."""
    from admit_course.checks import available_memory

    def bad(msg):
        return ResultFileError(f"{npz}: not a readable saved run ({msg})")

    try:
        zf = zipfile.ZipFile(io.BytesIO(raw))
    except _ZIP_ERRORS as exc:
        raise bad(f"{type(exc).__name__}: {exc}") from None
    total = 0
    with zf:
        for info in zf.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            try:
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    reader = {(1, 0): np.lib.format.read_array_header_1_0,
                              (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                    if reader is None:
                        raise ValueError(f"unsupported .npy format version {version}")
                    shape, fortran, dtype = reader(fh)
                    offset = fh.tell()
            except (*_ZIP_ERRORS, SyntaxError) as exc:
                raise bad(f"array {name!r}: {type(exc).__name__}: {exc}") from None
            if dtype.hasobject:
                raise bad(f"ValueError: Object arrays cannot be loaded when allow_pickle=False (array {name!r})")
            declared = math.prod(shape) * dtype.itemsize
            if declared != info.file_size - offset:
                raise bad(f"array {name!r} declares shape {shape} of {dtype} ({declared:.3g} bytes) but holds "
                          f"{info.file_size - offset} bytes")
            total += declared
        if total > available_memory() / 2:
            raise bad(f"its arrays need {total / 2**30:.3g} GiB, more than half of the memory available")
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
        except _ZIP_ERRORS as exc:
            raise bad(f"{type(exc).__name__}: {exc}") from None


def _with_ext(stem: Path, ext: str) -> Path:
    """``stem`` + ``ext`` (``Path.with_suffix`` would cut a name such as ``run_1.5s`` at its dot)."""
    return stem.parent / (stem.name + ext)


def _jsonable(x):
    """JSON for what ``json`` does not know: numpy arrays and scalars, paths; anything else is
    refused (its ``str`` would not load back as the same value)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"a {type(x).__name__} ({x!r}) cannot be saved as JSON")


def _check_meta(meta, where: str = "meta") -> None:
    """Metadata that loads back equal: string keys, finite numbers (JSON has no NaN or inf),
    and values :func:`_jsonable` can write."""
    if isinstance(meta, dict):
        for k, v in meta.items():
            if not isinstance(k, str):
                raise ValueError(f"{where} key {k!r} must be a string (JSON keys are strings)")
            _check_meta(v, f"{where}[{k!r}]")
    elif isinstance(meta, (list, tuple)):
        for i, v in enumerate(meta):
            _check_meta(v, f"{where}[{i}]")
    elif isinstance(meta, np.ndarray):
        if meta.dtype.kind == "f" and not np.all(np.isfinite(meta)):
            raise ValueError(f"{where} contains non-finite values (JSON has no NaN or inf; store None)")
    elif isinstance(meta, (float, np.floating)):
        if not math.isfinite(meta):
            raise ValueError(f"{where} is {meta} (JSON has no NaN or inf; store None)")
    elif meta is not None and not isinstance(meta, (str, bool, int, np.integer, np.bool_, Path)):
        raise ValueError(f"{where} is a {type(meta).__name__} ({meta!r}), which cannot be saved as JSON and loaded back")


_ND, _F64, _isfinite = np.ndarray, FLOAT64, math.isfinite


class _Check:
    """The runner's check of what a block returns: ``(n,)`` finite float vectors, or an
    :class:`~admit_course.checks.ArgumentError` naming the output, the step and the time."""

    def __init__(self, n: int, dt: float):
        self.n, self.dt = n, dt
        self._shape = (n,)

    def vector(self, x, name: str, k: int) -> np.ndarray:
        """``x`` itself if it is a finite float (n,) ndarray (the hot path), else converted or refused."""
        # finite_vectors((x,), n), inline: a sum that is not finite (a NaN, or finite values that
        # overflow) takes the full check, which converts, returns or refuses
        if type(x) is _ND and x.shape == self._shape and x.dtype == _F64 and _isfinite(sum(x.tolist())):
            return x
        return vector(x, self.n, name, where=self.where(k))

    def vectors(self, xs, names: tuple, k: int) -> tuple:
        """The same for a block's three outputs (``names``), e.g. ``(q_r, q̇_r, q̈_r)``."""
        if type(xs) is tuple and len(xs) == 3:
            a, b, c = xs
            sh = self._shape
            if (type(a) is _ND and type(b) is _ND and type(c) is _ND and a.shape == sh and b.shape == sh
                    and c.shape == sh and a.dtype == _F64 and b.dtype == _F64 and c.dtype == _F64
                    and _isfinite(sum(a.tolist()) + sum(b.tolist()) + sum(c.tolist()))):
                return xs                # (finite_vectors(xs, n), inline)
            if finite_vectors(xs, self.n):
                return xs
        block = names[0].rsplit(" ", 1)[0]
        want = "(" + ", ".join(nm.rsplit(" ", 1)[-1] for nm in names) + ")"
        try:
            xs = tuple(xs)
        except TypeError:
            raise ArgumentError(f"{block} must return {want}, got {xs!r} {self.where(k)}") from None
        if len(xs) != len(names):
            raise ArgumentError(f"{block} must return {want}, got {len(xs)} values {self.where(k)}")
        return tuple(vector(x, self.n, name, where=self.where(k)) for x, name in zip(xs, names))

    def where(self, k: int) -> str:
        return f"at step {k} (t = {k * self.dt:.3f} s)"


#: how far the compiled chain took a step (:mod:`admit_course.loop._fast_chain`): not at all, the
#: observer, the whole step
_NONE, _OBSERVED, _CONTROLLED = 0, 1, 2
#: the names of the admittance's outputs in the runner's messages
_ADMITTANCE_OUTPUTS = ("admittance q_r", "admittance qd_r", "admittance qdd_r")
_SIGNALS = ("q", "qd", "q_meas", "qd_meas", "q_d", "qd_d", "qdd_d", "q_r", "qd_r", "qdd_r",
            "tau", "tau_applied", "tau_ext", "tau_ext_hat")
#: every signal the runner logs itself (a block's ``signals()`` may not reuse these names)
RUNNER_SIGNALS = frozenset(_SIGNALS) | {"clipped", "at_limit", "tau_friction", "t"}


class _Log:
    """The run's log: one preallocated ``(N, n)`` array per signal of :data:`_SIGNALS` (views of
    one ``(N, len(_SIGNALS), n)`` block, :attr:`rows`, each made its own contiguous array by
    :meth:`signals`), plus one per signal of the blocks' ``signals()`` (shaped by its first value),
    one row per step.

    Rows known before the loop or equal to another row are not written per step but filled by
    :meth:`signals` after it: a pre-sampled reference (``sampled``), ``q_r = q_d`` without an
    admittance, the measurement without noise."""

    __slots__ = ("N", "plant", "noisy", "admitted", "desired_per_step", "arrays", "rows", "extra", "sources", "_owner",
                 "_own", "_true_torque", "_reads") + _SIGNALS

    def __init__(self, N: int, n: int, plant, sources, *, noisy: bool, sampled, admittance: bool):
        self.N, self.plant, self.noisy, self.admitted = N, plant, noisy, admittance
        # the true external torque of the plant's forces, added into a zeroed row (a plant without
        # the compiled hot path: its external_torque(t))
        into = getattr(plant, "_external_torque_into", None)
        self._true_torque = into if into is not None else self._external_torque_of
        # the runner's signals side by side, (N, len(_SIGNALS), n): step k's rows of all of them are one
        # block of memory (the compiled chain writes them in the call that computes them); each
        # signal is a view, made contiguous by signals()
        self.rows = np.empty((N, len(_SIGNALS), n))
        self.arrays = {name: self.rows[:, i] for i, name in enumerate(_SIGNALS)}
        self.arrays["tau_ext"][:] = 0.0
        for name, a in zip(("q_d", "qd_d", "qdd_d"), sampled or ()):
            self.arrays[name][:] = a
        self.desired_per_step = sampled is None
        (self.q, self.qd, self.q_meas, self.qd_meas, self.q_d, self.qd_d, self.qdd_d, self.q_r, self.qd_r,
         self.qdd_r, self.tau, self.tau_applied, self.tau_ext, self.tau_ext_hat) = (self.arrays[k] for k in _SIGNALS)
        self.extra: dict[str, np.ndarray] = {}   # the blocks' signals, by name
        self._owner: dict[str, str] = {}          # which block logs each of them
        self.sources = list(sources)
        self._own = [{} for _ in self.sources]    # each block's own signals (the same arrays as extra's)
        # per block: its signals method, the names it gave at the last step and their arrays, in
        # that order (a step that gives the same names writes each row without a lookup)
        self._reads = [[source.signals, (), []] for source in self.sources]

    def record(self, k, t, q, qd, q_m, qd_m, q_d, qd_d, qdd_d, q_r, qd_r, qdd_r, tau, tau_hat) -> None:
        """Step ``k``'s row of every signal (the true external torque read from the plant)."""
        self.q[k], self.qd[k], self.tau[k], self.tau_ext_hat[k] = q, qd, tau, tau_hat
        if self.noisy:
            self.q_meas[k], self.qd_meas[k] = q_m, qd_m
        if self.desired_per_step:
            self.q_d[k], self.qd_d[k], self.qdd_d[k] = q_d, qd_d, qdd_d
        if self.admitted:
            self.q_r[k], self.qd_r[k], self.qdd_r[k] = q_r, qd_r, qdd_r
        self.record_blocks(k, t)

    def record_blocks(self, k, t) -> None:
        """Step ``k``'s row of the true external torque and of the blocks' signals (the rest of
        :meth:`record`, for a step whose runner rows are written: the compiled chain's)."""
        self.record_forces(k, t)
        self._record_sources(k, t)

    def record_forces(self, k, t) -> None:
        """Step ``k``'s row of the true external torque alone (a step whose other rows, the blocks'
        signals too, the compiled chain wrote)."""
        if self.plant.forces:   # the row is zero: the forces active now add their torque
            self._true_torque(t, self.tau_ext[k])

    def block_rows(self):
        """The blocks' signals side by side: one ``(N, W)`` array whose column ranges are now the
        signals' arrays (the rows written so far copied in), and ``{name: its first column}``; what
        a block logs from now on goes into it as before."""
        names = [(i, key, arr) for i, own in enumerate(self._own) for key, arr in own.items()]
        width = sum(int(np.prod(arr.shape[1:], dtype=int)) for _, _, arr in names)
        block = np.zeros((self.N, width))
        where, col = {}, 0
        for i, key, arr in names:
            size = int(np.prod(arr.shape[1:], dtype=int))
            view = block[:, col:col + size].reshape(arr.shape)
            if not np.shares_memory(view, block):   # a reshape that copied would leave the block unwritten
                raise AssertionError(f"block_rows: {key!r} {arr.shape} is not a view of the block")
            view[...] = arr
            self.extra[key] = self._own[i][key] = view
            where[key] = col
            col += size
        for i, read in enumerate(self._reads):   # the arrays of the last step's names, now the block's
            read[2] = [self._own[i][key] for key in read[1]]
        return block, where

    def _record_sources(self, k, t) -> None:
        """Step ``k``'s row of each block's ``signals()``."""
        for i, read in enumerate(self._reads):
            signals = read[0]()
            if tuple(signals) == read[1]:          # the names of the last step, in the same order
                try:
                    for arr, val in zip(read[2], signals.values()):
                        arr[k] = val
                    continue
                except (ValueError, TypeError):
                    pass                           # the full path below names the culprit
            self._record_signals(i, k, t, signals)

    def _record_signals(self, i: int, k: int, t: float, signals) -> None:
        """Row ``k`` of block ``i``'s ``signals`` (a new name gets its array), and the names and
        arrays :meth:`record` writes directly at the next step."""
        source, own = self.sources[i], self._own[i]
        for key, val in signals.items():
            arr = own.get(key)
            if arr is None:   # a new name: its array, shaped by its first value (0 where not given)
                arr = own[key] = self._new_signal(source, key, val)
            try:
                arr[k] = val
            except (ValueError, TypeError):
                raise ValueError(f"{type(source).__name__}.signals()[{key!r}] must keep one shape of numbers "
                                 f"{arr.shape[1:]}, got {val!r} at step {k} (t = {t:.3f} s)") from None
        self._reads[i][1:] = [tuple(signals), [own[key] for key in signals]]

    def _external_torque_of(self, t, row) -> None:
        row += self.plant.external_torque(t)

    def _new_signal(self, source, key: str, val) -> np.ndarray:
        """The log's array for a block's new signal ``key``, shaped by its first value; a name of
        the runner's own signals (or another block's) is refused, so no block overwrites the log."""
        owner = type(source).__name__
        if key in self.arrays or key in RUNNER_SIGNALS or key in self.extra:
            raise ValueError(f"{owner}.signals() may not use the name {key!r}: it is "
                             + (f"{self._owner[key]}'s signal" if key in self.extra else "one of the runner's own signals")
                             + "; rename it")
        try:
            shape = np.shape(np.asarray(val, dtype=float))
        except (ValueError, TypeError):
            raise ValueError(f"{owner}.signals()[{key!r}] must be numbers, got {val!r}") from None
        self._owner[key] = owner
        arr = self.extra[key] = np.zeros((self.N,) + shape)
        return arr

    def signals(self) -> dict[str, np.ndarray]:
        """Every signal after the loop: the rows not written per step filled, ``clipped``,
        ``at_limit``, ``tau_friction`` (on a plant with friction) and the blocks' signals."""
        a, plant = self.arrays, self.plant
        for name in _SIGNALS:   # each its own contiguous array (before anything is computed from it)
            a[name] = np.ascontiguousarray(a[name])
        if not self.noisy:
            a["q_meas"][:], a["qd_meas"][:] = a["q"], a["qd"]
        if not self.admitted:
            a["q_r"][:], a["qd_r"][:], a["qdd_r"][:] = a["q_d"], a["qd_d"], a["qdd_d"]
        a["clipped"] = a["tau_applied"] != a["tau"]
        if hasattr(plant, "limit_contacts"):
            a["at_limit"] = plant.limit_contacts(a["q"])
        if getattr(plant, "friction", None) is not None:
            a["tau_friction"] = plant.friction.torque(a["qd"])
        signals = dict(a)
        for key, arr in self.extra.items():
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"logged signal {key!r} contains non-finite values")
            signals[key] = np.ascontiguousarray(arr)   # (a view of block_rows' block: its own array)
        return signals


def _sampled_reference(reference, N: int, n: int, dt: float):
    """``reference.sample`` on the run's time grid, checked: three (N, n) finite arrays."""
    out = reference.sample(np.arange(N) * dt)
    if not (isinstance(out, (tuple, list)) and len(out) == 3):
        got = f"{len(out)} values" if isinstance(out, (tuple, list)) else repr(type(out).__name__)
        raise ArgumentError(f"reference.sample must return (q_d, qd_d, qdd_d), got {got}")
    return tuple(array(a, (N, n), f"reference.sample {name}") for a, name in zip(out, ("q_d", "qd_d", "qdd_d")))


def _desired(reference, sampled, N: int, dt: float, check: _Check):
    """The operator's desired ``(q_d, q̇_d, q̈_d)`` at each step: the pre-sampled rows, or
    ``reference(t)`` called at the step (checked)."""
    if sampled is not None:
        yield from zip(*sampled)
        return
    for k in range(N):
        yield check.vectors(reference(k * dt), ("reference q_d", "reference qd_d", "reference qdd_d"), k)


def _limit_contact_report(at_limit, joints, dt: float) -> dict | None:
    """Joint-stop contacts of a run: steps with any joint at a limit, and per joint the steps
    and the first time (s, ``None`` if never)."""
    if at_limit is None:
        return None
    per = {}
    for j, name in enumerate(joints or range(at_limit.shape[1])):
        hit = np.flatnonzero(at_limit[:, j])
        per[str(name)] = {"steps": int(hit.size), "first_time_s": float(hit[0] * dt) if hit.size else None}
    return {"steps": int(np.any(at_limit, axis=1).sum()), "per_joint": per}


def _force_list(forces) -> list:
    """``forces`` as a list of external forces (a single force, a string or a non-sequence refused)."""
    if hasattr(forces, "force") or isinstance(forces, (str, bytes)):
        raise TypeError(f"forces must be a sequence of ExternalForce (e.g. [force]), got {forces!r}")
    try:
        forces = list(forces)
    except TypeError:
        raise TypeError(f"forces must be a sequence of ExternalForce, got {forces!r}") from None
    for k, f in enumerate(forces):
        if not all(hasattr(f, a) for a in ("force", "link", "point", "t_start", "t_end")):
            raise TypeError(f"forces[{k}] must be an ExternalForce, got {f!r}")
    return forces


def _check_periods(dt: float, **blocks) -> None:
    """Every block that integrates over its own period (``.dt``: the observer's discretization,
    the admittance's, the controller's weight update) must be built for the plant's step: one
    built for another period integrates with the wrong step and reports wrong values (an
    observer built for 2 ms on a 1 ms plant reads a torque where there is none)."""
    for name, block in blocks.items():
        same_step(block, dt, name, "plant", "build it with the plant's dt")


def simulate(
    plant,
    controller,
    reference,
    duration: float,
    *,
    observer=None,
    admittance=None,
    forces=(),
    noise: MeasurementNoise | None = None,
    q0=None,
    qd0=None,
    progress: bool = False,
    meta: dict | None = None,
    fused: bool = True,
) -> SimResult:
    """Run the closed loop for ``duration`` seconds at the plant's step ``plant.dt``.

    Parameters
    ----------
    plant : admit_course.robot.baxter.Baxter
        Reset to ``q0``, ``qd0`` (default: its posture, at rest) before the run; its external
        forces are replaced by ``forces``.
    controller, observer, admittance
        See the module docstring for their protocols.
    reference : callable
        ``reference(t) -> (q_d, qd_d, qdd_d)``.
    forces : sequence of admit_course.robot.baxter.ExternalForce
    noise : MeasurementNoise, optional
        Noise on what the controller and observer measure (the log keeps both).
    progress : bool
        Show a tqdm progress bar.
    meta : dict, optional
        Extra metadata stored with the result.
    fused : bool
        On the capstones' blocks (the momentum observer, tared or not, the guarded
        mass–damper–spring admittance, the neural controller reading ``τ̂`` through its low-pass,
        all compiled, and a pre-sampled reference), take steps 2–5 in one call into compiled code
        that calls the blocks' own compiled kernels (:mod:`admit_course.loop._fast_chain`): the
        same values bit for bit, in fewer microseconds. ``False``: every step through the blocks'
        methods as written below.

    Returns
    -------
    SimResult
        Signals ``q, qd, q_meas, qd_meas, q_d, qd_d, qdd_d, q_r, qd_r, qdd_r, tau,
        tau_applied, clipped, tau_ext, tau_ext_hat`` (N, n), ``at_limit`` (N, n, a joint in
        contact with its stop) and, on a plant with friction, ``tau_friction``, plus the
        controller's and the observer's ``signals()``; ``t`` (N,) with ``N = round(duration / dt)``.
        ``meta["joint_stop_contacts"]`` counts the steps at a stop, per joint with the first time.
    """
    duration = number(duration, "duration", minimum=0.0, exclusive=True)
    dt = plant.dt
    _check_periods(dt, controller=controller, observer=observer, admittance=admittance)
    N = int(round(duration / dt))
    if N < 1:
        raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
    n = plant.n
    forces = _force_list(forces)
    if noise is not None and not isinstance(noise, MeasurementNoise):
        raise TypeError(f"noise must be a MeasurementNoise or None, got {noise!r}")
    if meta is not None and not isinstance(meta, dict):
        raise TypeError(f"meta must be a dict or None, got {type(meta).__name__}")
    plant.reset(q0, qd0)
    plant.clear_forces()
    for f in forces:
        plant.add_force(f)
    measure = noise.sampler(n) if noise is not None else None
    check = _Check(n, dt)
    sources = [s for s in (controller, observer, admittance) if s is not None and hasattr(s, "signals")]
    try:
        sampled = _sampled_reference(reference, N, n, dt) if hasattr(reference, "sample") else None
        log = _Log(N, n, plant, sources, noisy=measure is not None, sampled=sampled, admittance=admittance is not None)
    except MemoryError:
        size = N * n * 8 * (len(_SIGNALS) + 3) / 1e9
        raise ValueError(f"duration {duration} s is {N} steps of dt = {dt} s: the log (about {size:.3g} GB) cannot be "
                         f"allocated; shorten the run") from None
    desired = _desired(reference, sampled, N, dt, check)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=N, unit="step", desc="simulate", mininterval=0.5)
    tau_prev = np.zeros(n)
    tau_hat = np.zeros(n)
    # the blocks' methods and the checks, looked up once (the loop below runs every step)
    plant_step, record, applied = plant.step, log.record, log.tau_applied
    record_rest = log.record_blocks    # what the log adds to a step the chain wrote the runner's rows of
    observe = observer.update if observer is not None else None
    admit = admittance.step if admittance is not None else None
    checked, checked3 = check.vector, check.vectors
    # steps 2–5 in one compiled call (planned after the first step, once the blocks are reset)
    fuse = fused and observer is not None and admittance is not None and sampled is not None
    chain, stage = None, _NONE
    try:
        for k in range(N):
            t = k * dt
            q, qd = plant.q, plant.qd                                          # 1. measure
            q_m, qd_m = (q, qd) if measure is None else measure(q, qd)
            if chain is not None:                                              # 2.–5. compiled, or up to a block
                q_d, qd_d, qdd_d = next(desired)
                stage, tau_hat, q_r, qd_r, qdd_r, tau = chain.step(k, t, q, qd, q_m, qd_m, tau_prev, q_d, qd_d, qdd_d)
            if stage == _NONE:
                if observer is not None:                                       # 2. observe τ̂_ext from τ_{k−1}
                    if k == 0:
                        observer.reset(q_m, qd_m)
                    else:
                        tau_hat = checked(observe(q_m, qd_m, tau_prev), "observer estimate", k)
                if chain is None:
                    q_d, qd_d, qdd_d = next(desired)                           # 3. reference
                else:
                    chain.sync()                                               # (the observer stepped itself)
            elif stage == _OBSERVED:
                tau_hat = checked(tau_hat, "observer estimate", k)
            if stage == _CONTROLLED:                                           # (its rows written by the chain)
                record_rest(k, t)
            else:
                if admittance is None:                                         # 4. admittance, eq. (19)
                    q_r, qd_r, qdd_r = q_d, qd_d, qdd_d
                else:
                    if k == 0:
                        admittance.reset(q_d)
                    q_r, qd_r, qdd_r = checked3(admit(q_d, qd_d, qdd_d, tau_hat), _ADMITTANCE_OUTPUTS, k)
                if k == 0 and hasattr(controller, "reset"):                   # 5. control
                    controller.reset(q_m, qd_m)
                tau = checked(controller(t, q_m, qd_m, q_r, qd_r, qdd_r), "controller torque", k)
                record(k, t, q, qd, q_m, qd_m, q_d, qd_d, qdd_d, q_r, qd_r, qdd_r, tau, tau_hat)
            applied[k] = tau_prev = plant_step(tau)                            # 6. step the plant
            if k == 0 and fuse:
                from admit_course.loop import _fast_chain

                chain = _fast_chain.plan(plant, noise, observer, admittance, controller, log)
                if chain is not None and chain.writes_signals:   # its steps' rows of the blocks' signals too
                    record_rest = log.record_forces
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    signals = log.signals()
    info = {
        "dt": dt,
        "duration": N * dt,
        "steps": N,
        "arm": getattr(plant, "arm", None),
        "active": list(getattr(plant, "active", [])),
        "clip_steps": int(np.any(signals["clipped"], axis=1).sum()),
        "joint_stop_contacts": _limit_contact_report(signals.get("at_limit"), list(getattr(plant, "active", [])), dt),
        "controller": type(controller).__name__,
        "observer": type(observer).__name__ if observer is not None else None,
        "admittance": (getattr(admittance, "name", type(admittance).__name__)) if admittance is not None else None,
        "noise": None if noise is None else {"q_std": noise.q_std, "qd_std": noise.qd_std, "seed": noise.seed},
        "forces": [
            {"force": list(f.force), "t_start": f.t_start, "t_end": None if np.isinf(f.t_end) else f.t_end,
             "link": f.link, "point": list(f.point)}
            for f in forces
        ],
    }
    reserved = set(info) & set(meta or {})
    if reserved:
        raise ValueError(f"meta may not override the runner's own keys {sorted(reserved)}")
    info.update(meta or {})
    return SimResult(t=np.arange(N) * dt, signals=signals, meta=info)
