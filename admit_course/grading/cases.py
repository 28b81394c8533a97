"""Test cases of the exercises as data: inputs, points, and a comparison run by the grader.

A :class:`Case` does not call the student's function itself. It gives

- ``inputs()``: a list of keyword-argument dicts (seeded, deterministic),
- ``points`` and a ``name`` (printed by ``check(...)`` and written in the grades),
- ``verify(inputs, outputs)``: raises :class:`AssertionError` with a message if the outputs
  (one per input: the decoded return value or a :class:`~admit_course.grading.codec.Raised`)
  are wrong.

The same case runs three ways with the same verdict: as a pytest test (public tests in
``tests/exercises/``, hidden ones in ``tests/exercises_hidden/``), in a notebook through
:func:`admit_course.grading.check`, and in the grader, where the call happens in a sandboxed
worker process and ``verify`` in the grader's own process.

Comparisons are written with the helpers below (:func:`close`, :func:`raises`,
:func:`satisfies`); their tolerances are part of each test file's documentation. Every
comparison is written ``not (err <= tol)`` and requires finite outputs, so a NaN never passes.

Each case has a ``kind``: ``"correct"`` (the answer compared with an independent
computation), ``"property"`` (a property a right answer has, which a trivial one may have too)
or ``"bad_input"`` (the documented ``ValueError``). :func:`score` awards the points of the
``property`` and ``bad_input`` cases of a function only when every ``correct`` case of that
function passes: a function that raises everywhere, or returns zeros, earns nothing.
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .codec import Opaque, Raised, SympyTree, encode, decode, finite, roundtrip

__all__ = [
    "Case", "close", "assert_close", "raises", "satisfies", "run_inprocess", "pytest_tests",
    "load_cases", "exercise_function", "score", "KINDS", "REPO_ROOT", "PUBLIC_DIR", "HIDDEN_DIR",
]

#: kinds of cases (see the module docstring)
KINDS = ("correct", "property", "bad_input")

#: the repository (instructor tree or student release) this package lives in
REPO_ROOT = Path(__file__).resolve().parents[2]
PUBLIC_DIR = Path("tests") / "exercises"
HIDDEN_DIR = Path("tests") / "exercises_hidden"


@dataclass(frozen=True)
class Case:
    """One graded test of one exercise.

    Parameters
    ----------
    exercise : str
        ``"<module>.<function>"`` under :mod:`admit_course.exercises`, e.g.
        ``"ex01_angles.vector_angle"``.
    name : str
        Short description, printed with the verdict.
    points : int
        Points awarded if every output is right.
    inputs : callable
        ``inputs() -> list[dict]``: keyword arguments of each call (numbers, bools, arrays).
    verify : callable
        ``verify(inputs, outputs) -> None``; raises ``AssertionError`` naming what is wrong.
    hidden : bool
        ``True`` for instructor-only tests.
    kind : str, optional
        ``"correct"``, ``"property"`` or ``"bad_input"`` (module docstring); by default the
        kind of the ``verify`` helper (:func:`raises`: bad input, :func:`satisfies`: property,
        anything else: correct).
    driver : str, optional
        Name of a loop in :mod:`admit_course.grading.drivers`: each input is then one call
        ``driver(fn, **inputs)`` (a closed loop around the student's step function).
    """

    exercise: str
    name: str
    points: int
    inputs: Callable[[], list[dict]]
    verify: Callable[[list[dict], list[Any]], None] = field(repr=False)
    hidden: bool = False
    kind: str = ""
    driver: str | None = None

    def __post_init__(self):
        if not self.kind:
            object.__setattr__(self, "kind", getattr(self.verify, "kind", "correct"))
        if self.kind not in KINDS:
            raise ValueError(f"{self.exercise}::{self.name}: kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def id(self) -> str:
        return f"{self.exercise}::{self.name}"

    @property
    def gated(self) -> bool:
        """Its points come only with every correctness case of the same function."""
        return self.kind != "correct"


# ----------------------------------------------------------------------------- comparisons
def _describe(out: Any) -> str:
    if isinstance(out, (Raised, Opaque, SympyTree)):
        return str(out)[:300]
    return f"returned {out!r}"[:300]


def _numeric(out: Any, what: str) -> Any:
    """``out`` as float array(s), or AssertionError naming what came back instead."""
    if isinstance(out, (Raised, Opaque, SympyTree)):
        raise AssertionError(f"{what}: {str(out)[:300]}")
    if isinstance(out, tuple):
        return tuple(_numeric(o, what) for o in out)
    if isinstance(out, dict):
        raise AssertionError(f"{what}: returned a dict, expected numbers")
    try:
        arr = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{what}: returned {str(out)[:100]!r}, expected numbers") from None
    return arr


def _allclose(actual, expected, rtol, atol, what, rel_to_max=False) -> None:
    if isinstance(expected, tuple):
        if not isinstance(actual, tuple) or len(actual) != len(expected):
            n = len(actual) if isinstance(actual, tuple) else 1
            raise AssertionError(f"{what}: expected {len(expected)} outputs, got {n}")
        for i, (a, e) in enumerate(zip(actual, expected)):
            _allclose(a, e, rtol, atol, f"{what}, output {i}", rel_to_max)
        return
    if isinstance(actual, tuple):
        try:
            actual = np.asarray(actual, dtype=float)
        except (TypeError, ValueError):
            raise AssertionError(f"{what}: expected one array, got {len(actual)} outputs") from None
    e = np.asarray(expected, dtype=float)
    a = np.asarray(actual, dtype=float)
    if a.shape != e.shape:
        raise AssertionError(f"{what}: expected shape {e.shape}, got {a.shape}")
    # comparisons written out (no np.allclose / math.isclose): the grader's own arithmetic
    with np.errstate(invalid="ignore", over="ignore"):
        ok_inf = (np.isinf(e) & (a == e))
        err = np.abs(a - e)
        scale = np.max(np.abs(e[np.isfinite(e)]), initial=0.0) if rel_to_max else np.abs(e)
        bad = ~(ok_inf | (np.isfinite(a) & np.isfinite(e) & (err <= atol + rtol * scale)))
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if a.ndim else ()
        raise AssertionError(
            f"{what}: expected {e[idx] if a.ndim else e} at index {idx}, got "
            f"{a[idx] if a.ndim else a} (rtol={rtol:g}, atol={atol:g})"
        )


def assert_close(actual: Any, expected: Any, rtol: float = 1e-9, atol: float = 1e-12,
                 what: str = "output", rel_to_max: bool = False) -> None:
    """AssertionError unless ``actual`` (decoded output) is within tolerance of ``expected``."""
    _allclose(_numeric(actual, what), expected, rtol, atol, what, rel_to_max)


def close(oracle: Callable[..., Any] | str, rtol: float = 1e-9, atol: float = 1e-12,
          equivalent: Callable[[Any, Any, dict], Any] | None = None, rel_to_max: bool = False):
    """A ``verify`` comparing each output with ``oracle(**inputs)``, element-wise.

    ``oracle`` may also be the name of a private input key (``"_expected"``) holding the
    expected output.

    ``|actual − expected| <= atol + rtol·|expected|`` (infinities must match exactly);
    with ``rel_to_max`` the relative part uses the largest ``|expected|`` of that output
    (for matrices whose entries span many orders of magnitude).
    ``equivalent(actual, expected, inputs)``, if given, maps an acceptable variant of the
    answer (e.g. an angle wrapped by 2π, the other sign of a sign-free solution) onto the
    oracle's convention before comparing.
    """

    cache: dict[str, Any] = {}  # the oracle's answers, by input (the grader asks many times)

    def expected_for(inp: dict) -> Any:
        if isinstance(oracle, str):
            return inp[oracle]
        public = {k: v for k, v in inp.items() if not k.startswith("_")}
        key = _input_key(public)
        if key not in cache:
            if len(cache) >= ORACLE_CACHE:     # each student's problems are their own: bounded
                cache.clear()
            cache[key] = oracle(**public)
        return cache[key]

    def verify(inputs: list[dict], outputs: list[Any]) -> None:
        for k, (inp, out) in enumerate(zip(inputs, outputs)):
            what = f"call {k}"
            actual = _numeric(out, what)
            expected = expected_for(inp)
            if equivalent is not None:
                actual = equivalent(actual, expected, inp)
            _allclose(actual, expected, rtol, atol, what, rel_to_max)

    return verify


def _input_key(inputs: dict) -> bytes:
    """A digest of a call's inputs (the grader's own data): equal inputs, equal keys. Arrays by
    dtype, shape and bytes, without the text of every number."""
    h = hashlib.sha256()
    for name in sorted(inputs):
        value = inputs[name]
        h.update(name.encode() + b"\0")
        if isinstance(value, np.ndarray):
            arr = np.ascontiguousarray(value)
            h.update(f"nd {arr.dtype.str} {arr.shape}".encode() + b"\0" + arr.tobytes())
        else:
            h.update(json.dumps(encode(value), sort_keys=True, allow_nan=True).encode())
        h.update(b"\1")
    return h.digest()


def raises(type_name: str = "ValueError", match: str | None = None):
    """A ``verify`` requiring every call to raise ``type_name`` (or a subclass)."""

    def verify(inputs: list[dict], outputs: list[Any]) -> None:
        for k, out in enumerate(outputs):
            if not (isinstance(out, Raised) and out.is_a(type_name)):
                raise AssertionError(f"call {k}: expected {type_name}, {_describe(out)}")
            if match is not None and match.lower() not in out.msg.lower():
                raise AssertionError(f"call {k}: the message should mention {match!r}: {out.msg[:200]!r}")

    verify.kind = "bad_input"
    return verify


def satisfies(prop: Callable[[dict, Any], str | None], allow_nonfinite: bool = False):
    """A ``verify`` from a property: ``prop(inputs, output)`` returns an error text or None.

    Outputs must be finite numbers (a NaN or an infinity fails before ``prop`` sees it) unless
    ``allow_nonfinite``; ``prop`` itself should compare as ``not (err <= tol)``.
    """

    def verify(inputs: list[dict], outputs: list[Any]) -> None:
        for k, (inp, out) in enumerate(zip(inputs, outputs)):
            if isinstance(out, (Raised, Opaque)):
                raise AssertionError(f"call {k}: {str(out)[:300]}")
            if not allow_nonfinite and not finite(out):
                raise AssertionError(f"call {k}: the output is not finite")
            msg = prop(inp, out)  # sees the private "_" keys too
            if msg:
                raise AssertionError(f"call {k}: {str(msg)[:300]}")

    verify.kind = "property"
    return verify


# ----------------------------------------------------------------------------- running
def exercise_function(exercise: str):
    """Import ``admit_course.exercises.<module>`` and return the function."""
    module, func = exercise.split(".")
    mod = importlib.import_module(f"admit_course.exercises.{module}")
    return getattr(mod, func)


def call_all(fn: Callable, inputs: list[dict], driver: str | None = None) -> list[Any]:
    """Call ``fn(**kw)`` (or ``driver(fn, **kw)``) for each input; the encoded outputs.

    Exceptions are recorded as outputs (judged by ``verify``).
    """
    from .drivers import DRIVERS

    outs = []
    for kw in inputs:
        kw = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in kw.items()}
        try:
            out = DRIVERS[driver](fn, **kw) if driver else fn(**kw)
            outs.append(encode(out))
        except Exception as exc:  # recorded, judged by verify
            outs.append(encode(Raised.from_exception(exc)))
    return outs


_INPUTS: dict[tuple[Case, str], list[dict]] = {}
#: most answers one ``close`` oracle keeps (inputs differ per student: a class's would pile up)
ORACLE_CACHE = 256


def full_inputs(case: Case) -> list[dict]:
    """The case's inputs after the JSON round trip, including its private ``_`` keys.

    Computed once per case and student (inputs are deterministic given the student id of
    :mod:`admit_course.grading.students`, from which a graded exercise draws its problem) and
    cached; callers must not mutate them (calls get copies).
    """
    from .codec import decode_inputs
    from .students import student_id

    key = (case, student_id())
    if key not in _INPUTS:
        _INPUTS[key] = [decode_inputs({k: encode(v) for k, v in kw.items()})
                        for kw in case.inputs()]
    return _INPUTS[key]


def forget_inputs(sid: str) -> None:
    """Drop the inputs :func:`full_inputs` keeps for student ``sid`` (a grader is done with
    that student; about 2 MB each)."""
    for key in [k for k in list(_INPUTS) if k[1] == sid]:
        _INPUTS.pop(key, None)


def case_inputs(case: Case) -> list[dict]:
    """The keyword arguments of each call, as the worker receives them.

    Keys starting with ``_`` are private to the case (e.g. an expected value the inputs were
    built from): ``verify`` sees them, the student's function does not.
    """
    return [{k: v for k, v in kw.items() if not k.startswith("_")} for kw in full_inputs(case)]


def judge(case: Case, outputs: list[Any]) -> tuple[bool, str]:
    """Run ``case.verify`` on decoded outputs: ``(passed, message)`` (message cut to 300)."""
    inputs = full_inputs(case)
    if len(outputs) != len(inputs):
        return False, f"expected {len(inputs)} outputs, got {len(outputs)}"
    try:
        case.verify(inputs, list(outputs))
    except AssertionError as exc:
        return False, (str(exc) or "wrong answer")[:300]
    except Exception as exc:  # a verify that chokes on a weird output is a wrong answer
        return False, f"output could not be checked ({type(exc).__name__}: {str(exc)[:200]})"
    return True, "ok"


def score(cases: Sequence[Case], passed: dict[str, bool]) -> dict[str, int]:
    """Points per case id: a passed case's points, except that the ``property`` and
    ``bad_input`` cases of a function score only if all its ``correct`` cases passed."""
    right: dict[str, bool] = {}
    for c in cases:
        if c.kind == "correct":
            right[c.exercise] = right.get(c.exercise, True) and bool(passed.get(c.id))
    out = {}
    for c in cases:
        ok = bool(passed.get(c.id))
        if c.gated:
            ok = ok and right.get(c.exercise, False)
        out[c.id] = c.points if ok else 0
    return out


GATE_NOTE = "passed; its points come with the function's correctness tests, which did not all pass"


def run_inprocess(case: Case, fn: Callable | None = None) -> tuple[bool, str]:
    """Run one case in this process (pytest and ``check``); same path as the grader.

    The package's own implementation of the exercise is stubbed during each call
    (:func:`admit_course.grading.guard.delegation_guard`), as it is in the grader's sandbox.

    Raises
    ------
    NotImplementedError
        If the exercise is still the release's stub (any call raised it).
    """
    from .guard import delegation_guard

    fn = exercise_function(case.exercise) if fn is None else fn
    with delegation_guard(case.exercise):
        raw = call_all(fn, case_inputs(case), case.driver)
    outputs = [roundtrip(decode(o)) for o in raw]
    for out in outputs:
        if isinstance(out, Raised) and out.is_a("NotImplementedError"):
            raise NotImplementedError(f"{case.exercise} is not implemented yet: {out.msg}")
    return judge(case, outputs)


def pytest_tests(cases: Sequence[Case]):
    """A pytest test function parametrized over ``cases`` (assign it to ``test_...``)."""
    import pytest

    @pytest.mark.parametrize("case", list(cases), ids=[c.id for c in cases])
    def test_case(case: Case) -> None:
        passed, msg = run_inprocess(case)
        assert passed, f"{case.id} ({case.points} pt): {msg}"

    return test_case


# ----------------------------------------------------------------------------- loading
def _load_file(path: Path, tag: str):
    name = f"_admit_cases_{tag}_{path.stem}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def load_cases(root: Path | str | None = None, hidden: bool = False,
               exercise: str | None = None, warmups: bool = False) -> list[Case]:
    """The cases (``CASES`` lists) of ``root/tests/exercises`` (and ``…_hidden`` if asked).

    Parameters
    ----------
    root : path, optional
        Repository root; default the one this package lives in.
    hidden : bool
        Include the instructor-only tests (an error if they are absent).
    exercise : str, optional
        Only this exercise's cases (``"ex01_angles.vector_angle"``) or one module's
        (``"ex01_angles"``).
    warmups : bool
        Include the ungraded warm-ups' cases (``registry.WARMUPS``; a notebook's self-check).
        The grader leaves them out: they earn no points. Asking for one ``exercise`` by name
        includes it whatever its kind.
    """
    from .registry import WARMUPS

    root = Path(root) if root is not None else REPO_ROOT
    dirs = [("public", root / PUBLIC_DIR)]
    if hidden:
        dirs.append(("hidden", root / HIDDEN_DIR))
    cases: list[Case] = []
    for tag, d in dirs:
        if not d.is_dir():
            raise FileNotFoundError(f"no {tag} tests at {d}")
        for path in sorted(d.glob("test_ex*.py")):
            mod = _load_file(path, tag + str(abs(hash(str(root)))))
            for c in getattr(mod, "CASES", []):
                if tag == "hidden" and not c.hidden:
                    c = dataclasses.replace(c, hidden=True)
                cases.append(c)
    if exercise is not None:
        cases = [c for c in cases
                 if c.exercise == exercise or c.exercise.split(".")[0] == exercise]
        if not cases:
            raise ValueError(f"no tests for exercise {exercise!r}")
        if exercise not in WARMUPS and not warmups:
            cases = [c for c in cases if c.exercise not in WARMUPS] or cases
    elif not warmups:
        cases = [c for c in cases if c.exercise not in WARMUPS]
    return cases
