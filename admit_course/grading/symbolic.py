"""Sympy expressions as data, and a bounded test of symbolic equality.

A student's sympy answer crosses from the worker to the grader as a tree of a few node kinds
(:func:`to_tree`), never as text to parse (``sympify`` evaluates strings):

``["S", name]`` symbol, ``["I", digits]`` integer, ``["Q", p, q]`` rational, ``["F", repr]`` float,
``["C", "pi" | "E" | "I"]`` constant, ``["+", [args]]``, ``["*", [args]]``, ``["^", base, exponent]``,
``["f", "exp" | "log" | "Abs", arg]``.

:func:`equal` decides ``student == reference`` in a separate process (:class:`_Service`) that is
killed if it runs longer than its time limit: rebuilding an expression and simplifying it can take
unbounded time on a crafted input, and the grader must never hang on one. The tree is rebuilt
there from the whitelist only, with symbols the caller declares (their assumptions included),
integers of at most :data:`MAX_DIGITS` digits and constant exponents with small numerator and
denominator; then a numeric test at the caller's points (30 digits) must agree before sympy is
asked to show that ``a - b`` simplifies to 0 (``simplify``; ``powsimp``/``powdenest`` with the
symbols' signs; ``radsimp``; optionally after a change of variables the caller gives).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

__all__ = ["to_tree", "check_tree", "to_sympy", "degree_bound", "equal", "evaluate", "clock"]

MAX_DIGITS = 30
MAX_EXP = 16
#: largest polynomial degree an expression may reach once its powers are multiplied out
#: (``((x^16)^16)^16`` is 4096: expanding it is what a crafted answer would make sympy do)
MAX_DEGREE = 256
#: memory (bytes) and CPU seconds of the process that checks expressions
SERVICE_MEMORY = 2 << 30
SERVICE_CPU = 600
FUNCTIONS = ("exp", "log", "Abs")
CONSTANTS = ("pi", "E", "I")


class _Unsupported(ValueError):
    pass


def to_tree(expr, max_nodes: int = 5000):
    """The tree of a sympy expression (see the module docstring); ValueError if not allowed."""
    import sympy

    count = [0]

    def walk(e, depth):
        count[0] += 1
        if count[0] > max_nodes:
            raise _Unsupported(f"more than {max_nodes} nodes")
        if depth > 200:
            raise _Unsupported("nested too deeply")
        if isinstance(e, sympy.Symbol):
            return ["S", str(e.name)[:40]]
        if e is sympy.pi:
            return ["C", "pi"]
        if e is sympy.E:
            return ["C", "E"]
        if e is sympy.I:
            return ["C", "I"]
        if isinstance(e, sympy.Integer):
            s = str(int(e))
            if len(s) > MAX_DIGITS + 1:
                raise _Unsupported("an integer with too many digits")
            return ["I", s]
        if isinstance(e, sympy.Rational):
            p, q = str(int(e.p)), str(int(e.q))
            if max(len(p), len(q)) > MAX_DIGITS + 1:
                raise _Unsupported("a rational with too many digits")
            return ["Q", p, q]
        if isinstance(e, sympy.Float):
            return ["F", repr(float(e))]
        if isinstance(e, sympy.Add):
            return ["+", [walk(a, depth + 1) for a in e.args]]
        if isinstance(e, sympy.Mul):
            return ["*", [walk(a, depth + 1) for a in e.args]]
        if isinstance(e, sympy.Pow):
            return ["^", walk(e.base, depth + 1), walk(e.exp, depth + 1)]
        name = type(e).__name__
        if name in FUNCTIONS and len(e.args) == 1:
            return ["f", name, walk(e.args[0], depth + 1)]
        raise _Unsupported(f"node {name} is not allowed")

    return walk(expr, 0)


def check_tree(tree, max_nodes: int = 5000) -> str | None:
    """``None`` if ``tree`` is well formed (kinds, arities, sizes), else what is wrong."""
    count = [0]

    def bad(t, depth) -> str | None:
        count[0] += 1
        if count[0] > max_nodes:
            return f"more than {max_nodes} nodes"
        if depth > 200:
            return "nested too deeply"
        if not isinstance(t, list) or not t or not isinstance(t[0], str):
            return "malformed node"
        k = t[0]
        if k == "S":
            return None if len(t) == 2 and isinstance(t[1], str) and 0 < len(t[1]) <= 40 else "bad symbol"
        if k == "I":
            ok = len(t) == 2 and isinstance(t[1], str) and len(t[1]) <= MAX_DIGITS + 1 and \
                t[1].lstrip("-").isdigit()
            return None if ok else "bad integer"
        if k == "Q":
            ok = len(t) == 3 and all(isinstance(x, str) and len(x) <= MAX_DIGITS + 1 and
                                     x.lstrip("-").isdigit() for x in t[1:]) and int(t[2]) != 0
            return None if ok else "bad rational"
        if k == "F":
            try:
                float(t[1])
                return None if len(t) == 2 and len(t[1]) <= 40 else "bad float"
            except (TypeError, ValueError, IndexError):
                return "bad float"
        if k == "C":
            return None if len(t) == 2 and t[1] in CONSTANTS else "bad constant"
        if k in "+*":
            if len(t) != 2 or not isinstance(t[1], list) or not t[1]:
                return "bad sum or product"
            for a in t[1]:
                m = bad(a, depth + 1)
                if m:
                    return m
            return None
        if k == "^":
            if len(t) != 3:
                return "bad power"
            return bad(t[1], depth + 1) or bad(t[2], depth + 1)
        if k == "f":
            if len(t) != 3 or t[1] not in FUNCTIONS:
                return "bad function"
            return bad(t[2], depth + 1)
        return f"unknown node kind {k!r}"

    try:
        return bad(tree, 0)
    except RecursionError:
        return "nested too deeply"


def to_sympy(tree, symbols: dict):
    """Rebuild a checked tree with the caller's ``symbols`` (name -> sympy Symbol).

    ValueError for an unknown symbol, an integer with more than :data:`MAX_DIGITS` digits or an
    exponent that is not a small constant rational.
    """
    import sympy

    problem = check_tree(tree)
    if problem:
        raise ValueError(problem)
    deg = degree_bound(tree)
    if deg > MAX_DEGREE:
        raise ValueError(f"the expression reaches degree {deg:g} once multiplied out, more than "
                         f"{MAX_DEGREE}")

    def build(t):
        k = t[0]
        if k == "S":
            if t[1] not in symbols:
                raise ValueError(f"unknown symbol {t[1]!r} (expected {', '.join(sorted(symbols))})")
            return symbols[t[1]]
        if k == "I":
            return sympy.Integer(int(t[1]))
        if k == "Q":
            return sympy.Rational(int(t[1]), int(t[2]))
        if k == "F":
            return sympy.Float(float(t[1]))
        if k == "C":
            return {"pi": sympy.pi, "E": sympy.E, "I": sympy.I}[t[1]]
        if k == "+":
            return sympy.Add(*[build(a) for a in t[1]])
        if k == "*":
            return sympy.Mul(*[build(a) for a in t[1]])
        if k == "^":
            base, ex = build(t[1]), build(t[2])
            if not (ex.is_Rational and abs(ex.p) <= MAX_EXP and abs(ex.q) <= MAX_EXP):
                raise ValueError("exponents must be constant rationals p/q with |p|, |q| <= 16")
            return sympy.Pow(base, ex)
        if k == "f":
            return getattr(sympy, t[1])(build(t[2]))
        raise ValueError(f"unknown node {k!r}")

    return build(tree)


def degree_bound(tree) -> float:
    """An upper bound of the degree a checked tree reaches once multiplied out: a power
    multiplies its base's degree by ``|p/q|`` (rounded up), a product adds its factors', a sum
    takes the largest; a function's argument counts as it is (``exp(x^200)`` is 200)."""
    memo: dict[int, float] = {}

    def d(t) -> float:
        key = id(t)
        if key in memo:
            return memo[key]
        k = t[0]
        if k in ("S",):
            v = 1.0
        elif k in ("I", "Q", "F", "C"):
            v = 0.0
        elif k == "+":
            v = max((d(a) for a in t[1]), default=0.0)
        elif k == "*":
            v = sum(d(a) for a in t[1])
        elif k == "^":
            e = t[2]
            if e[0] == "I":
                m = abs(int(e[1]))
            elif e[0] == "Q":
                m = -(-abs(int(e[1])) // max(1, abs(int(e[2]))))
            else:
                m = MAX_EXP
            v = d(t[1]) * max(1, m)
        elif k == "f":
            v = d(t[2])
        else:
            v = 0.0
        memo[key] = v
        return v

    return d(tree)


# ----------------------------------------------------------------------------- the service
def _symbols(spec: dict):
    import sympy

    return {name: sympy.Symbol(name, **{k: bool(v) for k, v in assumptions.items()})
            for name, assumptions in spec.items()}


def _zero(d, substitutions: dict) -> bool:
    """Is ``d`` shown to be 0 by one of a few rewritings? (Only asked after the numeric test
    passed, so a rewriting that assumes positive bases cannot accept a different value.)"""
    import sympy

    tries = [lambda e: sympy.simplify(e),
             lambda e: sympy.simplify(sympy.powsimp(sympy.powdenest(e, force=True), force=True)),
             lambda e: sympy.simplify(sympy.radsimp(sympy.expand(e)))]
    exprs = [d] + ([d.subs(substitutions)] if substitutions else [])
    return any(t(e) == 0 for e in exprs for t in tries)


def _equal_now(a_tree, b_tree, spec: dict, points: list[dict],
               substitutions: dict | None = None) -> tuple[bool, str]:
    import sympy

    syms = _symbols(spec)
    try:
        a = to_sympy(a_tree, syms)
    except ValueError as exc:
        return False, f"expression not accepted: {exc}"
    b = to_sympy(b_tree, syms)
    for pt in points:
        sub = {syms[k]: sympy.Float(v, 30) for k, v in pt.items()}
        try:
            va, vb = complex(a.evalf(30, subs=sub)), complex(b.evalf(30, subs=sub))
        except (TypeError, ValueError, ZeroDivisionError, OverflowError):
            return False, "the expression cannot be evaluated at a test point"
        if not (abs(va - vb) <= 1e-12 * (1.0 + abs(vb))):
            return False, "differs from the expected expression (numerically)"
    subs = {syms[k]: to_sympy(t, syms) for k, t in (substitutions or {}).items()}
    if _zero(a - b, subs):
        return True, "ok"
    return False, "not shown equal to the expected expression by sympy"


def _evaluate_now(a_tree, spec: dict, points: list[dict]) -> tuple[bool, str, list]:
    import sympy

    syms = _symbols(spec)
    try:
        a = to_sympy(a_tree, syms)
    except ValueError as exc:
        return False, f"expression not accepted: {exc}", []
    values = []
    for pt in points:
        sub = {syms[k]: sympy.Float(v, 30) for k, v in pt.items()}
        try:
            z = complex(a.evalf(30, subs=sub))
        except (TypeError, ValueError, ZeroDivisionError, OverflowError):
            return False, "the expression cannot be evaluated at a test point", []
        values.append([z.real, z.imag])
    return True, "ok", values


def _serve() -> None:  # pragma: no cover - runs in the service process
    for line in sys.stdin:
        req = json.loads(line)
        values: list = []
        try:
            if req.get("op") == "evaluate":
                ok, msg, values = _evaluate_now(req["a"], req["symbols"], req["points"])
            else:
                ok, msg = _equal_now(req["a"], req["b"], req["symbols"], req["points"],
                                     req.get("substitutions"))
        except Exception as exc:  # a malformed request is an answer, not a crash
            ok, msg = False, f"could not be checked ({type(exc).__name__})"
        sys.stdout.write(json.dumps({"ok": ok, "msg": msg, "values": values}) + "\n")
        sys.stdout.flush()


class _Service:
    """One child process answering equality questions, restarted after a timeout.

    The child lowers its own memory and CPU limits (:data:`SERVICE_MEMORY`,
    :data:`SERVICE_CPU`) before it reads a request. Each grading thread has its own
    (:func:`_service`): one submission's slow check never waits for another's. Answers are
    cached by request, timeouts never (a timeout is the submission's, not the expression's).
    """

    CACHE: dict[str, tuple] = {}
    CACHE_LOCK = threading.Lock()

    def __init__(self):
        self.proc: subprocess.Popen | None = None

    def _start(self) -> subprocess.Popen:
        from .sandbox import limited_python

        cmd = limited_python(SERVICE_MEMORY, SERVICE_CPU, "admit_course.grading.symbolic", "_serve")
        env = {k: v for k, v in os.environ.items() if k in ("PATH", "LANG", "LC_ALL", "HOME")}
        return subprocess.Popen(cmd, stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                env=env, start_new_session=True)

    def _stop(self) -> None:
        if self.proc is not None:
            try:
                self.proc.kill()
                self.proc.wait(timeout=5)
            except Exception:
                pass
            self.proc = None

    @staticmethod
    def _close(proc: subprocess.Popen | None) -> None:
        """Close the pipes of a stopped child (no thread of ours reading them)."""
        for pipe in (getattr(proc, "stdin", None), getattr(proc, "stdout", None)):
            if pipe is not None:
                try:
                    pipe.close()
                except Exception:
                    pass

    def __del__(self):
        """The thread this service belonged to ended (each thread has its own, :func:`_service`):
        its child is stopped and waited for and its pipes closed, not left running until this
        process exits."""
        proc = self.proc
        self._stop()
        self._close(proc)

    def ask(self, request: dict, timeout: float) -> tuple:
        key = json.dumps(request, sort_keys=True)
        with self.CACHE_LOCK:
            if key in self.CACHE:
                return self.CACHE[key]
        deadline = getattr(_CLOCK, "deadline", None)
        if deadline is not None:
            import time

            left = deadline - time.monotonic()
            if left <= 0:
                return (False, "not checked: the submission's time was used up", [])
            timeout = min(timeout, left)
        if self.proc is None or self.proc.poll() is not None:
            self._close(self.proc)          # a child that ended by itself: no reader left on its pipes
            self.proc = self._start()
        proc, result = self.proc, []

        def read():
            result.append(proc.stdout.readline())

        try:
            proc.stdin.write(key + "\n")
            proc.stdin.flush()
        except OSError:
            self._stop()
            self._close(proc)
            return (False, "could not be checked (the checking process ended)", [])
        th = threading.Thread(target=read, daemon=True)
        th.start()
        th.join(timeout)
        if th.is_alive() or not result or not result[0]:
            self._stop()
            # the child is gone, so its output ends and the reader returns; its pipes are closed
            # then (a reader still blocked, on output some other process holds open, keeps them)
            th.join(1.0)
            if not th.is_alive():
                self._close(proc)
            return (False, f"could not be checked within {timeout:.3g} s", [])   # not cached
        msg = json.loads(result[0])
        answer = (bool(msg["ok"]), str(msg["msg"]), msg.get("values", []))
        with self.CACHE_LOCK:
            self.CACHE[key] = answer
        return answer


_LOCAL = threading.local()
_CLOCK = threading.local()


def _service() -> _Service:
    if getattr(_LOCAL, "service", None) is None:
        _LOCAL.service = _Service()
    return _LOCAL.service


class clock:
    """``with clock(deadline): ...``: the symbolic checks of this thread end by ``deadline``
    (a ``time.monotonic()`` value), the submission's own; past it a check fails, uncached."""

    def __init__(self, deadline: float | None):
        self.deadline = deadline

    def __enter__(self):
        self.saved = getattr(_CLOCK, "deadline", None)
        _CLOCK.deadline = self.deadline
        return self

    def __exit__(self, *exc):
        _CLOCK.deadline = self.saved


def equal(student_tree, reference, symbols: dict, points: list[dict],
          substitutions: dict | None = None, timeout: float = 20.0) -> tuple[bool, str]:
    """``(equal, message)``: the student's tree against a sympy ``reference``.

    ``symbols``: ``{name: {assumption: bool}}`` (e.g. ``{"a": {"negative": True}}``), auxiliary
    symbols of ``substitutions`` included; ``points``: values of the symbols for the numeric test
    (which must pass first); ``substitutions``: ``{name: sympy expression}``, a change of
    variables that may help sympy show the difference is 0 (``q = r w**4`` clears a nested root).
    Runs in a separate, limited process, stopped after ``timeout`` seconds or at this thread's
    :class:`clock` (then: "not equal", never cached).
    """
    req = {"op": "equal", "a": student_tree, "b": to_tree(reference), "symbols": symbols,
           "points": points,
           "substitutions": {k: to_tree(v) for k, v in (substitutions or {}).items()}}
    ok, msg, _ = _service().ask(req, timeout)
    return ok, msg


def evaluate(student_tree, symbols: dict, points: list[dict],
             timeout: float = 20.0) -> tuple[bool, str, list[complex]]:
    """``(ok, message, values)``: the student's tree evaluated (30 digits) at ``points``.

    Same process and limits as :func:`equal`.
    """
    req = {"op": "evaluate", "a": student_tree, "symbols": symbols, "points": points}
    ok, msg, values = _service().ask(req, timeout)
    return ok, msg, [complex(re, im) for re, im in values]
