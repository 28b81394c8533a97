"""The instructor's grader: every submission in its own sandbox, every verdict here.

One :class:`GradingRun` per grading run builds, once, the grader's copy of the package (the
student release's, with the package's own implementation of every exercise stubbed,
:func:`~admit_course.grading.release.build_grading_package`) and holds the sandbox
(:mod:`.sandbox`). Each submission is graded as the student its name stands for
(:func:`.intake.student_id`: ``alice`` or ``alice.zip``): its cases' inputs are that student's
problems, drawn from the id (:func:`.students.as_student`), and judged under it, so an answer
right for a classmate's problems is wrong for this student's. For each submission (a folder
holding ``exNN_*.py`` files, directly or under ``admit_course/exercises/``, or a ``.zip`` of
them):

1. **intake** (:mod:`.intake`): only regular files with exercise names, size-capped; links,
   devices and FIFOs are refused (one line each, in the notes and on stderr). A module the
   student did not hand in is the release's stub (no free points);
2. a **worker** (``_worker.py``) starts in a fresh sandbox holding only that copy of the package
   and this submission. The grader drives it: ``{"run": exercise}`` per exercise on its stdin,
   one JSON line of outputs back. **The grader owns the clock**: each exercise has a deadline
   (``timeout`` from the moment it was asked for) and the submission one more
   (``submission_timeout``); nothing the worker sends moves them. At a deadline, or when the
   worker dies, the whole sandbox is killed and a fresh one continues with the next exercise;
3. **everything read is bounded**: a line over :data:`LINE_CAP` is discarded (an over-size
   answer is a wrong one), at most :data:`TOTAL_CAP` bytes per worker, the last
   :data:`STDERR_TAIL` bytes of stderr are kept (never shown to a student);
4. the outputs are **judged in the grader's process** (:func:`~admit_course.grading.cases.judge`,
   :func:`~admit_course.grading.cases.score`), reduced first to numbers and arrays
   (:func:`~admit_course.grading.codec.data_only`): whatever the student's code patches in its
   own process changes no verdict. Symbolic checks run in a limited process within the
   submission's own time (:class:`~admit_course.grading.symbolic.clock`).

Feedback (``grades.json``): each test's name, pass/fail and points; never its inputs, expected
values, messages or anything the student's code wrote (``check`` in a notebook gives the
public tests' messages).

One CSV row per submission, rewritten atomically after each one (and a complete file at the
end, a row for every submission given, even those that could not be graded):
``student, score, max, per_exercise, notes``, ``per_exercise`` reading ``ex04_push.peak_bend=4/8; …``.
"""
from __future__ import annotations

import base64
import csv
import io
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .cases import REPO_ROOT, Case, case_inputs, forget_inputs, judge, load_cases, score
from .codec import Raised, data_only, decode, encode
from .intake import IntakeError, csv_cell, read_roster, read_submission, safe_text, student_id
from .registry import EXERCISES, MODULES
from .release import build_grading_package
from .symbolic import clock as symbolic_clock
from .sandbox import Bwrap, Limits, SandboxError, Unsandboxed, preflight
from .students import as_student, student_id as current_student

__all__ = ["Grade", "GradingRun", "GradingError", "grade_submission", "grade_all", "write_csv",
           "LINE_CAP", "TOTAL_CAP", "STDERR_TAIL"]

#: longest line read from a worker (bytes); a longer one is discarded
LINE_CAP = 16 << 20
#: most bytes read from one worker's stdout; beyond that it is killed
TOTAL_CAP = 256 << 20
#: bytes of a worker's stderr kept (the tail)
STDERR_TAIL = 4096
#: steps of a closed-loop run asked again of the student's step, picked at random per run
SPOT_CHECKS = 12
#: note text of a student's string (an exception message) at most
NOTE_CAP = 200

NO_SANDBOX_WARNING = ("WARNING: grading WITHOUT a sandbox (--no-sandbox): the submissions' code "
                      "runs as you, can read and write every file you can (the hidden tests, the "
                      "grades, other submissions) and reach the network. Grade untrusted code "
                      "only with bubblewrap.")


class GradingError(RuntimeError):
    """The grading run cannot start (the message is one line)."""


@dataclass
class Grade:
    student: str
    score: int = 0
    max: int = 0
    per_exercise: dict[str, list[int]] = field(default_factory=dict)  # id -> [score, max]
    tests: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)   # one line each, printed by grade_all
    #: what its sandboxes used, summed over them (their cgroups' counts; empty without
    #: cgroups): ``cpu_s``, ``throttled``, ``oom_kills``, ``forks_refused``, ``sandboxes``,
    #: and ``memory_peak_mb`` (the largest); kept out of the CSV and the feedback
    usage: dict = field(default_factory=dict)

    def add_usage(self, used: dict | None) -> None:
        if not used:
            return
        self.usage["sandboxes"] = self.usage.get("sandboxes", 0) + 1
        for key, value in used.items():
            if value is None:
                continue
            if key == "memory_peak_mb":
                self.usage[key] = max(self.usage.get(key, 0.0), value)
            else:
                self.usage[key] = self.usage.get(key, 0) + value

    def row(self) -> dict:
        per = "; ".join(f"{k}={v[0]}/{v[1]}" for k, v in self.per_exercise.items())
        return {"student": self.student, "score": self.score, "max": self.max,
                "per_exercise": per, "notes": " | ".join(self.notes)}

    def feedback(self) -> dict:
        return {"student": self.student, "score": self.score, "max": self.max,
                "per_exercise": self.per_exercise, "notes": self.notes, "tests": self.tests}


def _canon(data) -> str:
    """Encoded data as one canonical text (two encodings of the same numbers compare equal)."""
    return json.dumps(data, sort_keys=True, allow_nan=True)


def _clean(text: str, cap: int = NOTE_CAP) -> str:
    """A string made safe for a note, a log line or a feedback file (:func:`.intake.safe_text`)."""
    return safe_text(text, cap)


# ----------------------------------------------------------------------------- worker I/O
_EOF, _OVERSIZE, _FLOOD = object(), object(), object()


class _WorkerIO:
    """Bounded reading of one worker's stdout (lines) and stderr (a tail)."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.lines: queue.Queue = queue.Queue()
        self.tail = bytearray()
        self._threads = [threading.Thread(target=self._read_out, daemon=True),
                         threading.Thread(target=self._read_err, daemon=True)]
        for th in self._threads:
            th.start()

    def _read_out(self) -> None:
        fd = self.proc.stdout.fileno()
        buf, over, total = bytearray(), False, 0
        try:
            while True:
                chunk = os.read(fd, 1 << 16)
                if not chunk:
                    break
                total += len(chunk)
                if total > TOTAL_CAP:
                    self.lines.put(_FLOOD)
                    while os.read(fd, 1 << 16):    # drained, not kept, until the kill
                        pass
                    return
                start = 0
                while True:
                    i = chunk.find(b"\n", start)
                    piece = chunk[start:] if i < 0 else chunk[start:i]
                    if not over:
                        if len(buf) + len(piece) > LINE_CAP:
                            over = True
                            buf = bytearray()
                        else:
                            buf += piece
                    if i < 0:
                        break
                    self.lines.put(_OVERSIZE if over else bytes(buf))
                    buf, over = bytearray(), False
                    start = i + 1
        except OSError:
            pass
        finally:
            self.lines.put(_EOF)

    def _read_err(self) -> None:
        fd = self.proc.stderr.fileno()
        try:
            while True:
                chunk = os.read(fd, 1 << 16)
                if not chunk:
                    break
                self.tail += chunk
                if len(self.tail) > STDERR_TAIL:
                    del self.tail[:-STDERR_TAIL]
        except OSError:
            pass

    def send_line(self, line: str) -> bool:
        try:
            self.proc.stdin.write((line + "\n").encode())
            self.proc.stdin.flush()
            return True
        except (OSError, ValueError):
            return False

    def get(self, deadline: float):
        """The next line (bytes), or _EOF/_OVERSIZE/_FLOOD, or None at the deadline."""
        try:
            return self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return None

    def kill(self) -> None:
        proc = self.proc
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGKILL)   # the sandbox: its own session and group
            except (ProcessLookupError, PermissionError):
                try:
                    proc.kill()
                except OSError:
                    pass
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        try:
            proc.stdin.close()
        except Exception:
            pass
        # the pipes are closed once their readers saw the end (never under a reading thread)
        for th in self._threads:
            th.join(timeout=5)
        for stream, th in zip((proc.stdout, proc.stderr), self._threads):
            if not th.is_alive():
                try:
                    stream.close()
                except Exception:
                    pass

    def exit_text(self) -> str:
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return "did not exit"
        if code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exit {code}"


# ----------------------------------------------------------------------------- one run
class GradingRun:
    """Everything a grading run shares: the package copy, the inputs, the sandbox.

    Parameters
    ----------
    cases : sequence of Case
    instructor_root : path
        The instructor's tree (its ``admit_course`` is copied, stubbed).
    sandbox : bool
        Bubblewrap (:class:`~.sandbox.Bwrap`); ``False`` runs without (:class:`~.sandbox.Unsandboxed`).
    timeout : float
        Seconds per exercise, from the moment the grader asks for it.
    submission_timeout : float, optional
        Seconds per submission, all exercises and restarts included (default
        ``max(120, 3 × timeout)``).
    startup_timeout : float
        Seconds for a worker to start (within the submission's time).
    cgroup : bool
        Each sandbox in its own cgroup (:func:`~.sandbox.open_cgroups`: cgroup v2, or the v1
        hierarchies); without one (``False``) the limits are per process only. Where neither
        can be used, a :class:`~.sandbox.CgroupError` unless ``False``.

    Raises
    ------
    SandboxError
        If the sandbox cannot be used (one line).
    """

    def __init__(self, cases: Sequence[Case], *, instructor_root: Path = REPO_ROOT,
                 sandbox: bool = True, timeout: float = 10.0,
                 submission_timeout: float | None = None, startup_timeout: float = 30.0,
                 limits: Limits = Limits(), work: Path | None = None, cgroup: bool = True):
        if not timeout > 0:
            raise ValueError(f"timeout must be > 0, got {timeout}")
        self.cases = list(cases)
        self.timeout = float(timeout)
        self.submission_timeout = float(submission_timeout) if submission_timeout else \
            max(120.0, 3.0 * self.timeout)
        self.startup_timeout = float(startup_timeout)
        self.work = Path(work) if work is not None else Path(tempfile.mkdtemp(prefix="admit_grade_"))
        self._count = 0
        self._lock = threading.Lock()
        try:
            os.chmod(self.work, 0o711)
            course = Path(tempfile.mkdtemp(prefix="c", dir=self.work))
            self.runner = (Bwrap(course, self.work, limits, cgroup=cgroup) if sandbox
                           else Unsandboxed(course, self.work, limits))
            build_grading_package(course, instructor_root)
            os.chmod(course, 0o755)
            self.stubs = {p.name: p.read_bytes()
                          for p in (course / "admit_course" / "exercises").glob("ex*.py")}
            self.by_ex: dict[str, list[Case]] = {}
            for c in self.cases:
                self.by_ex.setdefault(c.exercise, []).append(c)
            # each case's request per student id, sent to the sandbox only when that case is
            # asked for (built under the submission's id: its problems are drawn from it)
            self._requests: dict[tuple[str, str], str] = {}
        except BaseException:
            self.close()
            raise

    def request(self, c: Case) -> str:
        """Case ``c``'s request for the current student id (:func:`.students.as_student`)."""
        key = (c.id, current_student())
        line = self._requests.get(key)
        if line is None:
            line = json.dumps({"run": c.exercise, "case": c.id, "driver": c.driver,
                               "calls": [{k: encode(v) for k, v in kw.items()}
                                         for kw in case_inputs(c)]},
                              allow_nan=True)
            with self._lock:
                self._requests[key] = line
        return line

    def forget(self, sid: str) -> None:
        """Drop the requests and inputs built for student ``sid`` (graded)."""
        with self._lock:
            for key in [k for k in self._requests if k[1] == sid]:
                del self._requests[key]
        forget_inputs(sid)

    @property
    def sandboxed(self) -> bool:
        return self.runner.sandboxed

    def close(self) -> None:
        if hasattr(self, "runner"):
            self.runner.close()
        shutil.rmtree(self.work, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -------------------------------------------------------------- one submission
    def grade(self, submission: Path, name: str | None = None, *, timeout: float | None = None,
              submission_timeout: float | None = None) -> Grade:
        """Grade one submission (``timeout``, ``submission_timeout``: this one's, if given) as
        the student ``name`` stands for (default: the submission's file name).

        Raises
        ------
        GradingError
            If that name is not a student id (:data:`.intake.STUDENT_ID`): its problems cannot
            be drawn.
        """
        submission = Path(submission)
        self_timeout = self.timeout
        limit = float(submission_timeout) if submission_timeout else self.submission_timeout
        t_end = time.monotonic() + limit
        if timeout is not None:
            if not timeout > 0:
                raise ValueError(f"timeout must be > 0, got {timeout}")
            self_timeout = float(timeout)
        g = Grade(student=_clean(name or student_id(submission.name) or submission.name, 100))
        sid = student_id(name) if name else student_id(submission.name)
        if sid is None:
            raise GradingError(f"not a student id, so its problems cannot be drawn: {g.student!r}")
        with as_student(sid):
            try:
                return self._grade(submission, g, t_end, self_timeout, limit)
            finally:
                self.forget(sid)

    def _grade(self, submission: Path, g: Grade, t_end: float, self_timeout: float,
               limit: float) -> Grade:
        """Grade ``submission`` under the current student id (its cases' inputs are that
        student's problems, built and judged under it)."""
        for ex, cs in self.by_ex.items():
            g.per_exercise[ex] = [0, sum(c.points for c in cs)]
        g.max = sum(v[1] for v in g.per_exercise.values())
        try:
            intake = read_submission(submission)
        except IntakeError as exc:
            g.errors.append(str(exc))
            g.notes.append(f"not graded: {exc}")
            self._judge(g, {}, {}, default="not graded")
            return g
        for p in intake.problems:
            g.errors.append(_clean(p, 300))
            g.notes.append(_clean(p, 300))
        files = {}
        for mod in MODULES:
            fname = mod + ".py"
            if fname in intake.files:
                files[fname] = intake.files[fname]
            else:
                files[fname] = self.stubs[fname]
                g.notes.append(f"missing {fname}")
        outputs, problems = self._run(files, list(self.by_ex), t_end, g, self_timeout, limit)
        with symbolic_clock(t_end):      # judging is charged to the submission's own time
            self._judge(g, outputs, problems)
        return g

    def _judge(self, g: Grade, outputs: dict, problems: dict, default: str = "no output") -> None:
        passed, messages = {}, {}
        for ex, cs in self.by_ex.items():
            if ex in problems:
                g.notes.append(f"{ex}: {problems[ex]}")
            per_case = outputs.get(ex)
            for i, c in enumerate(cs):
                if per_case is None or i >= len(per_case):
                    ok, msg = False, problems.get(ex, default)
                else:
                    ok, msg = judge(c, [data_only(decode(o)) for o in per_case[i]])
                passed[c.id], messages[c.id] = ok, msg
        points = score(self.cases, passed)
        for ex in g.per_exercise:
            g.per_exercise[ex][0] = 0
        for c in self.cases:
            g.per_exercise[c.exercise][0] += points[c.id]
            entry = {"exercise": c.exercise, "test": c.name, "hidden": c.hidden,
                     "passed": passed[c.id], "points": points[c.id], "max": c.points}
            g.tests.append(entry)
        g.score = sum(v[0] for v in g.per_exercise.values())

    def _run(self, files: dict[str, bytes], exercises: list[str], t_end: float, g: Grade,
             timeout: float, limit: float) -> tuple[dict, dict]:
        outputs: dict[str, list] = {}
        problems: dict[str, str] = {}
        remaining = list(exercises)
        ran = remaining[0] if remaining else ""
        hello = json.dumps({"files": {k: base64.b64encode(v).decode() for k, v in files.items()}})
        while remaining:
            if time.monotonic() >= t_end:
                for ex in remaining:
                    problems[ex] = f"submission time limit ({limit:g} s) reached"
                break
            tmp = Path(tempfile.mkdtemp(prefix="t", dir=self.work))
            try:
                proc = self.runner.spawn(tmp)
            except OSError as exc:
                shutil.rmtree(tmp, ignore_errors=True)
                msg = f"the sandbox could not start: {exc.strerror}"
                g.errors.append(msg)
                for ex in remaining:
                    problems[ex] = msg
                break
            wio = _WorkerIO(proc)
            try:
                wio.send_line(hello)
                ready_by = min(t_end, time.monotonic() + self.startup_timeout)
                started = self._wait_ready(wio, ready_by)
                if started is not True:
                    if started == "no answer in time" and ready_by == t_end:
                        msg = f"submission time limit ({limit:g} s) reached"   # its own doing
                    else:
                        msg = f"the worker did not start ({started})"
                        g.errors.append(msg)
                    for ex in remaining:
                        problems[ex] = msg
                    break
                for ex in list(remaining):
                    ran = ex
                    kind, value = self._ask(wio, ex, t_end, timeout, limit)
                    remaining.remove(ex)
                    for note in sorted(self._notes_of(wio)):
                        problems.setdefault(ex, f"{ex.split('.')[0]}.py: {note}")
                    self._notes_of(wio).clear()
                    outputs[ex] = value if kind != "killed" else None
                    if kind != "result":
                        problems[ex] = value if kind == "killed" else "malformed answer"
                    if kind == "killed":
                        outputs.pop(ex)
                        break              # the sandbox is killed; a fresh one goes on
            finally:
                wio.kill()
                used = self.runner.release(proc)
                shutil.rmtree(tmp, ignore_errors=True)
            g.add_usage(used)
            for key, what in (("oom_kills", "memory"), ("forks_refused", "process")):
                if used and used.get(key):      # the sandbox's limit, named in its notes
                    g.notes.append(f"{what} limit of the sandbox reached "
                                   f"({used[key]} time(s), while {ran} ran)")
        return outputs, problems

    @staticmethod
    def _notes_of(wio: _WorkerIO) -> set:
        if not hasattr(wio, "notes"):
            wio.notes = set()
        return wio.notes

    def _wait_ready(self, wio: _WorkerIO, deadline: float):
        while True:
            item = wio.get(deadline)
            if item is None:
                return "no answer in time"
            if item is _EOF:
                return wio.exit_text()         # never the student's stderr
            if item is _OVERSIZE or item is _FLOOD:
                return "garbled output"
            try:
                msg = json.loads(item)
            except (ValueError, RecursionError):
                continue
            if isinstance(msg, dict) and msg.get("event") == "ready":
                return True
            if isinstance(msg, dict) and msg.get("event") == "fatal":
                return "the grading copy of the package could not be imported"

    def _exchange(self, wio: _WorkerIO, line: str, case_id: str, n_calls: int, deadline: float,
                  by_submission: bool, timeout: float, limit: float,
                  notes: set | None = None) -> tuple[str, object]:
        """Send one request, read its reply: ``("ok", outputs)``, ``("wrong", None)`` (a reply
        of the wrong length) or ``("killed", why)``."""
        if not wio.send_line(line):
            return "killed", f"worker crashed ({wio.exit_text()})"
        oversize = False
        while True:
            item = wio.get(deadline)
            if item is None:
                if oversize:
                    return "killed", f"answer too large (a line over {LINE_CAP >> 20} MB)"
                if by_submission:
                    return "killed", f"submission time limit ({limit:g} s) reached"
                return "killed", f"timeout after {timeout:g} s"
            if item is _EOF:
                return "killed", f"worker crashed ({wio.exit_text()})"
            if item is _FLOOD:
                return "killed", f"output limit ({TOTAL_CAP >> 20} MB) exceeded"
            if item is _OVERSIZE:
                oversize = True
                continue
            try:
                msg = json.loads(item)
            except (ValueError, RecursionError):
                continue
            if isinstance(msg, dict) and msg.get("event") == "result" and msg.get("case") == case_id:
                outs = msg.get("outputs")
                if not (isinstance(outs, list) and len(outs) == n_calls):
                    return "wrong", None
                failed = msg.get("import_failed")
                if isinstance(failed, str) and failed.isidentifier() and notes is not None:
                    notes.add(f"import failed: {failed[:60]}")
                return "ok", outs

    def _replay(self, wio: _WorkerIO, c: Case, k: int, kw: dict, trace, deadline: float,
                by_submission: bool, timeout: float, limit: float) -> tuple[str, object]:
        """A closed-loop check judged from the grader's own run of the driver (:mod:`.drivers`):
        the worker's trace holds the outputs of its step calls, fed to this driver step after
        step (its inputs are this driver's own, whatever the worker's loop did); the run must
        ask exactly as many steps, and :data:`SPOT_CHECKS` steps picked at random are asked of
        the student's step again through the protocol, with this driver's inputs, their answers
        compared with the trace's. ``("ok", encoded result)``."""
        from .drivers import DRIVERS

        class Mismatch(Exception):
            pass

        class StepRaised(Exception):
            pass

        if not isinstance(trace, list) or not trace:
            return "ok", encode(Raised(("MalformedTrace",), ""))
        import random

        picked = sorted(random.SystemRandom().sample(range(len(trace)),
                                                     min(SPOT_CHECKS, len(trace))))
        wanted, asked = set(picked), {}
        at = [0]

        def step(**args):
            i = at[0]
            at[0] += 1
            if i >= len(trace):
                raise Mismatch()
            if i in wanted:
                asked[i] = {a: encode(v) for a, v in args.items()}
            out = data_only(decode(trace[i]))
            if isinstance(out, Raised):
                raise StepRaised(out)
            return out

        try:
            result = encode(DRIVERS[c.driver](step, **kw))
        except Mismatch:
            return "ok", encode(Raised(("TraceMismatch",), ""))
        except StepRaised as exc:
            result = encode(exc.args[0])
        except Exception as exc:  # the driver refusing a step's answer (its shape, its type)
            result = encode(Raised.from_exception(exc))
        if at[0] != len(trace):          # a trace of more steps than this driver asks
            return "ok", encode(Raised(("TraceMismatch",), ""))
        sid = f"{c.id}#{k}.spot"           # the picked steps, asked in one request
        line = json.dumps({"run": c.exercise, "case": sid, "calls": [asked[i] for i in picked]},
                          allow_nan=True)
        kind, value = self._exchange(wio, line, sid, len(picked), deadline, by_submission,
                                     timeout, limit)
        if kind == "killed":
            return kind, value
        if kind != "ok" or any(_canon(v) != _canon(trace[i]) for v, i in zip(value, picked)):
            return "ok", encode(Raised(("TraceMismatch",), ""))
        return "ok", result

    def _ask(self, wio: _WorkerIO, ex: str, t_end: float, timeout: float,
             limit: float) -> tuple[str, object]:
        """``("result", outputs per case)``, ``("wrong", partial outputs)`` (worker alive,
        an answer malformed) or ``("killed", why)``. The cases are sent one at a time; a
        closed-loop case is judged from the grader's replay of its trace (:meth:`_replay`)."""
        deadline = min(time.monotonic() + timeout, t_end)
        by_submission = deadline == t_end
        per_case = []
        notes: set = set()
        for c in self.by_ex[ex]:
            kind, outs = self._exchange(wio, self.request(c), c.id, len(case_inputs(c)),
                                        deadline, by_submission, timeout, limit, notes)
            if notes:
                self._notes_of(wio).update(notes)
            if kind != "ok":
                return kind, (outs if kind == "killed" else per_case)
            if c.driver:
                replayed = []
                for k, (kw, out) in enumerate(zip(case_inputs(c), outs)):
                    trace = out.get("__trace__") if isinstance(out, dict) else None
                    if trace is None:        # an import error: the encoded exception itself
                        replayed.append(out)
                        continue
                    kind, value = self._replay(wio, c, k, kw, trace, deadline, by_submission,
                                               timeout, limit)
                    if kind != "ok":
                        return kind, value
                    replayed.append(value)
                outs = replayed
            per_case.append(outs)
        return "result", per_case


# ----------------------------------------------------------------------------- API
def grade_submission(submission: Path, cases: Sequence[Case], *, run: GradingRun | None = None,
                     instructor_root: Path = REPO_ROOT, timeout: float | None = None,
                     submission_timeout: float | None = None, sandbox: bool = True,
                     name: str | None = None, cgroup: bool = True) -> Grade:
    """Grade one submission against ``cases`` (a temporary :class:`GradingRun` unless ``run``,
    whose ``cases`` are then used)."""
    if run is not None:
        return run.grade(Path(submission), name, timeout=timeout,
                         submission_timeout=submission_timeout)
    with GradingRun(cases, instructor_root=instructor_root, sandbox=sandbox,
                    timeout=10.0 if timeout is None else timeout,
                    submission_timeout=submission_timeout, cgroup=cgroup) as r:
        return r.grade(Path(submission), name)


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_csv(grades: Sequence[Grade], out: Path) -> None:
    """Write the grades CSV (and ``<out>.json``, the feedback) atomically (temp file + rename)."""
    out = Path(out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["student", "score", "max", "per_exercise", "notes"],
                       lineterminator="\n")
    w.writeheader()
    for g in grades:
        w.writerow({k: csv_cell(v) for k, v in g.row().items()})
    _atomic_write(out, buf.getvalue())
    _atomic_write(out.with_suffix(".json"), json.dumps([g.feedback() for g in grades], indent=1))


def check_writable(out: Path) -> None:
    """GradingError (one line) unless the grades can be written next to ``out``."""
    out = Path(out)
    parent = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise GradingError(f"--out {out} is a folder, not a file")
    if not parent.is_dir():
        raise GradingError(f"--out {out}: the folder {parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{out.name}.", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise GradingError(f"--out {out}: cannot write in {parent} ({exc.strerror})") from None
    for p in (out, out.with_suffix(".json")):
        if p.exists() and not os.access(p, os.W_OK):
            raise GradingError(f"--out {out}: {p} is not writable")


def identities(submissions: Sequence[Path], roster: Sequence[str] | None = None
               ) -> list[tuple[str, str | None]]:
    """``(student, refusal)`` per submission: the student id its name stands for
    (:func:`.intake.student_id`) and ``None``, or a shown name and why it is not graded: a name
    that is not a student id, an id not on the ``roster``, an id two submissions share (neither
    is graded: which one is the student's cannot be told)."""
    ids = [student_id(Path(p).name) for p in submissions]
    count: dict[str, int] = {}
    for sid in ids:
        if sid is not None:
            count[sid] = count.get(sid, 0) + 1
    known = set(roster) if roster is not None else None
    out = []
    for p, sid in zip(submissions, ids):
        if sid is None:
            out.append((f"(refused) {_clean(Path(p).name, 60)}",
                        "the name is not a student id (letters, digits, '.', '_', '-')"))
        elif known is not None and sid not in known:
            out.append((f"(refused) {sid}", f"{sid} is not on the roster"))
        elif count[sid] > 1:
            out.append((sid, f"{count[sid]} submissions name {sid}: none of them is graded"))
        else:
            out.append((sid, None))
    return out


def _job(k, tasks, results, open_run, grade_one) -> None:
    """One grading process of :func:`grade_all`: its own :class:`GradingRun` (sandboxes, cgroups,
    symbolic checker), the submissions it takes from ``tasks`` until ``None``, each grade sent on
    ``results``, this process's own pipe (sent from this thread: no lock or feeder thread that
    another process dying mid-write could leave held, which would block this one). A SIGTERM (the
    parent ending the job early) ends it through its ``with``, so that its run is closed: the
    sandboxes' cgroups and the run's temporary folder removed, as on a normal end."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        with open_run() as run:
            if k == 0 and not run.sandboxed:
                print(NO_SANDBOX_WARNING, file=sys.stderr, flush=True)
            while (i := tasks.get()) is not None:
                results.send((i, grade_one(run, i)))
    except KeyboardInterrupt:   # a Ctrl-C reaches every process of the terminal's group: the parent says it
        pass


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)


#: Seconds a grading process of :func:`_in_processes` is given to close its run (cgroups, the
#: temporary folder) after the job's last grade, before it is terminated.
CLOSE_WAIT_S = 30.0


def _in_processes(jobs, n, open_run, grade_one, full, names):
    """``(index, Grade)`` of ``n`` submissions graded by ``jobs`` forked processes, in the order
    they finish. The grader's own work (judging, the students' problems, the protocol) then runs
    on every core, not in threads of one interpreter. A process that dies leaves the
    submissions whose grades it had not delivered a row each saying so."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("fork")
    tasks = ctx.Queue()
    for i in range(n):
        tasks.put(i)
    for _ in range(jobs):
        tasks.put(None)
    pipes = [ctx.Pipe(duplex=False) for _ in range(jobs)]   # each process's grades on a pipe of its own
    procs = [ctx.Process(target=_job, args=(k, tasks, pipes[k][1], open_run, grade_one))
             for k in range(jobs)]
    for p in procs:
        p.start()
    for _, sender in pipes:
        sender.close()
    readers = [reader for reader, _ in pipes]
    seen: set[int] = set()
    finished = False
    try:
        while len(seen) < n and readers:   # a reader ends when the processes holding its pipe have ended
            for reader in wait(readers, timeout=0.5):
                try:
                    i, g = reader.recv()
                except Exception:          # noqa: BLE001 - ended, or died in the middle of a grade
                    readers.remove(reader)
                    reader.close()
                    continue
                seen.add(i)
                yield i, g
        finished = True
    finally:
        if finished:   # each process closes its run after its last grade: let it
            deadline = time.monotonic() + CLOSE_WAIT_S
            for p in procs:
                p.join(timeout=max(0.0, deadline - time.monotonic()))
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=10)
        for reader in readers:
            reader.close()
    for i in range(n):
        if i not in seen:
            g = Grade(student=names[i], max=full)
            msg = "grading error: its grading process ended before its grade reached the grader"
            g.errors.append(msg)
            g.notes.append(msg)
            yield i, g


def grade_all(submissions: Sequence[Path], out: Path, *, instructor_root: Path = REPO_ROOT,
              hidden: bool = True, timeout: float = 10.0, submission_timeout: float | None = None,
              jobs: int = 1, progress: bool = True, sandbox: bool = True,
              cases: Sequence[Case] | None = None, roster: Path | Sequence[str] | None = None,
              cgroup: bool = True) -> list[Grade]:
    """Grade every submission; the CSV is rewritten after each one (so it survives a stop).

    Each submission is graded as the student id its name stands for (:func:`identities`);
    with a ``roster`` (a CSV file, :func:`.intake.read_roster`, or the ids) only its students
    are, and every student of the roster has a row (``no submission`` where none was given).

    Raises
    ------
    GradingError, SandboxError
        Before anything is graded: an unwritable ``out``, a bad ``timeout`` or ``jobs``, no
        usable sandbox (one line each).
    """
    if not timeout > 0:
        raise GradingError(f"--timeout must be > 0 seconds, got {timeout:g}")
    if submission_timeout is not None and not submission_timeout > 0:
        raise GradingError(f"--submission-timeout must be > 0 seconds, got {submission_timeout:g}")
    if int(jobs) < 1:
        raise GradingError(f"--jobs must be >= 1, got {jobs}")
    check_writable(out)
    if sandbox:
        preflight(cgroup=cgroup)   # before the (slow) loading of the tests: a broken sandbox fails fast
    if roster is not None and not isinstance(roster, (list, tuple)):
        try:
            roster = read_roster(roster)
        except ValueError as exc:
            raise GradingError(str(exc)) from None
    if cases is None:
        cases = load_cases(instructor_root, hidden=hidden)
    who = identities(submissions, roster)
    names = [n for n, _ in who]
    grades: list[Grade | None] = [None] * len(submissions)
    done = [0]
    write_failed: list = []
    full = sum(c.points for c in cases)

    def grade_one(run: GradingRun, i: int) -> Grade:
        try:
            if who[i][1] is not None:
                g = Grade(student=names[i], max=full)
                g.errors.append(f"not graded: {who[i][1]}")
                g.notes.append(f"not graded: {who[i][1]}")
                return g
            return run.grade(Path(submissions[i]), names[i])
        except Exception as exc:  # never stop the batch: this submission gets a row
            g = Grade(student=names[i], max=full)
            msg = f"grading error: {type(exc).__name__}: {_clean(exc)}"
            g.errors.append(msg)
            g.notes.append(msg)
            return g

    def record(i: int, g: Grade) -> None:
        grades[i] = g
        done[0] += 1
        try:
            write_csv([x for x in grades if x is not None], out)
        except OSError as exc:
            if not write_failed:
                print(f"error: cannot write {out} ({exc.strerror}); grading goes on",
                      file=sys.stderr, flush=True)
            write_failed.append(exc)
        for e in g.errors:
            print(f"error: {g.student}: {e}", file=sys.stderr, flush=True)
        if progress:
            print(f"[{done[0]}/{len(submissions)}] {g.student}: {g.score}/{g.max}",
                  file=sys.stderr, flush=True)

    def open_run() -> GradingRun:
        return GradingRun(cases, instructor_root=instructor_root, sandbox=sandbox, timeout=timeout,
                          submission_timeout=submission_timeout, cgroup=cgroup)

    jobs = min(int(jobs), max(1, len(submissions)))
    if jobs == 1:
        with open_run() as run:
            if not run.sandboxed:
                print(NO_SANDBOX_WARNING, file=sys.stderr, flush=True)
            for i in range(len(submissions)):
                record(i, grade_one(run, i))
    else:
        for i, g in _in_processes(jobs, len(submissions), open_run, grade_one, full, names):
            record(i, g)
    final = [g for g in grades if g is not None]
    if roster is not None:
        handed = {n for n, why in who if why is None}
        for sid in roster:
            if sid not in handed and not any(g.student == sid for g in final):
                final.append(Grade(student=sid, max=sum(c.points for c in cases),
                                   notes=["no submission"]))
    try:
        write_csv(final, out)
    except OSError as exc:
        raise GradingError(f"cannot write the grades to {out} ({exc.strerror})") from None
    return final
