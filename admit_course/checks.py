"""The one argument checker of the package: name, shape and finiteness, one exception style.

Every block checks what it is given the same way, so every message reads the same:
``"q must have shape (2,), got (3,)"``, ``"q contains non-finite values: [nan 0.]"``, each
optionally followed by where it happened (``" at step 12 (t = 0.012 s)"``). The exception is
:class:`ArgumentError`, a ``ValueError``, or a subclass a module passes (e.g. its own
``ObserverError``), so callers can catch either.

>>> vector([0.1, 0.2], 2, "q")
array([0.1, 0.2])
>>> vector([0.1, float("nan")], 2, "q")  # doctest: +IGNORE_EXCEPTION_DETAIL
Traceback (most recent call last):
...
admit_course.checks.ArgumentError: q contains non-finite values: [0.1 nan]
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["ArgumentError", "vector", "array", "numbers", "per_joint", "finite_vectors", "number", "integer", "same_step",
           "available_memory", "run_budget", "LOG_BYTES_PER_JOINT_STEP", "SECONDS_PER_STEP",
           "SECONDS_PER_CENTRE_STEP", "MAX_WALL_S"]


class ArgumentError(ValueError):
    """An argument of the wrong shape or with non-finite values."""


def array(x, shape: tuple, name: str, *, where: str = "", error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` as a float array of exactly ``shape``, all finite, or ``error`` naming ``name``.

    ``where`` (e.g. ``"at step 3 (t = 0.003 s)"``) is appended to the message.
    """
    suffix = f" {where}" if where else ""
    try:
        raw = np.asarray(x)
        # strings and booleans are not numbers: "0.1" or True is refused, not converted
        if raw.dtype.kind in "USbO" and (raw.dtype.kind != "O" or any(isinstance(v, (str, bytes, bool, np.bool_))
                                                                         for v in raw.ravel().tolist())):
            raise TypeError
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be numbers of shape {tuple(shape)}, got {x!r}{suffix}") from None
    if a.shape != tuple(shape):
        raise error(f"{name} must have shape {tuple(shape)}, got {a.shape}{suffix}")
    if not np.all(np.isfinite(a)):
        if a.size <= 8:
            raise error(f"{name} contains non-finite values: {a}{suffix}")
        bad = ~np.isfinite(a)
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise error(f"{name} contains non-finite values ({int(bad.sum())} of {a.size}, the first at index "
                    f"{first[0] if len(first) == 1 else first}: {a[first]}){suffix}")
    return a


def vector(x, n: int, name: str, *, where: str = "", error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` as a finite float vector of shape ``(n,)`` (see :func:`array`)."""
    return array(x, (n,), name, where=where, error=error)


def numbers(x, name: str, what: str = "a number or a list of numbers", *,
            error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` (a number or a list of them, any shape) as a float array; a string, ``None``, a bool
    or a ragged list is ``error`` naming ``name`` ("{name} must be {what}, got ..."), never
    converted. Finiteness and shape are the caller's to check."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError):
        a = None
    if a is None or a.dtype.kind not in "iuf":
        raise error(f"{name} must be {what}, got {x!r}")
    return a.astype(float)


def per_joint(x, n: int, name: str, *, error: type[ValueError] = ArgumentError) -> np.ndarray:
    """``x`` — a number or ``n`` numbers — as a finite float vector of shape ``(n,)`` (a number is
    repeated), or ``error`` naming ``name`` (a string, a bool or a list of another length is
    refused, not converted or broadcast).

    >>> per_joint(12.0, 2, "k1")
    array([12., 12.])
    """
    if np.ndim(x) == 0:
        return np.full(n, number(x, name, error=error))
    return vector(x, n, name, error=error)


#: float64, as a dtype: the hot paths' dtype test (comparing a dtype with it is faster than with
#: the scalar type ``np.float64``)
FLOAT64 = np.dtype(np.float64)


def finite_vectors(xs, n: int) -> bool:
    """A quick test for a hot path: every item of ``xs`` is a float64 ndarray of shape ``(n,)``
    and all their values are finite. ``False`` means: call :func:`vector` on each, which
    converts a well-formed sequence or raises the full message.

    One sum of all the values is finite exactly when every value is, except when finite values
    are so large that the sum overflows (``1e308 + 1e308``); only then are the values tested one
    by one, so a large finite vector is never called non-finite.
    """
    total = 0.0
    shape = (n,)
    for x in xs:
        if type(x) is not np.ndarray or x.shape != shape or x.dtype != FLOAT64:
            return False
        total += sum(x.tolist())
    if math.isfinite(total):
        return True
    return all(bool(np.isfinite(x).all()) for x in xs)


def _bounds_text(minimum, exclusive: bool) -> str:
    return f" {'>' if exclusive else '>='} {minimum:g}" if minimum is not None else ""


def number(x, name: str, *, minimum: float | None = None, exclusive: bool = False,
           error: type[ValueError] = ArgumentError) -> float:
    """``x`` as a finite float (``> minimum`` if ``exclusive``, else ``>= minimum``), or ``error``
    naming ``name``. A string, ``None`` or a bool is refused, not converted.

    >>> number(0.2, "q_std", minimum=0.0)
    0.2
    """
    what = f"{name} must be a finite number{_bounds_text(minimum, exclusive)}"
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise error(f"{what}, got {x!r} ({type(x).__name__})")
    v = float(x)
    if not math.isfinite(v):
        raise error(f"{what}, got {v}")
    if minimum is not None and (v <= minimum if exclusive else v < minimum):
        raise error(f"{what}, got {v}")
    return v


def integer(x, name: str, *, minimum: int | None = None, error: type[ValueError] = ArgumentError) -> int:
    """``x`` as an int (a float only if it is a whole number, e.g. ``5.0``; never truncated:
    ``1.5`` is refused), ``>= minimum``, or ``error`` naming ``name``.

    >>> integer(5.0, "nodes_q", minimum=1)
    5
    """
    what = f"{name} must be an integer{_bounds_text(minimum, False)}"
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise error(f"{what}, got {x!r} ({type(x).__name__})")
    if isinstance(x, (float, np.floating)) and not (math.isfinite(x) and float(x).is_integer()):
        raise error(f"{what}, got {x!r}")
    v = int(x)
    if minimum is not None and v < minimum:
        raise error(f"{what}, got {v}")
    return v


def same_step(block, dt: float, role: str, stepper: str, remedy: str) -> None:
    """Refuse ``block`` (the ``role``, e.g. "observer") if it has a ``dt`` of its own that is not
    ``dt``, the step of ``stepper`` that runs it (e.g. "plant"): a block discretized for another
    period integrates with the wrong step and reports wrong values. ``remedy`` ends the message.
    A block without ``dt`` is accepted."""
    period = getattr(block, "dt", None)
    if period is not None and not math.isclose(float(period), dt, rel_tol=1e-9, abs_tol=0.0):
        raise ValueError(f"the {role} ({type(block).__name__}) was built for dt = {period} s but the {stepper} "
                         f"steps dt = {dt} s: {remedy}")


# ----------------------------------------------------------------------------- a run against the machine
#: bytes one logged step of one run holds per active joint, by experiment: every array of the
#: SimResults a full ``reproduce`` saved (``t`` and every signal, as loaded), over their steps and
#: active joints, the largest run of each (2-joint experiments 236-380 B a step, the 7-joint
#: teleop 1270 B); ``robustness`` runs Experiment B's tracking runs
LOG_BYTES_PER_JOINT_STEP = {"demo": 118, "tracking": 162, "ablation": 162, "robustness": 162, "observers": 174,
                            "teleop": 182, "admittance": 190}
#: the same for an experiment the table does not name: the largest measured, rounded up
LOG_BYTES_PER_JOINT_STEP_OTHER = 192
#: a bound on the wall-clock seconds one plant step of an experiment costs on one core, start-up,
#: compilation, figures and files included: the tracking experiment's 9 runs of 2 s (18,000 steps)
#: took 66.7 s (numba) and 71.4 s (numpy) on a 2-core machine at a load average of 11-13, 3.7 and
#: 4.0 ms a step; the 7-joint teleop experiment's 50 runs (209,900 steps, at nice 10) took 141 s,
#: 0.67 ms a step (idle, the closed loop steps in about 0.2 ms)
SECONDS_PER_STEP = 4e-3
#: what each RBF centre of the controller's networks adds to a step (s): the controller's step alone
#: costs 22 ns a centre at 160,400 centres (3.5 ms a step), a whole tracking run there 8.9 ms a step
#: (55 ns a centre), both at a load average of 10-13
SECONDS_PER_CENTRE_STEP = 6e-8
#: the longest estimated wall time a command starts: beyond it the run is refused, naming the key
MAX_WALL_S = 24 * 3600.0

def available_memory() -> int:
    """Bytes this process may still allocate: the least of the memory the system reports
    available (``MemAvailable``), the cgroup's limit less its use, and the address-space limit
    (``RLIMIT_AS``); the physical memory if none can be read."""
    import os

    limits = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            cap = f.read().strip()
        if cap != "max":
            with open("/sys/fs/cgroup/memory.current") as f:
                limits.append(max(int(cap) - int(f.read().strip()), 0))
    except (OSError, ValueError):
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            limits.append(soft)
    except (ImportError, OSError, ValueError):
        pass
    if not limits:
        try:
            limits.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (ValueError, OSError, AttributeError):
            return 1 << 62
    return int(min(limits))


def run_budget(duration, key: str, *, dt: float = 1e-3, runs: int = 1, joints: int = 2,
               experiment: str | None = None, bytes_per_step: float | None = None, total_runs: int | None = None,
               parallel: int = 1, centres: int = 0, runs_key: str | None = None, max_wall_s: float = MAX_WALL_S,
               error: type[ValueError] = ArgumentError) -> dict:
    """Check that a command's runs fit the machine before one starts, naming ``key`` (the duration's).

    Memory: ``runs`` runs held at once of ``duration`` s (the value of ``key``) at the step ``dt``
    log ``bytes_per_step`` each step (default: :data:`LOG_BYTES_PER_JOINT_STEP` of ``experiment``
    x ``joints``); their logs must fit in half of :func:`available_memory`.

    Time: ``total_runs`` runs (default ``runs``) of as many steps, spread over ``parallel``
    processes, at :data:`SECONDS_PER_STEP` a step plus :data:`SECONDS_PER_CENTRE_STEP` for each of
    the networks' ``centres``, must be estimated at most ``max_wall_s``
    (:data:`MAX_WALL_S`, 24 h; ``inf`` where the processes are not known, a cluster's); ``runs_key`` (e.g. ``"--runs"``) is named beside ``key`` when there are several runs.

    Returns the estimate ``{"steps", "bytes", "wall_s"}`` (``steps`` those of the held runs);
    raises ``error`` naming ``key``, the estimate and the machine's memory, or the time bound."""
    duration = number(duration, key, minimum=0.0, exclusive=True, error=error)
    if bytes_per_step is None:
        per_joint = LOG_BYTES_PER_JOINT_STEP.get(experiment, LOG_BYTES_PER_JOINT_STEP_OTHER)
        bytes_per_step = per_joint * max(int(joints), 1)
    steps_per_run = duration / dt
    steps = steps_per_run * runs
    need = steps * bytes_per_step
    total = runs if total_runs is None else total_runs
    per_step = SECONDS_PER_STEP + max(int(centres), 0) * SECONDS_PER_CENTRE_STEP
    wall = steps_per_run * total * per_step / max(int(parallel), 1)
    avail = available_memory()
    if not need <= avail / 2:
        raise error(f"{key} = {duration:g} s: {runs} run(s) of {steps_per_run:.3g} steps of {dt * 1e3:g} ms would log "
                    f"about {need / 2**30:.3g} GiB ({bytes_per_step:g} B a step), but this machine has "
                    f"{avail / 2**30:.3g} GiB available (at most half of it is used): shorten {key}")
    if not wall <= max_wall_s:
        fewer = f" or lower {runs_key}" if runs_key and total > 1 else ""
        raise error(f"{key} = {duration:g} s: {total} run(s) of {steps_per_run:.3g} steps"
                    f"{f' over {parallel} processes' if parallel > 1 else ''} would take about {wall / 3600:.3g} h "
                    f"at {per_step * 1e3:.3g} ms a step, more than the {max_wall_s / 3600:g} h a command may "
                    f"run: shorten {key}{fewer}")
    return {"steps": int(steps), "bytes": float(need), "wall_s": float(wall)}
