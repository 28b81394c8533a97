"""The instructor's grader: every submission in its own sandboxed process, verdicts here.

For each submission (a folder holding ``exNN_*.py`` files, directly or under
``admit_course/exercises/``, or a ``.zip`` of them):

1. a private copy of the instructor's ``admit_course`` package is made in a temporary folder,
   its exercise modules replaced by the release stubs, then the submission's exercise files
   copied over them (a file the student did not hand in stays a stub: no free points);
2. a worker process (``_worker.py``, started with ``python -E -s -B``, its own session, a
   minimal environment) imports the student's functions and calls them on the test inputs
   (public and hidden), writing the outputs as JSON lines;
3. the grader reads those outputs with a per-exercise timeout (a hanging exercise is killed,
   recorded, and the worker restarted for the remaining exercises) and compares them with its
   own code in its own process.

One CSV row per submission, rewritten atomically after each submission:
``student, score, max, per_exercise, notes`` where ``per_exercise`` reads
``ex01_angles.vector_angle=6/8; …``. A JSON file beside it (``grades.json``) keeps each
test's verdict and message.
"""
from __future__ import annotations

import csv
import io
import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .cases import REPO_ROOT, Case, case_inputs, judge, load_cases
from .codec import decode, encode
from .registry import EXERCISES
from .release import stub_source

__all__ = ["Grade", "grade_submission", "grade_all", "write_csv", "find_exercise_files"]

EX_FILE = re.compile(r"^ex\d\d_\w+\.py$")


@dataclass
class Grade:
    student: str
    score: int = 0
    max: int = 0
    per_exercise: dict[str, list[int]] = field(default_factory=dict)  # id -> [score, max]
    tests: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def row(self) -> dict:
        per = "; ".join(f"{k}={v[0]}/{v[1]}" for k, v in self.per_exercise.items())
        return {"student": self.student, "score": self.score, "max": self.max,
                "per_exercise": per, "notes": " | ".join(self.notes)}


def unpack_zip(archive: Path, dest: Path) -> Path:
    """Extract only the exercise modules (``exNN_*.py``, flattened) of a ``.zip`` submission.

    Member paths are never used as paths (no traversal); a member larger than 1 MB is skipped.
    """
    import zipfile

    dest.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():
            name = Path(info.filename.replace("\\", "/")).name
            if EX_FILE.match(name) and not info.is_dir() and info.file_size <= 1_000_000:
                (dest / name).write_bytes(zf.read(info))
    return dest


def find_exercise_files(submission: Path) -> dict[str, Path]:
    """``{file name: path}`` of the exercise modules in a submission folder."""
    submission = Path(submission)
    if not submission.is_dir():
        raise FileNotFoundError(f"submission is not a folder: {submission}")
    for d in (submission / "admit_course" / "exercises", submission):
        found = {p.name: p for p in sorted(d.glob("ex*.py")) if EX_FILE.match(p.name)}
        if found:
            return found
    return {}


def _prepare(instructor_root: Path, submission: Path, work: Path, notes: list[str]) -> None:
    src = instructor_root / "admit_course"
    shutil.copytree(src, work / "admit_course",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    exdir = work / "admit_course" / "exercises"
    for p in exdir.glob("ex*.py"):
        p.write_text(stub_source(p.read_text()))
    files = find_exercise_files(submission)
    expected = sorted({e.module + ".py" for e in EXERCISES.values()})
    for name in expected:
        if name in files:
            shutil.copyfile(files[name], exdir / name)
        else:
            notes.append(f"missing {name}")
    shutil.copyfile(Path(__file__).with_name("_worker.py"), work / "_admit_worker.py")


def _env(work: Path) -> dict:
    keep = {k: os.environ[k] for k in ("PATH", "LANG", "LC_ALL", "SYSTEMROOT") if k in os.environ}
    keep.update(HOME=str(work), PYTHONHASHSEED="0", OMP_NUM_THREADS="1",
                OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg",
                PYTHONDONTWRITEBYTECODE="1")
    return keep


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # its own session: the worker and its children
        except (ProcessLookupError, PermissionError):
            proc.kill()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pass


def _run_worker(work: Path, tasks_path: Path, exercises: list[str], timeout: float,
                startup_timeout: float) -> tuple[dict, dict]:
    """Run the worker over ``exercises``; ``(outputs by exercise, problems by exercise)``."""
    outputs: dict[str, list] = {}
    problems: dict[str, str] = {}
    remaining = list(exercises)
    while remaining:
        stderr_path = work / "worker_stderr.txt"
        with open(stderr_path, "wb") as err:
            proc = subprocess.Popen(
                [sys.executable, "-E", "-s", "-B", str(work / "_admit_worker.py"),
                 str(tasks_path), *remaining],
                cwd=work, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=err,
                env=_env(work), start_new_session=True,
            )
        lines: queue.Queue = queue.Queue()

        def reader(stream=proc.stdout):
            for raw in stream:
                lines.put(raw)
            lines.put(None)

        threading.Thread(target=reader, daemon=True).start()
        current = None
        stuck = None  # the exercise that hung or crashed this worker
        deadline = time.monotonic() + startup_timeout
        try:
            while True:
                try:
                    raw = lines.get(timeout=max(0.0, deadline - time.monotonic()))
                except queue.Empty:
                    stuck = current or remaining[0]
                    problems[stuck] = (f"timeout after {timeout:g} s" if current
                                       else f"worker did not start within {startup_timeout:g} s")
                    break
                if raw is None:  # the worker died
                    stuck = current or remaining[0]
                    code = proc.wait()
                    tail = stderr_path.read_text(errors="replace").strip().splitlines()[-1:]
                    problems[stuck] = (f"worker crashed (exit {code})"
                                       + (f": {tail[0][:200]}" if tail else ""))
                    break
                try:
                    msg = json.loads(raw)
                except ValueError:
                    continue
                ev = msg.get("event") if isinstance(msg, dict) else None
                if ev == "start" and msg.get("exercise") in remaining:
                    current = msg["exercise"]
                    deadline = time.monotonic() + timeout
                elif ev == "result" and current is not None and msg.get("exercise") == current:
                    outputs[current] = msg.get("outputs", [])
                    if msg.get("note"):
                        problems[current] = str(msg["note"])
                    remaining.remove(current)
                    current = None
                    deadline = time.monotonic() + timeout
                elif ev == "fatal":
                    raise RuntimeError(f"grader worker: {msg.get('msg')}")
                elif ev == "done":
                    break
        finally:
            _kill(proc)
        if stuck is not None:
            remaining.remove(stuck)
        elif remaining:  # finished without answering for these
            for ex in remaining:
                problems[ex] = "no result from the worker"
            remaining.clear()
    return outputs, problems


def grade_submission(submission: Path, cases: Sequence[Case], *,
                     instructor_root: Path = REPO_ROOT, timeout: float = 10.0,
                     startup_timeout: float = 60.0, name: str | None = None) -> Grade:
    """Grade one submission folder against ``cases`` (see the module docstring)."""
    submission = Path(submission)
    g = Grade(student=name or (submission.stem if submission.suffix == ".zip" else submission.name))
    by_ex: dict[str, list[Case]] = {}
    for c in cases:
        by_ex.setdefault(c.exercise, []).append(c)
    for ex, cs in by_ex.items():
        g.per_exercise[ex] = [0, sum(c.points for c in cs)]
    g.max = sum(v[1] for v in g.per_exercise.values())
    work = Path(tempfile.mkdtemp(prefix="admit_grade_"))
    try:
        if submission.is_file() and submission.suffix == ".zip":
            submission = unpack_zip(submission, work / "_submission")
        _prepare(instructor_root, submission, work, g.notes)
        tasks = {ex: [[{k: encode(v) for k, v in kw.items()} for kw in case_inputs(c)]
                      for c in cs] for ex, cs in by_ex.items()}
        tasks_path = work / "tasks.json"
        tasks_path.write_text(json.dumps(tasks, allow_nan=True))
        outputs, problems = _run_worker(work, tasks_path, list(by_ex), timeout, startup_timeout)
        for ex, cs in by_ex.items():
            if ex in problems:
                g.notes.append(f"{ex}: {problems[ex]}")
            per_case = outputs.get(ex)
            for i, c in enumerate(cs):
                if per_case is None or i >= len(per_case):
                    passed, msg = False, problems.get(ex, "no output")
                else:
                    passed, msg = judge(c, [decode(o) for o in per_case[i]])
                pts = c.points if passed else 0
                g.per_exercise[ex][0] += pts
                g.tests.append({"exercise": ex, "test": c.name, "hidden": c.hidden,
                                "points": pts, "max": c.points, "message": msg})
        g.score = sum(v[0] for v in g.per_exercise.values())
    except Exception as exc:  # never stop the batch: this submission gets a row with a note
        g.notes.append(f"grading error: {type(exc).__name__}: {exc}")
        g.score = 0
        for v in g.per_exercise.values():
            v[0] = 0
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return g


def write_csv(grades: Sequence[Grade], out: Path) -> None:
    """Write the grades CSV (and ``<out>.json``) atomically (temp file + rename)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["student", "score", "max", "per_exercise", "notes"],
                       lineterminator="\n")
    w.writeheader()
    for g in grades:
        w.writerow(g.row())
    for path, text in ((out, buf.getvalue()),
                       (out.with_suffix(".json"),
                        json.dumps([g.__dict__ for g in grades], indent=1))):
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)


def _unique_names(paths: Sequence[Path]) -> list[str]:
    seen: dict[str, int] = {}
    names = []
    for p in paths:
        base = Path(p).resolve().stem if Path(p).suffix == ".zip" else Path(p).resolve().name
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}#{seen[base]}")
    return names


def grade_all(submissions: Sequence[Path], out: Path, *, instructor_root: Path = REPO_ROOT,
              hidden: bool = True, timeout: float = 10.0, jobs: int = 1,
              progress: bool = True) -> list[Grade]:
    """Grade every submission; the CSV is rewritten after each one (so it survives a stop)."""
    cases = load_cases(instructor_root, hidden=hidden)
    names = _unique_names(submissions)
    grades: list[Grade | None] = [None] * len(submissions)
    lock = threading.Lock()
    done = [0]

    def one(i: int) -> None:
        g = grade_submission(Path(submissions[i]), cases, instructor_root=instructor_root,
                             timeout=timeout, name=names[i])
        with lock:
            grades[i] = g
            done[0] += 1
            write_csv([x for x in grades if x is not None], out)
            if progress:
                print(f"[{done[0]}/{len(submissions)}] {g.student}: {g.score}/{g.max}"
                      + (f"  ({'; '.join(g.notes)[:120]})" if g.notes else ""),
                      file=sys.stderr, flush=True)

    with ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:
        list(pool.map(one, range(len(submissions))))
    final = [g for g in grades if g is not None]
    write_csv(final, out)
    return final
