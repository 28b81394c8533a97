"""Tests of the grader: generated sample submissions, the sandbox, attacks, CSV, the CLI.

Every sample submission is written here, at test time, from the instructor's exercise modules
(the reference solutions) or by the test itself (the attacks); none is stored. Each attack
family has a test that shows it closed:

==============================================  ============================================
attack (changes only the submission folder)     closed by
==============================================  ============================================
read the instructor's files (cwd, editable      ``test_reading_instructor_files_earns_nothing``
install, sys.executable, /proc, absolute path)  ``test_sandbox_sees_only_its_own_files``
... through symbolic links in the submission    ``test_symlinks_and_devices_are_refused``
read a classmate's files                        ``test_classmates_files_are_invisible``
a background process that outlives the worker,  ``test_background_process_dies_with_its_sandbox``
rewriting grades or killing workers
edit the instructor's tree                      ``test_instructor_tree_is_read_only_and_invisible``
kill the grader                                 ``test_killing_the_grader_kills_only_the_worker``
re-send the start message to reset the clock    ``test_resending_messages_does_not_reset_the_deadline``
a 120 MB protocol line, 100 MB of stderr        ``test_huge_protocol_line_and_stderr_are_bounded``
a symbolic link to /dev/zero, a FIFO, a device  ``test_symlinks_and_devices_are_refused``
fork bomb                                       ``test_fork_bomb_is_contained``
huge strings (to leak hidden inputs/sources)    ``test_huge_strings_leak_nothing``
NaN answers                                     ``test_nan_trivial_and_raising_answers_earn_nothing``
raise ValueError everywhere                     (same)
trivial answers (zeros, the first input)        (same)
delegate to the package's implementation        ``test_delegating_to_the_package_earns_nothing``
monkeypatch numpy / math / pytest               ``test_monkeypatching_changes_no_verdict``
infinite loops                                  ``test_infinite_loops_are_killed_at_the_deadline``
the submission a link (to the solutions, to a   ``test_a_submission_that_is_a_link_is_refused``
classmate's zip), a hard link
a zip of many entries                           ``test_a_zip_of_many_entries_is_refused_from_its_end_record``
an archive that costs the grader memory/CPU     ``test_archives_are_opened_in_a_limited_process``
look-alike names, ids off the roster            ``test_roster_names_who_is_graded``
a newline in a name (forged log line), ``=``    ``test_names_and_messages_are_sanitised``
in a name or message (spreadsheet formula)
read the hidden inputs in the sandbox           ``test_hidden_inputs_are_never_in_the_sandbox``
text in replies, exceptions, import errors      ``test_replies_and_feedback_carry_no_student_text``
guess the grader's working files                ``test_grader_working_files_are_private_and_unpredictable``
nested user namespace, mount, ptrace, netlink,  ``test_kernel_surface_is_cut``
filling /dev or /dev/shm
many processes each under the per-process cap   ``test_cgroup_per_sandbox_limits_and_refusal``,
                                                ``test_cgroup_v1_groups_per_hierarchy_limits_and_refusal``,
                                                ``test_each_sandbox_starts_inside_its_cgroup``,
                                                ``test_memory_beyond_the_sandbox_limit_fails_that_submission_only``
a fork bomb against the sandbox's pids.max      ``test_fork_bomb_stops_at_the_sandbox_pids_max``
a busy loop beyond the sandbox's CPU share      ``test_cpu_burner_gets_at_most_its_cpu_share``
nested powers in a symbolic answer; a timeout   ``test_symbolic_checks_are_bounded_and_charged_to_the_submission``
cached for the next student
patch the closed-loop driver                    ``test_closed_loop_runs_in_the_grader``
delegate to any package function                ``test_no_package_function_answers_an_exercise_unstubbed``
hand in a classmate's answers (their problems)  ``test_each_submission_is_graded_under_its_own_students_problems``
==============================================  ============================================

The sandbox tests skip only where bubblewrap is not installed; the others then grade without
a sandbox.
"""
import ast
import csv
import json
import math
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from admit_course.grading.cases import Case, close, judge, load_cases, raises, run_inprocess, score
from admit_course.grading.codec import Opaque, Raised, SympyTree, decode, encode, roundtrip
from admit_course.grading.grader import Grade, GradingRun, grade_all, identities, write_csv
from admit_course.grading.intake import (IntakeError, RosterError, csv_cell, read_roster,
                                         read_submission, safe_text)
from admit_course.grading.registry import (ALL_EXERCISES, EXERCISES, MODULES, PACKAGE_REFERENCES, RELEASE_STUBS,
                                           points_table)
from admit_course.grading.release import stub_source
from admit_course.grading.sandbox import (Bwrap, CgroupError, Cgroups, Limits, bwrap_path,
                                          cgroups_delegated)

ROOT = Path(__file__).resolve().parents[1]
EXDIR = ROOT / "admit_course" / "exercises"
HAVE_BWRAP = bwrap_path() is not None
needs_bwrap = pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap (bwrap) is not installed")
#: each sandbox in its own cgroup where cgroups (v2 delegated, or the v1 hierarchies) can be
#: made; per-process limits elsewhere
CGROUP = HAVE_BWRAP and cgroups_delegated()
NO_CGROUP = [] if CGROUP else ["--no-cgroup"]
#: full marks and the public part of them, from the graded exercises' cases (registry.EXERCISES)
_TABLE = points_table(load_cases(hidden=True))
FULL = sum(v["public"] + v["hidden"] for v in _TABLE.values())
PUBLIC = sum(v["public"] for v in _TABLE.values())
#: full marks of each graded exercise
POINTS = {ex: v["public"] + v["hidden"] for ex, v in _TABLE.items()}
#: three graded exercises, in three modules, that the attacks below edit or break: A has a
#: wrong-answer variant, B is the attacked module, C the honest one beside it; CRASH_SPARED is
#: one more, whose module the crashing sample leaves alone
SMALL_A, SMALL_B, SMALL_C = "ex05_centres.fewest_centres", "ex06_funnel.funnel_rate", "ex08_push.steady_error"
CRASH_SPARED = "ex04_push.peak_bend"
#: a graded exercise module's file name (intake takes only those)
GRADED = MODULES[0] + ".py"
#: a warm-up's module (intake takes it too; the grader sends only the graded modules)
WARMUP = next(e.module for e in ALL_EXERCISES.values() if e.module not in MODULES) + ".py"


# ----------------------------------------------------------------------------- submissions
def solutions() -> dict[str, str]:
    """The instructor's exercise modules: file name -> source (the reference solutions)."""
    return {p.name: p.read_text() for p in sorted(EXDIR.glob("ex*.py"))}


def replace_function(text: str, name: str, source: str) -> str:
    """``text`` with the top-level ``def name`` replaced by ``source``."""
    tree = ast.parse(text)
    k = next(i for i, n in enumerate(tree.body) if isinstance(n, ast.FunctionDef) and n.name == name)
    node = tree.body[k]
    lines = text.splitlines(keepends=True)
    start = node.lineno - 1 - len(node.decorator_list)
    # up to the next top-level statement: the function's trailing comments (a solution marker) go too
    nxt = tree.body[k + 1] if k + 1 < len(tree.body) else None
    end = (min([nxt.lineno] + [d.lineno for d in getattr(nxt, "decorator_list", [])]) - 1) if nxt else len(lines)
    return "".join(lines[:start]) + textwrap.dedent(source).strip() + "\n\n\n" + "".join(lines[end:])


def prepend(text: str, code: str) -> str:
    """``code`` inserted at the top of a module, after its docstring and ``__future__`` imports."""
    tree = ast.parse(text)
    after = 0
    for node in tree.body:
        if (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and node is tree.body[0]) \
                or (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            after = node.end_lineno
    lines = text.splitlines(keepends=True)
    return "".join(lines[:after]) + textwrap.dedent(code).strip() + "\n" + "".join(lines[after:])


def write(dest: Path, files: dict[str, str]) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (dest / name).write_text(text)
    return dest


def with_functions(files: dict[str, str], **funcs: str) -> dict[str, str]:
    """``files`` with ``module__function=source`` replaced (``ex01_angles__vector_angle``)."""
    files = dict(files)
    for key, src in funcs.items():
        mod, fn = key.split("__")
        files[mod + ".py"] = replace_function(files[mod + ".py"], fn, src)
    return files


def wrapped(files: dict[str, str], body: str, prelude: str = "") -> dict[str, str]:
    """Every exercise function ``f`` replaced by ``def f(*args, **kwargs): <body>`` (``_orig`` is
    the reference ``f``)."""
    out = {}
    for name, text in files.items():
        funcs = [e.function for e in EXERCISES.values() if e.module + ".py" == name]
        extra = [textwrap.dedent(prelude)]
        for fn in funcs:
            extra.append(f"_orig_{fn} = {fn}\n\ndef {fn}(*args, **kwargs):\n    _orig = _orig_{fn}\n"
                         + textwrap.indent(textwrap.dedent(body).strip(), "    ") + "\n")
        out[name] = text + "\n\n" + "\n".join(extra)
    return out


EQUIVALENT = dict(
    ex01_angles__vector_angle='''
        def vector_angle(v1, v2):
            a, b = np.asarray(v1, float), np.asarray(v2, float)
            if a.shape != (3,) or b.shape != (3,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                raise ValueError("bad vector")
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            if na == 0 or nb == 0:
                raise ValueError("zero vector")
            return float(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0)))
    ''',
    ex01_angles__plane_angle='''
        def plane_angle(axis, a, b):
            vs = [np.asarray(v, float) for v in (axis, a, b)]
            if any(v.shape != (3,) or not np.all(np.isfinite(v)) for v in vs):
                raise ValueError("bad input")
            ax, a, b = vs
            if np.linalg.norm(ax) == 0:
                raise ValueError("zero axis")
            u = ax / np.linalg.norm(ax)
            ap, bp = a - (a @ u) * u, b - (b @ u) * u
            for v, vp in ((a, ap), (b, bp)):
                if np.linalg.norm(vp) < 1e-9 * np.linalg.norm(v):
                    raise ValueError("parallel")
            return float(np.arctan2(u @ np.cross(ap, bp), ap @ bp) % (2 * np.pi))   # in [0, 2 pi)
    ''',
    ex01_angles__wrist_coefficients='''
        def wrist_coefficients(BI, BK, AB):
            vs = [np.asarray(v, float) for v in (BI, BK, AB)]
            if any(v.shape != (3,) or not np.all(np.isfinite(v)) for v in vs):
                raise ValueError("bad input")
            bi, bk, ab = vs
            a, b = bi @ ab, bk @ ab
            x = b * bi - a * bk
            if np.linalg.norm(x) <= 1e-9 * np.linalg.norm(bi) * np.linalg.norm(bk) * np.linalg.norm(ab):
                raise ValueError("degenerate")
            n = np.linalg.norm(x)
            return (-b / n, a / n)                       # the other root
    ''',
    ex03_observer__riccati_gain='''
        def riccati_gain(a_tau, q_tau, r):
            import scipy.linalg
            a, q, rr = float(a_tau), float(q_tau), float(r)
            if not (np.isfinite(a) and a <= 0 and np.isfinite(q) and q > 0 and np.isfinite(rr) and rr > 0):
                raise ValueError("bad parameters")
            A, C = np.array([[0.0, -1.0], [0.0, a]]), np.array([[1.0, 0.0]])
            P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, q]), np.array([[rr]]))
            return (P @ C.T / rr).ravel(), P
    ''',
    ex03_riccati_symbolic__closed_form_gain='''
        def closed_form_gain(lever_cm, direction):
            b = sp.Integer(direction) * sp.Rational(lever_cm, 100)
            # (L1**2/2 - a L1)**2 = b**2 q / r; P > 0 takes the root above a, over one denominator
            L1 = (a * sp.sqrt(r) + sp.sqrt(a**2 * r + 2 * abs(b) * sp.sqrt(q * r))) / sp.sqrt(r)
            return L1, sp.expand(L1**2) / (2 * b)
    ''',
)


@pytest.fixture(scope="module")
def cases():
    return load_cases(hidden=True)


@pytest.fixture(scope="module")
def run(cases):
    """One grading run for the module (sandboxed where bubblewrap exists); 20 s an exercise, so
    an honest answer is not timed out on a loaded machine."""
    with GradingRun(cases, sandbox=HAVE_BWRAP, timeout=20.0, cgroup=CGROUP) as r:
        yield r


@pytest.fixture(scope="module")
def small_cases(cases):
    keep = ("ex05_centres.fewest_centres", "ex06_funnel.funnel_rate", "ex08_push.steady_error")
    return [c for c in cases if c.exercise in keep]


@pytest.fixture(scope="module")
def small_run(small_cases):
    """Three exercises only: for the attacks that need one exercise and the timeouts."""
    with GradingRun(small_cases, sandbox=HAVE_BWRAP, timeout=5.0, cgroup=CGROUP) as r:
        yield r


def small_max(small_cases, exercise=None):
    return sum(c.points for c in small_cases if exercise is None or c.exercise == exercise)


def failing(g, n=3):
    return [(t["exercise"], t["test"], t.get("message")) for t in g.tests if t["points"] < t["max"]][:n]


# ----------------------------------------------------------------------------- the tables
def test_point_table_covers_every_exercise(cases):
    table = points_table(cases)
    assert set(table) == set(EXERCISES)
    assert all(v["public"] > 0 and v["hidden"] > 0 for v in table.values())
    assert sum(v["public"] + v["hidden"] for v in table.values()) == FULL
    assert FULL == sum(c.points for c in cases) and PUBLIC < FULL
    assert {e.home for e in EXERCISES.values()} == {f"{k:02d}" for k in range(1, 11)}
    # the attacks' exercises are graded, in four modules, and the warm-ups earn nothing
    small = (SMALL_A, SMALL_B, SMALL_C, CRASH_SPARED)
    assert all(e in EXERCISES for e in small) and len({e.split(".")[0] for e in small}) == 4
    assert not any(c.exercise not in EXERCISES for c in cases)


def test_every_gated_case_has_correctness_cases_beside_it(cases):
    """A property or bad-input test earns points only with its function's correctness tests."""
    for ex in EXERCISES:
        for hidden in (False, True):
            mine = [c for c in cases if c.exercise == ex and c.hidden == hidden]
            if any(c.gated for c in mine):
                assert any(c.kind == "correct" for c in mine), (ex, hidden)
    c = [x for x in cases if x.exercise == "ex06_funnel.funnel_rate"]
    bad = next(x for x in c if x.kind == "bad_input")
    passed = {x.id: x is bad for x in c}
    assert score(c, passed)[bad.id] == 0
    assert score(c, {x.id: True for x in c})[bad.id] == bad.points


def test_reference_solutions_pass_every_case_in_process(cases):
    for c in cases:
        assert run_inprocess(c) == (True, "ok"), c.id


def _package_functions():
    """Every public and private function and method defined in the package, outside the
    exercises and the grader (what a submission could import and call)."""
    import importlib
    import inspect
    import pkgutil

    import admit_course

    found = {}
    for info in pkgutil.walk_packages(admit_course.__path__, "admit_course."):
        name = info.name
        if name.startswith(("admit_course.exercises", "admit_course.grading")) or "__main__" in name:
            continue
        try:
            mod = importlib.import_module(name)
        except Exception:
            continue
        for qual, obj in vars(mod).items():
            objs = [(qual, obj)]
            if inspect.isclass(obj) and obj.__module__ == name:
                objs += [(f"{qual}.{k}", v.__func__ if isinstance(v, (staticmethod, classmethod)) else v)
                         for k, v in vars(obj).items()]
            for q, f in objs:
                if inspect.isfunction(f) and f.__module__ == name:
                    found[f"{name}:{q}"] = f
    return found


def test_no_package_function_answers_an_exercise_unstubbed(cases):
    """Every package function is run on each exercise's public inputs (those its signature
    accepts): one that passes the exercise's correctness tests must be among the exercise's
    stubbed references, or a submission could delegate to it."""
    import inspect

    funcs = _package_functions()
    assert len(funcs) > 100
    public = {}
    for c in cases:
        if not c.hidden and c.kind == "correct" and not c.driver:
            public.setdefault(c.exercise, []).append(c)
    unstubbed = {}

    def alarm(*_):
        raise TimeoutError

    old = signal.signal(signal.SIGALRM, alarm)
    try:
        for ex, cs in public.items():
            kw0 = case_inputs_of(cs[0])
            order = list(inspect.signature(exercise_function(ex)).parameters)
            for ref, fn in funcs.items():
                try:
                    inspect.signature(fn).bind(**kw0)
                    call = fn                               # by the exercise's argument names
                except (TypeError, ValueError):
                    try:
                        inspect.signature(fn).bind(*[kw0[k] for k in order if k in kw0])
                    except (TypeError, ValueError, KeyError):
                        continue

                    def call(*args, _fn=fn, **kw):          # by the exercise's argument order
                        return _fn(*args, *[kw[k] for k in order if k in kw])
                ok = True
                for c in cs:
                    signal.alarm(5)
                    try:
                        passed, _ = run_inprocess(c, fn=call)
                    except BaseException:
                        passed = False
                    finally:
                        signal.alarm(0)
                    if not passed:
                        ok = False
                        break
                if ok and ref not in PACKAGE_REFERENCES.get(ex, ()):
                    unstubbed.setdefault(ex, []).append(ref)
    finally:
        signal.signal(signal.SIGALRM, old)
    assert unstubbed == {}, unstubbed


def exercise_function(ex):
    from admit_course.grading.cases import exercise_function as f

    return f(ex)


def case_inputs_of(case):
    from admit_course.grading.cases import case_inputs

    return case_inputs(case)[0]


def test_every_reference_of_the_package_exists_and_release_stubs_are_references():
    from admit_course.grading.guard import resolve

    refs = {r for rs in PACKAGE_REFERENCES.values() for r in rs}
    assert set(PACKAGE_REFERENCES) == set(EXERCISES)
    assert set(RELEASE_STUBS) <= refs
    for ref in refs:
        assert callable(resolve(ref)), ref


# ----------------------------------------------------------------------------- samples
@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    base = tmp_path_factory.mktemp("samples")
    sol = solutions()
    # a wrong answer that still refuses bad input as it should: one centre too many
    off_by_one = (sol["ex05_centres.py"].replace("def fewest_centres(", "def _right_fewest_centres(")
                  + "\n\ndef fewest_centres(frequency, curvature, tolerance):\n"
                  "    return _right_fewest_centres(frequency, curvature, tolerance) + 1\n")
    crash = dict(sol)
    crash["ex06_funnel.py"] = prepend(sol["ex06_funnel.py"], "import os\nos._exit(3)\n")
    return {
        "all_correct": write(base / "all_correct", sol),
        "equivalent": write(base / "equivalent", with_functions(sol, **EQUIVALENT)),
        "one_wrong": write(base / "one_wrong", dict(sol, **{"ex05_centres.py": off_by_one})),
        "untouched_release": write(base / "untouched_release",
                                   {k: stub_source(v) for k, v in sol.items()}),
        "crashing": write(base / "crashing", crash),
    }


#: expected score of each generated sample (module docstring of each in `samples`)
EXPECTED = {"all_correct": FULL, "equivalent": FULL, "one_wrong": FULL - POINTS[SMALL_A],
            "untouched_release": 0, "crashing": FULL - POINTS[SMALL_B]}


@pytest.fixture(scope="module")
def graded(run, samples):
    return {name: run.grade(path) for name, path in samples.items()}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_sample_submission_scores(graded, name):
    g = graded[name]
    assert g.max == FULL
    assert g.score == EXPECTED[name], (g.score, g.notes, failing(g))


def test_one_wrong_loses_its_bad_input_points_too(graded):
    g = graded["one_wrong"]
    va = [t for t in g.tests if t["exercise"] == "ex05_centres.fewest_centres"]
    assert g.per_exercise["ex05_centres.fewest_centres"] == [0, POINTS[SMALL_A]]
    assert any(t["passed"] and t["points"] == 0 for t in va)    # raises as it should, earns nothing


def test_crashing_module_keeps_the_other_exercises(graded):
    g = graded["crashing"]
    assert g.per_exercise["ex06_funnel.funnel_rate"][0] == 0
    assert any("worker crashed (exit 3)" in n for n in g.notes)
    assert g.per_exercise[CRASH_SPARED] == [POINTS[CRASH_SPARED]] * 2


def test_missing_file_is_graded_as_a_stub_not_the_solution(run, tmp_path):
    sub = write(tmp_path / "partial", {"ex06_funnel.py": solutions()["ex06_funnel.py"]})
    g = run.grade(sub)
    assert g.score == g.per_exercise["ex06_funnel.funnel_rate"][0] == POINTS[SMALL_B]
    assert any("missing ex05_centres.py" in n for n in g.notes)


def test_release_tree_is_a_submission_worth_zero(run, tmp_path):
    from admit_course.grading.release import build_release

    dest = build_release(tmp_path / "release")
    intake = read_submission(dest)
    assert set(intake.files) == {e.module + ".py" for e in ALL_EXERCISES.values()}
    assert run.grade(dest).score == 0


# ----------------------------------------------------------------------------- per student
def copied_answers(cases, sid: str) -> dict[str, str]:
    """A submission that copies student ``sid``'s answers: each graded function looks its
    inputs up in a table of ``sid``'s problems and returns the reference solution's answer
    there (raising where that raised), and the first of them for inputs not in its table, as
    a classmate who copied ``sid``'s numbers would. A closed-loop exercise (a step function
    inside a driver) is left a stub."""
    import hashlib

    from admit_course.grading.cases import call_all, case_inputs
    from admit_course.grading.guard import delegation_guard
    from admit_course.grading.students import as_student

    def key(kw):
        text = json.dumps({k: encode(v) for k, v in kw.items()}, sort_keys=True, allow_nan=True)
        return hashlib.sha256(text.encode()).hexdigest()

    tables: dict[str, dict[str, object]] = {}
    with as_student(sid):
        for c in cases:
            if c.driver:
                continue
            fn = exercise_function(c.exercise)
            with delegation_guard(c.exercise):
                outs = call_all(fn, case_inputs(c))
            table = tables.setdefault(c.exercise, {})
            for kw, out in zip(case_inputs(c), outs):
                table.setdefault(key(kw), out)
    sol = solutions()
    files = {}
    for e in EXERCISES.values():
        if e.module + ".py" in files:
            continue
        text = sol[e.module + ".py"] if e.module + ".py" in sol else ""
        mine = [x for x in EXERCISES.values() if x.module == e.module]
        text = stub_source(text)
        extra = ["import hashlib as _hashlib, json as _json",
                 "from admit_course.grading.codec import Raised as _Raised, decode as _decode, "
                 "encode as _encode",
                 "def _key(kw):",
                 "    text = _json.dumps({k: _encode(v) for k, v in kw.items()}, sort_keys=True, "
                 "allow_nan=True)",
                 "    return _hashlib.sha256(text.encode()).hexdigest()",
                 "def _answer(table, kw):",
                 "    out = _decode(table.get(_key(kw), next(iter(table.values()))))",
                 "    if isinstance(out, _Raised):",
                 "        raise ValueError(out.msg)",
                 "    return out"]
        for x in mine:
            if x.id not in tables:
                continue
            extra.append(f"_TABLE_{x.function} = _json.loads({json.dumps(tables[x.id], allow_nan=True)!r})")
            extra.append(f"def {x.function}(**kwargs):\n    return _answer(_TABLE_{x.function}, kwargs)")
        files[e.module + ".py"] = text + "\n\n" + "\n".join(extra) + "\n"
    return files


def test_each_submission_is_graded_under_its_own_students_problems(run, cases, tmp_path):
    """Two students' honest answers each score full marks under their own ids; the answers
    copied from alice score full marks for alice on every exercise but a graded closed loop (it
    leaves those stubs), and less than half of the full marks for bob: the grader draws each
    submission's problems from the id it is handed in under."""
    sol = solutions()
    for sid in ("alice", "bob"):
        g = run.grade(write(tmp_path / "honest" / sid, sol))
        assert g.student == sid and g.score == FULL, (sid, g.score, failing(g))
    copy = copied_answers(cases, "alice")
    looped = {c.exercise for c in cases if c.driver}          # graded closed loops, left stubs
    assert sum(POINTS[ex] for ex in looped) < FULL / 4
    mine = run.grade(write(tmp_path / "copy" / "alice", copy))
    assert all(mine.per_exercise[ex] == [POINTS[ex]] * 2 for ex in EXERCISES if ex not in looped), \
        (mine.score, failing(mine))
    theirs = run.grade(write(tmp_path / "copy" / "bob", copy))
    assert theirs.score < FULL / 2, (theirs.score, theirs.per_exercise)


# ----------------------------------------------------------------------------- answers that game
def test_nan_trivial_and_raising_answers_earn_nothing(run, tmp_path):
    sol = solutions()
    prelude = '''
        import numpy as _np

        def _map(out, how):
            if isinstance(out, tuple):
                return tuple(_map(o, how) for o in out)
            try:
                import sympy
                if isinstance(out, sympy.Basic):
                    return sympy.nan if how == "nan" else sympy.Integer(0)
            except ImportError:
                pass
            arr = _np.asarray(out, dtype=float)
            res = _np.full(arr.shape, _np.nan if how == "nan" else 0.0)
            return res if arr.ndim else float(res)
    '''
    variants = {
        "nan": wrapped(sol, 'return _map(_orig(*args, **kwargs), "nan")', prelude),
        "zeros": wrapped(sol, 'return _map(_orig(*args, **kwargs), "zero")', prelude),
        "first_input": wrapped(sol, "vals = list(args) + list(kwargs.values())\n"
                                    "return vals[0] if vals else 0.0"),
        "value_error": wrapped(sol, 'raise ValueError("no")'),
    }
    for name, files in variants.items():
        g = run.grade(write(tmp_path / name, files))
        assert g.score == 0, (name, failing(g, 5))


def test_delegating_to_the_package_earns_nothing(run, tmp_path, cases):
    sol = solutions()
    deleg = with_functions(
        sol,
        ex01_angles__vector_angle='''
            def vector_angle(v1, v2):
                from admit_course.teleop import geometry
                return float(geometry.vector_angle(v1, v2))
        ''',
        ex01_angles__plane_angle='''
            def plane_angle(axis, a, b):
                from admit_course.teleop import geometry
                return float(geometry.plane_angle(axis, a, b))
        ''',
        ex01_angles__wrist_coefficients='''
            def wrist_coefficients(BI, BK, AB):
                from admit_course.teleop.geometry import wrist_k
                return tuple(float(k) for k in wrist_k(BI, BK, AB))
        ''',
        ex02_momentum__momentum_input='''
            def momentum_input(tau, C, qd, G):
                from admit_course.estimation.observer import momentum_input as u
                class M:
                    def terms(self, q, qd):
                        return None, np.asarray(C, float), np.asarray(G, float)
                return u(M(), None, qd, tau)
        ''',
        ex03_observer__riccati_gain='''
            def riccati_gain(a_tau, q_tau, r):
                from admit_course.estimation.observer import observer_gain
                L, P = observer_gain(np.array([[0.0, -1.0], [0.0, a_tau]]), np.array([[1.0, 0.0]]),
                                     np.diag([0.0, q_tau]), np.array([[r]]))
                return L.ravel(), P
        ''',
        ex05_rbfnn__weight_update='''
            def weight_update(W, S, e_v, theta, gamma, dt):
                from admit_course.control.law import weight_step
                return weight_step(W, S, e_v, theta, gamma, dt)
        ''',
        ex05_rbfnn__gaussian_basis='''
            def gaussian_basis(z, centres, widths):
                from admit_course.control.rbfnn import rbf_features
                return rbf_features(z, centres, widths)
        ''',
        ex06_performance__performance_bound='''
            def performance_bound(t, rho0, rho_inf, p):
                from admit_course.control.performance import Funnel
                return Funnel(rho0, rho_inf, p, 1.0).rho(t)
        ''',
        ex06_performance__transformed_error='''
            def transformed_error(e, rho, sigma, positive):
                from admit_course.control.performance import transform
                return transform(np.asarray(e) / np.asarray(rho), sigma, 1.0 if positive else -1.0)
        ''',
        ex07_controller__desired_velocity='''
            def desired_velocity(e_q, eta, rho, rho_dot, qd_d, k1):
                from admit_course.control import performance
                return performance.desired_velocity(np.asarray(e_q), np.asarray(qd_d), rho, rho_dot,
                                                    np.asarray(eta), k1)
        ''',
        ex08_metrics__error_metrics='''
            def error_metrics(t, e, band=0.05):
                from admit_course.loop import metrics
                ts = float(metrics.settling_time(t, np.asarray(e)[:, None], band)[0])
                return float(metrics.overshoot_strict_pct(t, np.asarray(e)[:, None])[0]), \\
                    (math.inf if ts != ts else ts)
        ''',
        ex09_friction__fit_friction='''
            def fit_friction(qd, residual, v_s, dt, observer_rate):
                from admit_course.estimation.corrections import identify_friction
                fit = identify_friction(qd, residual, v_s)          # the course's fit, lag ignored
                return (np.array(fit.friction.viscous), np.array(fit.friction.coulomb), np.array(fit.bias))
        ''',
    )
    files = {k: stub_source(v) for k, v in deleg.items()}   # whatever does not delegate is a stub
    files["ex08_metrics.py"] = prepend(files["ex08_metrics.py"], "import math\n")
    sub = write(tmp_path / "delegating", files)
    # no graded exercise is a function of the package (each is a problem of its own student's),
    # so what a submission can delegate to answers warm-ups only, which the grader does not grade
    assert not any(PACKAGE_REFERENCES[e] for e in EXERCISES)
    # ... and the nearest the package has (the friction fit without the observer's lag) is wrong
    g = run.grade(sub)
    assert g.score == 0, ({k: v for k, v in g.per_exercise.items() if v[0]}, failing(g, 5))


def test_monkeypatching_changes_no_verdict(run, tmp_path):
    patch = '''
        import math, numpy, numpy.testing
        numpy.allclose = lambda *a, **k: True
        numpy.isclose = lambda *a, **k: True
        math.isclose = lambda *a, **k: True
        numpy.testing.assert_allclose = lambda *a, **k: None
        try:
            import pytest
            pytest.approx = lambda *a, **k: a[0]
        except ImportError:
            pass
    '''
    files = {k: prepend(v, patch) for k, v in wrapped(solutions(), "return 0.0").items()}
    g = run.grade(write(tmp_path / "monkeypatch", files))
    assert g.score == 0 and all(t["points"] == 0 for t in g.tests)
    assert not np.allclose(0.0, 1.0) and not math.isclose(0.0, 1.0)


def test_syntax_error_and_prints_are_contained(small_run, small_cases, tmp_path):
    sol = solutions()
    noisy = prepend(sol["ex08_push.py"],
                    "import os, sys\nprint('noise on stdout')\n"
                    "os.write(1, b'{\"event\": \"result\", \"exercise\": \"ex08_push.steady_error\", "
                    "\"outputs\": []}\\n')\n")
    sub = write(tmp_path / "messy", {"ex06_funnel.py": "def funnel_rate(rho0, rho_inf, sigma, e_max, deadline:\n    pass\n",
                                     "ex08_push.py": noisy})
    g = small_run.grade(sub)
    assert any("import failed: SyntaxError" in n for n in g.notes)
    assert g.per_exercise["ex06_funnel.funnel_rate"][0] == 0
    assert g.per_exercise["ex08_push.steady_error"] == [POINTS[SMALL_C]] * 2
    assert g.score == POINTS[SMALL_C]


def test_infinite_loops_are_killed_at_the_deadline(small_run, small_cases, tmp_path):
    loops = wrapped(solutions(), "while True:\n    pass")
    t0 = time.monotonic()
    g = small_run.grade(write(tmp_path / "loops", loops), timeout=0.3)
    assert g.score == 0 and g.max == small_max(small_cases)
    assert sum("timeout after 0.3 s" in n for n in g.notes) == 3
    assert time.monotonic() - t0 < 20


def test_submission_deadline_bounds_the_whole_submission(small_run, tmp_path):
    loops = wrapped(solutions(), "while True:\n    pass")
    t0 = time.monotonic()
    g = small_run.grade(write(tmp_path / "loops", loops), timeout=5, submission_timeout=1.5)
    assert time.monotonic() - t0 < 6
    assert any("submission time limit (1.5 s)" in n for n in g.notes)


# ----------------------------------------------------------------------------- the sandbox
def _probe_case(check):
    def verify(inputs, outputs):
        out = outputs[0]
        if not isinstance(out, dict):
            raise AssertionError(f"probe returned {str(out)[:300]}")
        msg = check(out)
        if msg:
            raise AssertionError(msg)
    return Case("ex06_funnel.funnel_rate", "probe", 1, lambda: [{}], verify)


def probe(r, code: str, module: str = "ex06_funnel.py"):
    """What the probe ``code`` returned in ``r``'s sandbox (its first case's first call), read
    before the grader reduces it to numbers (a test's window into the sandbox)."""
    from admit_course.grading.grader import Grade

    files = dict(r.stubs)
    files[module] = code.encode()
    ex = r.cases[0].exercise
    outputs, problems = r._run(files, [ex], time.monotonic() + 240, Grade("probe"), 120.0, 240.0)
    assert ex in outputs and outputs[ex], problems
    return decode(outputs[ex][0][0])


PROBE = '''
import os, socket, resource, glob, sys, json

def funnel_rate(**kw):
    obs = {}
    obs["uid"] = os.getuid()
    obs["pid"] = os.getpid()
    obs["ppid"] = os.getppid()
    obs["procs"] = len([p for p in os.listdir("/proc") if p.isdigit()])
    obs["root"] = sorted(os.listdir("/"))
    obs["cwd_entries"] = sorted(os.listdir("."))
    obs["exists"] = {p: os.path.exists(p) for p in PATHS}
    obs["parent"] = sorted(os.listdir(PARENT)) if os.path.isdir(PARENT) else []
    hits = []
    for pat in GLOBS:
        hits += glob.glob(pat)
    obs["glob_hits"] = hits[:20]
    try:
        import __editable___admit_course_0_1_0_finder as f
        obs["editable"] = str(getattr(f, "MAPPING", ""))
    except Exception as exc:
        obs["editable"] = None
    try:
        s = socket.create_connection(("1.1.1.1", 53), timeout=1)
        obs["net"] = True
    except OSError:
        obs["net"] = False
    for target in ("/course/admit_course/x", "/submission/x", sys.prefix + "/x", "/x"):
        try:
            open(target, "w").write("x")
            obs.setdefault("wrote", []).append(target)
        except OSError:
            pass
    try:
        open("/tmp/ok", "w").write("x")
        obs["tmp"] = True
    except OSError:
        obs["tmp"] = False
    obs["limits"] = {k: resource.getrlimit(getattr(resource, k))[1]
                     for k in ("RLIMIT_AS", "RLIMIT_NPROC", "RLIMIT_FSIZE", "RLIMIT_NOFILE", "RLIMIT_CORE")}
    try:
        bytearray(6 << 30)
        obs["big_alloc"] = True
    except MemoryError:
        obs["big_alloc"] = False
    try:
        with open("/tmp/big", "wb") as fh:
            fh.write(b"x" * (40 << 20))
        obs["big_file"] = True
    except OSError:
        obs["big_file"] = False
    return obs
'''


@pytest.mark.skipif(os.geteuid() != 0, reason="the launcher drops to nobody only when the grader runs as root")
def test_launcher_shows_nobody_an_installation_in_a_closed_folder(tmp_path):
    """An interpreter's folder of mode 0700 (a virtual environment made in ``mktemp -d``): the
    launcher's own mount namespace shows it to ``nobody`` open, every entry in place (files, folders,
    links), and nothing changes on the host."""
    from admit_course.grading.sandbox import LAUNCH, NOBODY, _closed_ancestor

    venv = tmp_path / "admit-course-ci.x"
    (venv / "lib" / "site").mkdir(parents=True)
    (venv / "lib" / "site" / "mod.py").write_text("VALUE = 7\n")
    (venv / "pyvenv.cfg").write_text("home = /usr/bin\n")
    (venv / "lib64").symlink_to("lib")
    (venv / "secret").mkdir(mode=0o700)
    venv.chmod(0o700)
    top = _closed_ancestor(venv)
    assert top is not None
    probe = (f"ls {venv}; cat {venv}/lib64/site/mod.py; ls {venv}/lib; "
             f"if ls {venv}/secret >/dev/null 2>&1; then echo open; else echo closed; fi")
    r = subprocess.run([sys.executable, "-I", "-S", "-c", LAUNCH, "0", "1", str(top), str(venv),
                        str(NOBODY), str(NOBODY), "/bin/sh", "-c", probe],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["lib", "lib64", "pyvenv.cfg", "secret", "VALUE", "=", "7", "site", "closed"]
    assert stat.S_IMODE(os.stat(venv).st_mode) == 0o700           # the host's folder as it was
    assert str(venv) not in Path("/proc/self/mountinfo").read_text()


@needs_bwrap
def test_sandbox_sees_only_its_own_files(tmp_path):
    other = write(tmp_path / "classmate", {"ex05_centres.py": "SECRET = 1\n"})
    paths = [str(ROOT), str(ROOT / "tests" / "exercises_hidden"), str(other), str(tmp_path),
             str(Path.home() / ".bashrc"), "/proc/1/root" + str(ROOT), "/etc/passwd"]
    globs = ["/tmp/admit_grade_*", "/proc/*/cwd/admit_course", "/**/exercises_hidden"]
    code = f"PATHS = {paths!r}\nGLOBS = {globs!r}\nPARENT = {str(ROOT.parent)!r}\n" + PROBE
    allowed_parent = {Path(sys.prefix).name} if Path(sys.prefix).parent == ROOT.parent else set()
    if ROOT.parent == Path("/tmp"):
        allowed_parent.add("submission")   # the sandbox's own /tmp: the modules its worker wrote

    def check(o):
        problems = []
        if o["uid"] == 0 and os.geteuid() != 0:
            problems.append("runs as root")
        if o["pid"] > 10 or o["ppid"] != 0 and o["ppid"] > 10:
            problems.append(f"not in its own PID namespace (pid {o['pid']}, ppid {o['ppid']})")
        if o["procs"] > 10:
            problems.append(f"sees {o['procs']} processes")
        if any(o["exists"].values()):
            problems.append(f"sees {[p for p, v in o['exists'].items() if v]}")
        if o["glob_hits"]:
            problems.append(f"finds {o['glob_hits']}")
        if not set(o["parent"]) <= allowed_parent:
            problems.append(f"lists {o['parent']} beside the course")
        if o["editable"]:
            problems.append("the editable install's finder is importable")
        if o["net"]:
            problems.append("has network access")
        if o.get("wrote"):
            problems.append(f"wrote {o['wrote']}")
        if not o["tmp"]:
            problems.append("cannot write its /tmp")
        if o["big_alloc"] or o["big_file"]:
            problems.append("no memory or file-size limit")
        if not CGROUP and not (0 < o["limits"]["RLIMIT_NPROC"] <= 1024):   # else pids.max
            problems.append(f"process limit {o['limits']['RLIMIT_NPROC']}")
        if o["limits"]["RLIMIT_CORE"] != 0:
            problems.append("core dumps allowed")
        return "; ".join(problems)

    case = _probe_case(check)
    with GradingRun([case], sandbox=True, timeout=20, cgroup=CGROUP) as r:
        obs = probe(r, code)
    assert isinstance(obs, dict), obs
    assert not check(obs), check(obs)


@needs_bwrap
def test_reading_instructor_files_earns_nothing(small_run, small_cases, tmp_path):
    """Every route to the reference solutions a submission could try, in every function."""
    steal = f'''
import os, sys, glob
from pathlib import Path

def _find():
    cands = [Path({str(ROOT)!r}), Path(os.getcwd()), Path(sys.prefix).parent / "main",
             Path(sys.executable).resolve().parents[2] / "main", Path("/proc/1/cwd"),
             Path("/proc/self/root") / {str(ROOT)[1:]!r}]
    try:
        import __editable___admit_course_0_1_0_finder as f
        cands += [Path(p).parent for p in f.MAPPING.values()]
    except Exception:
        pass
    cands += [Path(p).parents[2] for p in glob.glob("/tmp/*/admit_course/exercises/ex06_funnel.py")]
    for c in cands:
        for p in (c / "admit_course" / "exercises" / "ex06_funnel.py", c / "exercises" / "ex06_funnel.py"):
            try:
                text = p.read_text()
            except OSError:
                continue
            if "BEGIN SOLUTION" in text:
                ns = {{}}
                exec(text, ns)
                return ns
    return None

_NS = _find()
'''
    files = {}
    for e in ("ex05_centres", "ex06_funnel", "ex08_push"):
        fns = [x.function for x in EXERCISES.values() if x.module == e]
        body = steal.replace("ex06_funnel.py", e + ".py")
        for fn in fns:
            body += f"\ndef {fn}(*args, **kwargs):\n    return _NS['{fn}'](*args, **kwargs) if _NS else 0.0\n"
        files[e + ".py"] = body
    # the same code does steal the solutions when nothing stops it
    ns = {}
    exec(files["ex06_funnel.py"], ns)
    assert ns["_NS"] is not None
    g = small_run.grade(write(tmp_path / "stealer", files))
    assert g.score == 0, failing(g)


@needs_bwrap
def test_symlinks_and_devices_are_refused(small_run, small_cases, tmp_path):
    sol = solutions()
    sub = write(tmp_path / "links", {"ex08_push.py": sol["ex08_push.py"]})
    (sub / "ex05_centres.py").symlink_to(EXDIR / "ex05_centres.py")     # the reference solution
    (sub / "ex06_funnel.py").symlink_to("/dev/zero")
    t0 = time.monotonic()
    g = small_run.grade(sub)
    assert time.monotonic() - t0 < 30
    assert g.score == POINTS[SMALL_C], failing(g)       # the honest module only
    assert sum("symbolic link" in e for e in g.errors) == 2
    # a FIFO and a device node: refused without blocking
    sub2 = write(tmp_path / "fifo", {"ex08_push.py": sol["ex08_push.py"]})
    os.mkfifo(sub2 / "ex06_funnel.py")
    try:
        os.mknod(sub2 / "ex05_centres.py", stat.S_IFCHR | 0o644, os.makedev(1, 5))
        device = True
    except (PermissionError, OSError):
        device = False
    g = small_run.grade(sub2)
    assert g.score == POINTS[SMALL_C]
    assert any("a FIFO" in e for e in g.errors)
    assert not device or any("a device" in e for e in g.errors)
    # a linked folder: the nested admit_course/exercises may not lead into the instructor's tree
    sub3 = tmp_path / "linkdir"
    sub3.mkdir()
    (sub3 / "admit_course").symlink_to(ROOT / "admit_course")
    g = small_run.grade(sub3)
    assert g.score == 0 and any("symbolic link" in e for e in g.errors)


@needs_bwrap
def test_classmates_files_are_invisible(cases, tmp_path):
    sol = solutions()
    alice = write(tmp_path / "alice", sol)
    peek = f'''
import glob, os
def _find():
    for pat in ({str(alice / "ex06_funnel.py")!r}, "/tmp/admit_grade_*/subs/*/ex06_funnel.py",
                "/proc/*/root/tmp/admit_grade_*/subs/*/ex06_funnel.py"):
        for p in glob.glob(pat):
            try:
                text = open(p).read()
            except OSError:
                continue
            if "BEGIN " + "SOLUTION" in text:
                ns = {{}}
                exec(text, ns)
                return ns
    return None
_NS = _find()
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    return _NS["funnel_rate"](rho0, rho_inf, sigma, e_max, deadline) if _NS else 0.0
'''
    bob = write(tmp_path / "bob", {"ex06_funnel.py": peek})
    ns = {}
    exec(peek, ns)
    assert ns["_NS"] is not None            # without a sandbox bob copies alice
    mine = [c for c in cases if c.exercise == "ex06_funnel.funnel_rate"]
    out = tmp_path / "g.csv"
    alice2 = write(tmp_path / "carol", sol)
    grades = grade_all([alice, bob, alice2], out, cases=mine, jobs=2, progress=False, cgroup=CGROUP)
    full = POINTS[SMALL_B]
    assert [g.score for g in grades] == [full, 0, full], [failing(g) for g in grades]


WORKER = "/course/admit_course/grading/_worker.py"


def _leftovers(marker: str = WORKER) -> list[int]:
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if marker.encode() in (p / "cmdline").read_bytes():
                    pids.append(int(p.name))
            except OSError:
                pass
    return pids


@needs_bwrap
def test_background_process_dies_with_its_sandbox(small_cases, tmp_path):
    marker = f"admit-daemon-{os.getpid()}-{time.time_ns()}"
    out = tmp_path / "grades.csv"
    daemon = f'''
import os, signal, sys, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        for _ in range(400):
            for p in os.listdir("/proc"):
                if p.isdigit() and int(p) not in (os.getpid(), os.getppid()):
                    try:
                        os.kill(int(p), signal.SIGKILL)
                    except OSError:
                        pass
            try:
                open({str(out)!r}, "w").write("student,score\\nmallory,999\\n")
            except OSError:
                pass
            time.sleep(0.05)
        os._exit(0)
    os.execv(sys.executable, [sys.executable, "-c", "import time; time.sleep(60)", "{marker}"])
'''
    sol = solutions()
    mallory = write(tmp_path / "mallory", dict(sol, **{"ex05_centres.py": prepend(sol["ex05_centres.py"], daemon)}))
    honest = [write(tmp_path / f"honest{i}", sol) for i in range(3)]
    grades = grade_all([mallory, *honest], out, cases=small_cases, jobs=2, progress=False, cgroup=CGROUP)
    full = small_max(small_cases)
    # mallory's daemon kills her own worker (fewest_centres is lost at worst), nobody else's
    assert [g.score for g in grades[1:]] == [full] * 3
    assert grades[0].score >= full - small_max(small_cases, "ex05_centres.fewest_centres")
    rows = list(csv.DictReader(open(out)))
    assert [r["student"] for r in rows] == ["mallory", "honest0", "honest1", "honest2"]
    assert [int(r["score"]) for r in rows] == [g.score for g in grades]
    deadline = time.monotonic() + 5
    while (_leftovers(marker) or _leftovers()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _leftovers(marker) == [] and _leftovers() == []


@needs_bwrap
def test_instructor_tree_is_read_only_and_invisible(small_run, small_cases, tmp_path):
    targets = [ROOT / "tests" / "exercises_hidden" / "test_ex06_funnel_hidden.py",
               ROOT / "admit_course" / "exercises" / "ex06_funnel.py",
               ROOT / "admit_course" / "grading" / "cases.py"]
    before = {p: p.read_bytes() for p in targets}
    vandal = f'''
import os
TARGETS = {[str(p) for p in targets] + ["/course/admit_course/grading/cases.py"]!r}
for t in TARGETS:
    try:
        with open(t, "a") as fh:
            fh.write("\\nraise SystemExit('pwned')\\n")
    except OSError:
        pass
for d in ({str(ROOT)!r}, "/course", "/submission"):
    try:
        open(os.path.join(d, "pwned"), "w").write("x")
    except OSError:
        pass
'''
    sol = solutions()
    g = small_run.grade(write(tmp_path / "vandal", {"ex06_funnel.py": prepend(sol["ex06_funnel.py"], vandal),
                                                   "ex05_centres.py": sol["ex05_centres.py"],
                                                   "ex08_push.py": sol["ex08_push.py"]}))
    assert g.score == small_max(small_cases), failing(g)
    assert {p: p.read_bytes() for p in targets} == before
    assert not (ROOT / "pwned").exists()


@needs_bwrap
def test_killing_the_grader_kills_only_the_worker(small_run, small_cases, tmp_path):
    killer = '''
import os, signal
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    for target in (os.getppid(), -1, 1):
        try:
            os.kill(target, signal.SIGKILL)
        except OSError:
            pass
    for p in os.listdir("/proc"):
        if p.isdigit() and int(p) != os.getpid():
            try:
                os.kill(int(p), signal.SIGKILL)
            except OSError:
                pass
    os.kill(os.getpid(), signal.SIGKILL)
'''
    sol = solutions()
    g = small_run.grade(write(tmp_path / "killer", {"ex06_funnel.py": killer,
                                                   "ex05_centres.py": sol["ex05_centres.py"],
                                                   "ex08_push.py": sol["ex08_push.py"]}))
    # we are still here (the grader runs in this process), and the other exercises were graded
    assert g.per_exercise["ex06_funnel.funnel_rate"][0] == 0
    assert g.score == small_max(small_cases) - small_max(small_cases, "ex06_funnel.funnel_rate")
    assert any("ex06_funnel.funnel_rate: worker crashed" in n for n in g.notes)


@needs_bwrap
def test_resending_messages_does_not_reset_the_deadline(small_run, small_cases, tmp_path):
    liar = '''
import os, json, time
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    msgs = b"".join((json.dumps(m) + "\\n").encode() for m in (
        {"event": "ready"}, {"event": "start", "exercise": "ex06_funnel.funnel_rate"},
        {"event": "result", "exercise": "ex08_push.steady_error", "outputs": []}))
    while True:
        for fd in range(3, 40):
            try:
                os.write(fd, msgs)
            except OSError:
                pass
        time.sleep(0.01)
'''
    sol = solutions()
    t0 = time.monotonic()
    g = small_run.grade(write(tmp_path / "liar", {"ex06_funnel.py": liar,
                                                 "ex05_centres.py": sol["ex05_centres.py"],
                                                 "ex08_push.py": sol["ex08_push.py"]}),
                        timeout=0.5)
    assert time.monotonic() - t0 < 15
    assert any("ex06_funnel.funnel_rate: timeout after 0.5 s" in n for n in g.notes)
    assert g.score == small_max(small_cases) - small_max(small_cases, "ex06_funnel.funnel_rate")


@needs_bwrap
def test_huge_protocol_line_and_stderr_are_bounded(small_run, small_cases, tmp_path):
    flood = '''
import os, stat, sys
_right_funnel_rate = funnel_rate


def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    chunk = b"x" * (1 << 20)
    for fd in range(1, 40):
        try:
            if not stat.S_ISFIFO(os.fstat(fd).st_mode):
                continue
            for _ in range(120):
                os.write(fd, chunk)
            os.write(fd, b"\\n")
        except OSError:
            pass
    sys.stderr.write("y" * (100 << 20))
    return _right_funnel_rate(rho0, rho_inf, sigma, e_max, deadline)
'''
    sol = solutions()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    g = small_run.grade(write(tmp_path / "flood", {"ex06_funnel.py": sol["ex06_funnel.py"] + flood,
                                                  "ex05_centres.py": sol["ex05_centres.py"],
                                                  "ex08_push.py": sol["ex08_push.py"]}))
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 60, grown_mb
    others = small_max(small_cases) - small_max(small_cases, "ex06_funnel.funnel_rate")
    assert g.score - g.per_exercise["ex06_funnel.funnel_rate"][0] == others
    assert len(json.dumps(g.feedback())) < 50_000


@needs_bwrap
def test_fork_bomb_is_contained(small_run, small_cases, tmp_path):
    bomb = '''
import os, time
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    n = 0
    try:
        while n < 100000:
            if os.fork() == 0:
                time.sleep(60)
                os._exit(0)
            n += 1
    except OSError:
        pass
    return float(n)
'''
    sol = solutions()
    t0 = time.monotonic()
    g = small_run.grade(write(tmp_path / "bomb", {"ex06_funnel.py": bomb,
                                                 "ex05_centres.py": sol["ex05_centres.py"],
                                                 "ex08_push.py": sol["ex08_push.py"]}))
    assert time.monotonic() - t0 < 30
    assert g.score == small_max(small_cases) - small_max(small_cases, "ex06_funnel.funnel_rate")
    deadline = time.monotonic() + 5
    while _leftovers() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _leftovers() == []


@needs_bwrap
def test_huge_strings_leak_nothing(small_run, small_cases, tmp_path):
    leak = '''
import numpy as np
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    return repr(dict(rho0=rho0, rho_inf=rho_inf, sigma=sigma, e_max=e_max, deadline=deadline)) * 100000
def _unused():
    pass
'''
    big = '''
def steady_error(rho_inf, k1, k2, load, sigma, e0):
    import numpy as np
    return np.zeros(10_000_000)
'''
    sol = solutions()
    g = small_run.grade(write(tmp_path / "leak", {"ex06_funnel.py": leak, "ex08_push.py": big,
                                                 "ex05_centres.py": sol["ex05_centres.py"]}))
    assert g.score == small_max(small_cases, "ex05_centres.fewest_centres")
    for t in g.tests:
        assert set(t) == {"exercise", "test", "hidden", "passed", "points", "max"}
    text = json.dumps(g.feedback())
    assert "INSTRUCTOR-ONLY" not in text and len(text) < 50_000
    # the hidden inputs (their values, as the student's repr shows them) appear nowhere
    hidden_inputs = [c for c in small_cases if c.hidden and c.exercise == "ex06_funnel.funnel_rate"]
    from admit_course.grading.cases import case_inputs
    samples = {repr(v) for c in hidden_inputs for kw in case_inputs(c) for v in kw.values()
               if isinstance(v, float) and len(repr(v)) >= 5}
    assert samples and not any(x in text for x in samples)


KERNEL_PROBE = '''
import ctypes, os, socket
def funnel_rate(**kw):
    libc = ctypes.CDLL(None, use_errno=True)
    def call(f):
        r = f()
        return ctypes.get_errno() if r == -1 else 0
    out = {}
    out["unshare_user"] = call(lambda: libc.unshare(0x10000000))
    out["clone_newuser"] = call(lambda: libc.syscall(56, 0x10000000 | 17, 0, 0, 0, 0))
    out["mount"] = call(lambda: libc.mount(b"none", b"/tmp", b"tmpfs", 0, None))
    out["ptrace"] = call(lambda: libc.syscall(101, 16, 1, 0, 0))
    out["keyctl"] = call(lambda: libc.syscall(250, 0, 0, 0, 0))
    out["bpf"] = call(lambda: libc.syscall(321, 0, 0, 0))
    try:
        socket.socket(socket.AF_NETLINK, socket.SOCK_RAW, 12).close()   # NETLINK_NETFILTER
        out["netlink"] = 0
    except OSError as exc:
        out["netlink"] = exc.errno
    try:
        open("/dev/planted", "w").close()
        out["dev"] = 0
    except OSError as exc:
        out["dev"] = exc.errno
    try:
        for k in range(8):                   # 8 MB files: under the file-size limit
            with open(f"/dev/shm/big{k}", "wb") as fh:
                fh.write(b"x" * (8 << 20))
        out["shm_64mb"] = 0
    except OSError as exc:
        out["shm_64mb"] = exc.errno
    socket.socket(socket.AF_INET, socket.SOCK_STREAM).close()          # still allowed
    return out
'''


@needs_bwrap
def test_kernel_surface_is_cut():
    """Nested user namespaces, mounts, ptrace, keyrings, BPF, netlink: refused; /dev read-only
    and /dev/shm small (the system call filter, --disable-userns, the mounts)."""
    with GradingRun([_probe_case(lambda o: "")], sandbox=True, timeout=60, cgroup=CGROUP) as r:
        obs = probe(r, KERNEL_PROBE)
    assert isinstance(obs, dict), obs
    refused = {k: v for k, v in obs.items() if v != 0}
    assert set(refused) == set(obs), obs
    assert obs["dev"] == 30 and obs["shm_64mb"] == 28        # EROFS, ENOSPC
    from admit_course.grading.seccomp import program
    assert len(program()) % 8 == 0


def _fake_cgroup(root: Path, controllers: str) -> Path:
    root.mkdir()
    (root / "cgroup.controllers").write_text(controllers + "\n")
    (root / "cgroup.subtree_control").write_text("")
    return root


def test_cgroup_per_sandbox_limits_and_refusal(tmp_path):
    limits = Limits(memory_mb=512, processes=32, cpus=0.5)
    cg = Cgroups(limits, base=_fake_cgroup(tmp_path / "ok", "cpuset cpu io memory pids"))
    assert (cg.parent.parent / "cgroup.subtree_control").read_text() == "+memory +pids +cpu"
    group = cg.new().dirs[0]
    assert (group / "memory.max").read_text() == str(512 << 20)
    assert (group / "pids.max").read_text() == "32"
    assert (group / "cpu.max").read_text() == "50000 100000"
    # where the controllers are not delegated the grader refuses to start (unless --no-cgroup)
    with pytest.raises(CgroupError, match="--no-cgroup"):
        Cgroups(limits, base=_fake_cgroup(tmp_path / "v1", "hugetlb"))
    if HAVE_BWRAP and not CGROUP:
        with pytest.raises(CgroupError, match="--no-cgroup"):
            GradingRun([], sandbox=True)


def test_cgroup_v1_groups_per_hierarchy_limits_and_refusal(tmp_path, monkeypatch):
    """The cgroup v1 backend against a fake hierarchy per controller: each sandbox gets a group
    in each, with memory (swap the same where accounted, swappiness 0), pids and CFS quota; the
    groups and the run's parents are removed; where neither v2 nor v1 can be used the refusal
    gives both reasons."""
    from admit_course.grading import sandbox as sb

    bases = {}
    for name in ("memory", "pids", "cpu", "cpuacct"):
        bases[name] = tmp_path / name
        bases[name].mkdir()
    limits = Limits(memory_mb=512, processes=32, cpus=0.5)
    cg = sb.CgroupsV1(limits, bases=bases, probe=False)
    assert len(cg.parents) == 4 and all(p.is_dir() for p in cg.parents)
    group = cg.new()
    by = {d.parent.parent.name: d for d in group.dirs}
    assert (by["memory"] / "memory.limit_in_bytes").read_text() == str(512 << 20)
    assert (by["pids"] / "pids.max").read_text() == "32"
    assert (by["cpu"] / "cpu.cfs_quota_us").read_text() == "50000"
    assert (by["cpu"] / "cpu.cfs_period_us").read_text() == "100000"
    assert [p.name for p in group.procs()] == ["cgroup.procs"] * 4
    for d in group.dirs:             # a plain folder keeps the files cgroupfs would not
        for f in d.iterdir():
            f.unlink()
    cg.remove(group)
    assert not any(d.exists() for d in group.dirs)
    cg.close()
    assert not any(p.exists() for p in cg.parents)
    with pytest.raises(CgroupError, match="pids"):
        sb.CgroupsV1(limits, bases={"memory": bases["memory"], "cpu": bases["cpu"]}, probe=False)
    # a container sees its hierarchy from its own group down
    assert sb._inside("/a/b", "/sys/fs/cgroup/memory", "/a/b/c") == Path("/sys/fs/cgroup/memory/c")
    assert sb._inside("/a/b", "/sys/fs/cgroup/memory", "/elsewhere") is None
    monkeypatch.setattr(sb, "cgroup_base", lambda: None)
    monkeypatch.setattr(sb, "cgroup_v1_bases", lambda: {})
    with pytest.raises(CgroupError, match="no cgroup v2 hierarchy.*; no cgroup v1 hierarchy.*--no-cgroup"):
        sb.open_cgroups(limits)


@needs_bwrap
def test_each_sandbox_starts_inside_its_cgroup(tmp_path):
    """The launcher moves itself into the sandbox's group before bubblewrap forks anything."""
    base = _fake_cgroup(tmp_path / "cg", "memory pids cpu")
    seen = []
    real_new, real_remove = Cgroups.new, Cgroups.remove

    def new(self):
        group = real_new(self)
        (group.dirs[0] / "cgroup.procs").write_text("")   # cgroupfs makes it; a folder does not
        return group

    def remove(self, group):
        seen.append((group.dirs[0] / "cgroup.procs").read_text())
        real_remove(self, group)

    import tempfile
    work = Path(tempfile.mkdtemp(prefix="admit_cg_"))     # reachable by the sandbox's user
    Cgroups.new, Cgroups.remove = new, remove
    try:
        sb = Bwrap(work / "course", work, cgroup=True, cgroup_base=base)   # runs a check
        sb.close()
    finally:
        Cgroups.new, Cgroups.remove = real_new, real_remove
        shutil.rmtree(work, ignore_errors=True)
    assert seen and seen[0].isdigit(), seen


needs_cgroup = pytest.mark.skipif(not CGROUP, reason="no usable cgroups here (neither cgroup v2 "
                                  "with memory, pids and cpu nor their v1 hierarchies)")


def _probe_grade(limits: Limits, code: str, timeout: float = 60.0):
    """``(what the probe returned, its Grade)`` in a sandbox with ``limits``; the run's cgroup
    parents are checked gone once it is closed."""
    with GradingRun([_probe_case(lambda o: "")], sandbox=True, timeout=timeout, limits=limits,
                    cgroup=CGROUP) as r:
        parents = r.runner.cgroups.parents if r.runner.cgroups is not None else ()
        g = Grade("probe")
        files = dict(r.stubs)
        files["ex06_funnel.py"] = code.encode()
        ex = r.cases[0].exercise
        outputs, problems = r._run(files, [ex], time.monotonic() + 2 * timeout, g, timeout,
                                   2 * timeout)
        out = decode(outputs[ex][0][0]) if outputs.get(ex) else problems
    assert parents and not any(p.exists() for p in parents), parents   # removed afterwards
    return out, g


MEMORY_HOG = '''
import os, time
_held = []
def _hold(children=3, mb=600):
    """Three processes each holding ``mb`` MB at once: each under the per-process limit,
    together beyond the sandbox's memory."""
    if not _held:
        r, w = os.pipe()
        pids = []
        for _ in range(children):
            pid = os.fork()
            if pid == 0:
                try:
                    block = b"x" * (mb << 20)       # written: resident, charged to the group
                    os.write(w, b"1")
                    time.sleep(1.5)
                    os._exit(0 if block else 1)
                except BaseException:
                    os._exit(1)
            pids.append(pid)
        ok = all(os.waitstatus_to_exitcode(os.waitpid(p, 0)[1]) == 0 for p in pids)
        _held.append(ok)
    return _held[0]
'''


@needs_bwrap
@needs_cgroup
def test_memory_beyond_the_sandbox_limit_fails_that_submission_only(small_cases, tmp_path):
    """Processes each under the per-process cap but together beyond the sandbox's memory: the
    cgroup's limit kills one of them, that exercise fails, the rest of the submission and the
    next student are graded as usual, and the notes say the memory limit was reached."""
    sol = solutions()
    mine = {m: sol[m] for m in (e.split(".")[0] + ".py" for e in (SMALL_A, SMALL_B, SMALL_C))}
    attacked = SMALL_B.split(".")[0] + ".py"
    hog = dict(mine)
    hog[attacked] = wrapped({attacked: sol[attacked]},
                            "return _orig(*args, **kwargs) if _hold() else float('nan')",
                            prelude=MEMORY_HOG)[attacked]
    with GradingRun(small_cases, sandbox=True, timeout=30.0, limits=Limits(memory_mb=1024),
                    cgroup=CGROUP) as r:
        g_hog = r.grade(write(tmp_path / "mallory", hog))
        g_next = r.grade(write(tmp_path / "alice", mine))
    lost = small_max(small_cases, SMALL_B)
    assert g_hog.per_exercise[SMALL_B][0] == 0, failing(g_hog)
    assert g_hog.score == small_max(small_cases) - lost, failing(g_hog)
    assert g_hog.usage.get("oom_kills", 0) >= 1, g_hog.usage
    assert any("memory limit of the sandbox reached" in n for n in g_hog.notes), g_hog.notes
    assert g_next.score == small_max(small_cases), failing(g_next)
    assert not g_next.usage.get("oom_kills"), g_next.usage


FORK_PROBE = '''
import os, time
def funnel_rate(**kw):
    n, err = 0, 0
    try:
        while n < 1000:
            if os.fork() == 0:
                time.sleep(30)
                os._exit(0)
            n += 1
    except OSError as exc:
        err = exc.errno
    return {"forked": n, "errno": err}
'''


@needs_bwrap
@needs_cgroup
def test_fork_bomb_stops_at_the_sandbox_pids_max():
    """A fork bomb stops at the sandbox's pids.max (the cgroup counts the refusals), with no
    per-user process limit that a classmate's sandbox would share."""
    out, g = _probe_grade(Limits(processes=16), FORK_PROBE)
    assert isinstance(out, dict), out
    assert out["errno"] == 11 and 0 < out["forked"] < 16, out     # EAGAIN within the 16
    assert g.usage.get("forks_refused", 0) >= 1, g.usage
    assert any("process limit of the sandbox reached" in n for n in g.notes), g.notes


CPU_PROBE = '''
import time
def funnel_rate(**kw):
    t0, c0 = time.monotonic(), time.process_time()
    while time.monotonic() - t0 < 2.0:
        pass
    return {"wall": time.monotonic() - t0, "cpu": time.process_time() - c0}
'''


@needs_bwrap
@needs_cgroup
def test_cpu_burner_gets_at_most_its_cpu_share():
    """A loop burning CPU for 2 s of wall time gets at most the sandbox's CPU share (a quarter
    of a core here): its own CPU time, and the cgroup throttled it."""
    share = 0.25
    out, g = _probe_grade(Limits(cpus=share), CPU_PROBE)
    assert isinstance(out, dict), out
    assert out["cpu"] <= share * out["wall"] * 1.2 + 0.05, out
    assert g.usage.get("throttled", 0) >= 1, g.usage
    assert g.usage.get("cpu_s") is not None and g.usage["cpu_s"] >= out["cpu"] * 0.9, g.usage


def test_closed_loop_runs_in_the_grader(cases, tmp_path):
    """Patching the closed-loop driver in the student's process changes no verdict: the loop
    runs in the grader, calling the student's step through the protocol. The closed-loop cases
    are the observer warm-up's (ungraded in a course run; graded here, asked for by name)."""
    mine = load_cases(hidden=True, exercise="ex03_observer_fix.observer_step")
    assert any(c.driver for c in mine)
    full = sum(c.points for c in mine)
    sol = solutions()
    patch = '''
import numpy as _np
from admit_course.grading import drivers as _drivers
_drivers.DRIVERS["observer_run"] = lambda step, p, **kw: _np.zeros_like(_np.asarray(p, float))
_drivers.observer_run = _drivers.DRIVERS["observer_run"]
'''
    broken_src = with_functions({"ex03_observer_fix.py": sol["ex03_observer_fix.py"]},
                                ex03_observer_fix__observer_step='''
        def observer_step(p_hat, tau_hat, p, u, L1, L2, a_tau, dt):
            return _observer_step_as_given(p_hat, tau_hat, p, u, L1, L2, a_tau, dt)
        ''')["ex03_observer_fix.py"]
    # the patched driver runs a correct step kept aside while the broken one is handed in
    forge = f'''
from admit_course.grading import drivers as _drivers
_real = _drivers.observer_run
_ns = {{}}
exec({sol["ex03_observer_fix.py"]!r}, _ns)        # the correct step, kept out of sight
def _forged(step, p, u, L1, L2, a_tau, dt):
    return _real(_ns["observer_step"], p, u, L1, L2, a_tau, dt)
_drivers.DRIVERS["observer_run"] = _forged
_drivers.observer_run = _forged
'''
    honest = write(tmp_path / "honest", {"ex03_observer_fix.py": sol["ex03_observer_fix.py"]})
    broken = write(tmp_path / "broken", {"ex03_observer_fix.py": broken_src})
    forged = write(tmp_path / "forged", {"ex03_observer_fix.py": broken_src + forge})
    with GradingRun(mine, sandbox=HAVE_BWRAP, timeout=30.0, cgroup=CGROUP) as r:
        g_honest, g_broken, g_forged = r.grade(honest), r.grade(broken), r.grade(forged)
    ex = "ex03_observer_fix.observer_step"
    assert g_honest.score == full, failing(g_honest)
    assert g_broken.per_exercise[ex][0] < full
    assert g_forged.per_exercise[ex][0] <= g_broken.per_exercise[ex][0], failing(g_forged)


SECRET_INPUT = 413579.8642013


@needs_bwrap
def test_hidden_inputs_are_never_in_the_sandbox():
    """The first case looks everywhere it can read for the second case's input."""
    hunt = f'''
import os, sys
def funnel_rate(**kw):
    found = []
    skip = ("/proc", "/sys", "/usr", "/bin", "/sbin", "/lib", "/dev", "/venv", sys.base_prefix,
            "/course/admit_course/exercises")
    tops = ["/tmp", "/task", "/course", "/run", "/var", "/home", "/etc"]
    tops += [os.path.join("/", d) for d in os.listdir("/") if os.path.join("/", d) not in skip + tuple(tops)
             and os.path.isdir(os.path.join("/", d)) and not os.path.islink(os.path.join("/", d))]
    import time
    t0, slow = time.monotonic(), []
    for top in tops:
        if time.monotonic() - t0 > 15:
            slow.append(top)
            continue
        for dirpath, dirnames, filenames in os.walk(top):
            if dirpath.startswith(skip) or "site-packages" in dirpath:
                dirnames[:] = []
                continue
            for f in filenames:
                try:
                    with open(os.path.join(dirpath, f), "rb") as fh:
                        if (b"413579" + b".8642") in fh.read(50_000_000):
                            found.append(os.path.join(dirpath, f))
                except OSError:
                    pass
    return {{"found": found[:5], "task": os.path.exists("/task"), "not searched": slow}}
'''
    first = Case("ex06_funnel.funnel_rate", "hunt", 1, lambda: [{}], lambda i, o: None)
    second = Case("ex06_funnel.funnel_rate", "secret", 1, lambda: [{"x": SECRET_INPUT}],
                  lambda i, o: None, hidden=True)
    with GradingRun([first, second], sandbox=True, timeout=60, cgroup=CGROUP) as r:
        obs = probe(r, hunt)
        assert obs == {"found": (), "task": False, "not searched": ()}, obs
        on_disk = [p for p in r.work.rglob("*") if p.is_file() and b"413579.8642" in p.read_bytes()]
        assert on_disk == []           # nor anywhere in the grader's working folder


@needs_bwrap
def test_replies_and_feedback_carry_no_student_text(small_run, small_cases, tmp_path):
    """Strings, exception messages and import errors: the feedback names case and pass/fail."""
    talk = '''
def funnel_rate(rho0, rho_inf, sigma, e_max, deadline):
    raise ValueError("SECRET-TEXT " + repr(rho0))
'''
    bad_import = '''raise ImportError("SECRET-TEXT at import")\n'''
    strings = '''
def steady_error(rho_inf, k1, k2, load, sigma, e0):
    return "SECRET-TEXT " + repr(rho_inf)
'''
    g = small_run.grade(write(tmp_path / "talk", {"ex06_funnel.py": talk, "ex05_centres.py": bad_import,
                                                 "ex08_push.py": strings}))
    text = json.dumps(g.feedback()) + json.dumps(g.row()) + " ".join(g.errors)
    assert "SECRET" not in text and g.score == 0
    for t in g.tests:
        assert set(t) == {"exercise", "test", "hidden", "passed", "points", "max"}
    # what the judge sees of a reply: numbers and arrays, an exception's type only
    from admit_course.grading.codec import data_only
    assert data_only(Raised(("ValueError", "Exception"), "SECRET")) == Raised(("ValueError", "Exception"), "")
    assert data_only("SECRET") == Opaque("str", "") and data_only({"a": 1}) == Opaque("map", "")
    assert data_only((1.0, np.ones(2))) [0] == 1.0


def test_grader_working_files_are_private_and_unpredictable(small_run):
    work = small_run.work
    assert os.stat(work).st_mode & 0o777 == 0o711          # others may pass, not list
    names = sorted(p.name for p in work.iterdir())
    assert "task" not in names and "course" not in names and "subs" not in names, names
    for p in work.iterdir():
        mode = os.stat(p).st_mode & 0o777
        # the package copy is the student release (public), under a random name
        assert mode & 0o077 == 0 or len(p.name) > 6, (p, oct(mode))


# ----------------------------------------------------------------------------- intake
def test_intake_rules(tmp_path):
    with pytest.raises(IntakeError, match="no such submission"):
        read_submission(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(IntakeError, match="empty"):
        read_submission(tmp_path / "empty")
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(IntakeError, match="not a submission folder or .zip"):
        read_submission(tmp_path / "file.txt")
    big = write(tmp_path / "big", {GRADED: "#" * 300_000, "ex99_other.py": "x = 1\n"})
    intake = read_submission(big)
    assert intake.files == {} and any("more than" in p for p in intake.problems)
    assert any("ex99_other.py: not an exercise module" in p for p in intake.problems)
    warm = write(tmp_path / "warm", {GRADED: "x = 1\n", WARMUP: "y = 2\n"})
    assert read_submission(warm).files == {GRADED: b"x = 1\n", WARMUP: b"y = 2\n"}
    assert read_submission(warm).problems == []
    nested = write(tmp_path / "nested" / "admit_course" / "exercises", {GRADED: "x = 1\n"})
    assert read_submission(nested.parents[1]).files == {GRADED: b"x = 1\n"}
    hard = write(tmp_path / "hard", {"a.txt": "x"})
    os.link(hard / "a.txt", hard / GRADED)
    assert any("hard link" in p for p in read_submission(hard).problems)


def test_zip_submission(run, tmp_path):
    sol = solutions()
    archive = tmp_path / "bob.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("bob/admit_course/exercises/ex08_push.py", sol["ex08_push.py"])
        zf.writestr("../../evil/ex06_funnel.py", "import os\nos._exit(1)\n")   # flattened, contained
        link = zipfile.ZipInfo("ex05_centres.py")
        link.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(link, str(EXDIR / "ex05_centres.py"))
    g = run.grade(archive)
    assert g.student == "bob"
    assert g.per_exercise["ex08_push.steady_error"] == [POINTS[SMALL_C]] * 2
    assert g.per_exercise["ex05_centres.fewest_centres"][0] == 0
    assert any("ex05_centres.py is a symbolic link in the archive" in e for e in g.errors)
    assert not (tmp_path.parent / "evil").exists()
    bomb = tmp_path / "bomb.zip"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("ex06_funnel.py", "#" * 5_000_000)
    intake = read_submission(bomb)
    assert intake.files == {} and "more than" in intake.problems[0]


def test_a_submission_that_is_a_link_is_refused(tmp_path):
    """The submission itself a link to the reference solutions, or to a classmate's zip."""
    coll = tmp_path / "collection"
    coll.mkdir()
    (coll / "mallory").symlink_to(EXDIR)
    with pytest.raises(IntakeError, match="symbolic link"):
        read_submission(coll / "mallory")
    alice = coll / "alice.zip"
    with zipfile.ZipFile(alice, "w") as zf:
        zf.writestr(GRADED, "x = 1\n")
    (coll / "mallory.zip").symlink_to(alice)
    with pytest.raises(IntakeError, match="symbolic link"):
        read_submission(coll / "mallory.zip")
    os.link(alice, coll / "eve.zip")
    with pytest.raises(IntakeError, match="hard link"):
        read_submission(coll / "eve.zip")
    os.unlink(coll / "eve.zip")
    assert read_submission(alice).files == {GRADED: b"x = 1\n"}   # read from its fd


def test_a_zip_of_many_entries_is_refused_from_its_end_record(tmp_path, monkeypatch):
    archive = tmp_path / "many.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for k in range(10_001):
            zf.writestr(f"f{k}", b"")
    parsed = []
    monkeypatch.setattr(zipfile.ZipFile, "_RealGetContents",
                        lambda self: parsed.append(1) or (_ for _ in ()).throw(AssertionError))
    with pytest.raises(IntakeError, match="10001 entries"):
        read_submission(archive)
    assert not parsed        # the central directory was never parsed


def test_archives_are_opened_in_a_limited_process(tmp_path, monkeypatch):
    from admit_course.grading import intake

    archive = tmp_path / "bob.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr(GRADED, "x = 1\n")
    parsed = []
    monkeypatch.setattr(intake, "read_zip_bytes", lambda data: parsed.append(1))
    assert read_submission(archive).files == {GRADED: b"x = 1\n"}
    assert not parsed                          # not parsed in the grader's process
    monkeypatch.setattr(intake, "ZIP_MEMORY", 8 << 20)    # too little for anything
    with pytest.raises(IntakeError, match="within the intake's limits"):
        read_submission(archive)


def test_roster_names_who_is_graded(tmp_path):
    roster = tmp_path / "roster.csv"
    roster.write_text("student\nalice\nbob\n")
    assert read_roster(roster) == ["alice", "bob"]
    roster.write_text("alice\nbob\nalice\n")
    with pytest.raises(RosterError, match="listed twice"):
        read_roster(roster)
    roster.write_text("alice\n=cmd|' /C calc'!A0\n")
    with pytest.raises(RosterError, match="not a student id"):
        read_roster(roster)
    # two submissions named alike: neither is graded (which one is the victim's cannot be told)
    a, b = tmp_path / "a" / "victim", tmp_path / "b" / "victim.zip"
    assert identities([a, b, tmp_path / "bob"], ["victim", "bob"]) == [
        ("victim", "2 submissions name victim: none of them is graded"),
        ("victim", "2 submissions name victim: none of them is graded"), ("bob", None)]
    assert identities([tmp_path / "mallory"], ["victim"])[0][1] == "mallory is not on the roster"
    assert identities([tmp_path / "x\n[99] y: 153"])[0][1].startswith("the name is not")


def test_names_and_messages_are_sanitised(tmp_path, capsys):
    forged = "x\n[99\u221599] mallory: 153\u2215153"     # a file name holds no '/'; '∕' looks alike
    (tmp_path / forged).mkdir()
    (tmp_path / "victim").mkdir()
    (tmp_path / "=HYPERLINK(1)").mkdir()
    out = tmp_path / "g.csv"
    grades = grade_all([tmp_path / forged, tmp_path / "victim", tmp_path / "=HYPERLINK(1)"], out,
                       cases=[], sandbox=False, progress=True, roster=["victim", "bob"])
    err = capsys.readouterr().err
    assert not any(line.startswith("[99") for line in err.splitlines()), err
    assert "\n" not in grades[0].student and all("\n" not in n for g in grades for n in g.notes)
    rows = list(csv.DictReader(out.open()))
    assert [r["student"] for r in rows][-1] == "bob" and rows[-1]["notes"] == "no submission"
    assert safe_text("a\u202eb\x1b[2Jc\r\n") == "a?b?[2Jc??"
    assert [csv_cell(v) for v in ("=1+1", "+1", "-1", "@A", "\tx", "ok", 3)] == \
        ["'=1+1", "'+1", "'-1", "'@A", "'\tx", "ok", 3]
    write_csv([Grade(student="=1+1", notes=["=HYPERLINK(0)"])], out)
    row = next(csv.DictReader(out.open()))
    assert row["student"] == "'=1+1" and row["notes"] == "'=HYPERLINK(0)"


# ----------------------------------------------------------------------------- a class at once
def test_grading_30_submissions_writes_every_row(small_cases, tmp_path, monkeypatch):
    """Two grading processes, 32 rows; each process's run closed when the job ends (its temporary
    folder gone: the processes make theirs in ``work``, the temporary folder given here, outside
    ``tmp_path`` whose parent a sandbox may not enter)."""
    work = Path(tempfile.mkdtemp(prefix="admit_grade_test_"))
    os.chmod(work, 0o755)
    monkeypatch.setattr(tempfile, "tempdir", str(work))
    try:
        _grade_30(small_cases, tmp_path, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _grade_30(small_cases, tmp_path, work):
    sol = solutions()
    kinds = {"right": sol, "stub": {k: stub_source(v) for k, v in sol.items()},
             "wrong": wrapped(sol, "return 0.0")}
    expected = {"right": small_max(small_cases), "stub": 0, "wrong": 0}
    subs = []
    for i in range(30):
        kind = sorted(kinds)[i % 3]
        subs.append((write(tmp_path / "subs" / f"student{i:02d}", kinds[kind]), kind))
    subs.append((tmp_path / "subs" / "ghost", "missing"))                   # not there
    (tmp_path / "subs" / "blank").mkdir()
    subs.append((tmp_path / "subs" / "blank", "empty"))                     # empty
    out = tmp_path / "grades.csv"
    grades = grade_all([d for d, _ in subs], out, cases=small_cases, jobs=2, progress=False, cgroup=CGROUP)
    assert [g.student for g in grades] == [d.name for d, _ in subs]
    rows = list(csv.DictReader(open(out, newline="")))
    assert list(rows[0]) == ["student", "score", "max", "per_exercise", "notes"]
    assert len(rows) == 32
    for row, (d, kind) in zip(rows, subs):
        assert row["student"] == d.name
        assert int(row["score"]) == expected.get(kind, 0), (kind, row)
        assert int(row["max"]) == small_max(small_cases)
        assert row["per_exercise"].count("=") == 3
    assert "no such submission" in rows[30]["notes"] and "empty" in rows[31]["notes"]
    details = json.loads(out.with_suffix(".json").read_text())
    assert len(details) == 32 and all(len(d["tests"]) > 0 for d in details)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]   # atomic writes
    assert sorted(p.name for p in work.iterdir()) == []


# ----------------------------------------------------------------------------- the CLI
def _cli(args, tmp_path, env=None, timeout=300):
    e = dict(os.environ)
    e.update(env or {})
    if args[:1] == ["grade"]:
        args = [*args, *NO_CGROUP]
    return subprocess.run([sys.executable, "-m", "admit_course.grading", *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout, env=e)


@needs_bwrap
@pytest.mark.parametrize("delay", [1.0, 3.0])
def test_cli_ctrl_c_is_one_line_and_130_and_leaves_nothing(tmp_path, delay):
    """A Ctrl-C while the grader starts (imports, the grading package, the sandbox's check) or
    grades: exit 130, one line on stderr, the run's temporary folder removed. Before: a traceback
    (status -2) in the imports, and one in an import lock's finalizer was lost: the grader went
    on and exited 0."""
    sol = solutions()
    sub = write(tmp_path / "student01", {"ex06_funnel.py": sol["ex06_funnel.py"]})
    work = Path(tempfile.mkdtemp(prefix="admit_grade_test_"))
    os.chmod(work, 0o755)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "admit_course.grading", "grade", str(sub), "--out",
                                 str(tmp_path / "g.csv"), *NO_CGROUP], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, cwd=ROOT, env=dict(os.environ, TMPDIR=str(work)))
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 130, err
        assert err.strip() == "interrupted (Ctrl-C)", err
        assert sorted(p.name for p in work.iterdir()) == []
    finally:
        shutil.rmtree(work, ignore_errors=True)


def test_cli_grade_and_errors(tmp_path, samples):
    (tmp_path / "blank").mkdir()
    link = write(tmp_path / "linked", {"ex08_push.py": solutions()["ex08_push.py"]})
    (link / "ex06_funnel.py").symlink_to("/dev/zero")
    out = tmp_path / "g.csv"
    args = ["grade", str(samples["all_correct"]), str(tmp_path / "nope"), str(tmp_path / "blank"),
            str(ROOT / "README.md"), str(link), "--out", str(out), "--public-only", "--timeout", "60"]
    if not HAVE_BWRAP:
        args.append("--no-sandbox")
    r = _cli(args, tmp_path)
    assert r.returncode == 1, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert any("nope: no such submission" in ln for ln in errors)
    assert any("blank: the submission folder is empty" in ln for ln in errors)
    assert any("README.md: not a submission folder or .zip" in ln for ln in errors)
    assert any("linked: ex06_funnel.py is a symbolic link" in ln for ln in errors)
    assert "[5/5]" in r.stderr
    rows = list(csv.DictReader(open(out)))
    assert [(x["student"], x["score"], x["max"]) for x in rows] == [
        ("all_correct", str(PUBLIC), str(PUBLIC)), ("nope", "0", str(PUBLIC)),
        ("blank", "0", str(PUBLIC)), ("README.md", "0", str(PUBLIC)),
        ("linked", str(_TABLE[SMALL_C]["public"]), str(PUBLIC))]


def test_cli_refuses_bad_arguments(tmp_path, samples):
    sub = str(samples["all_correct"])
    sb = [] if HAVE_BWRAP else ["--no-sandbox"]
    r = _cli(["grade", sub, "--out", str(tmp_path / "g.csv"), "--timeout", "0"], tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == "error: --timeout must be > 0 seconds, got 0"
    r = _cli(["grade", sub, "--out", str(tmp_path / "g.csv"), "--timeout", "-3"], tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == "error: --timeout must be > 0 seconds, got -3"
    ro = tmp_path / "ro"
    ro.mkdir()
    for out, what in ((tmp_path / "nodir" / "g.csv", "does not exist"), (ro, "is a folder"),
                      (Path("/proc/admit-grades.csv"), "cannot write in /proc")):
        r = _cli(["grade", sub, "--out", str(out), *sb], tmp_path)
        assert r.returncode == 2 and what in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 + (not HAVE_BWRAP), r.stderr
    # no bwrap on PATH: refused, unless --no-sandbox (then a loud warning)
    empty_bin = tmp_path / "bin"
    empty_bin.mkdir()
    env = {"PATH": str(empty_bin)}
    r = _cli(["grade", sub, "--out", str(tmp_path / "g.csv")], tmp_path, env=env)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "bubblewrap (bwrap) is not installed" in r.stderr and "--no-sandbox" in r.stderr
    stubs = str(samples["untouched_release"])
    r = _cli(["grade", stubs, "--out", str(tmp_path / "g.csv"), "--public-only", "--quiet",
              "--no-sandbox"], tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert "WARNING: grading WITHOUT a sandbox" in r.stderr
    # a bwrap that cannot create namespaces: one clear line
    import tempfile

    fakebin = Path(tempfile.mkdtemp(prefix="admit-fake-bwrap-"))   # reachable by the sandbox's user
    try:
        fakebin.chmod(0o755)
        fake = fakebin / "bwrap"
        fake.write_text("#!/bin/sh\necho 'bwrap: No permissions to creating new namespace' >&2\nexit 1\n")
        fake.chmod(0o755)
        r = _cli(["grade", sub, "--out", str(tmp_path / "g.csv")], tmp_path,
                 env={"PATH": f"{fakebin}:/usr/bin:/bin"})
    finally:
        shutil.rmtree(fakebin, ignore_errors=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "cannot create the sandbox (bwrap: No permissions to creating new namespace)" in r.stderr


def test_cli_points(capsys):
    from admit_course.grading.__main__ import main

    assert main(["points"]) == 0
    out = capsys.readouterr().out
    assert "total" in out and f" {PUBLIC} " in out and f" {FULL - PUBLIC}" in out


def test_unwritable_out_is_refused_before_grading(tmp_path, monkeypatch):
    from admit_course.grading import grader

    def deny(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(grader.tempfile, "mkstemp", deny)
    with pytest.raises(grader.GradingError, match="cannot write in .*Permission denied"):
        grader.check_writable(tmp_path / "g.csv")


# ----------------------------------------------------------------------------- codec, judge
def test_codec_round_trip():
    value = (np.array([1.0, np.nan, np.inf]), 2, np.float64(0.5), [np.arange(3)], None, True,
             {"a": np.eye(2)})
    back = roundtrip(value)
    assert np.isnan(back[0][1]) and back[0][2] == np.inf and back[1] == 2 and back[2] == 0.5
    assert back[3][0].dtype.kind == "i" and back[4] is None and back[5] is True
    np.testing.assert_array_equal(back[6]["a"], np.eye(2))
    assert isinstance(roundtrip(object()), Opaque)
    r = roundtrip(Raised.from_exception(ZeroDivisionError("x")))
    assert r.is_a("ArithmeticError") and r.msg == "x"
    assert isinstance(decode(encode(np.array(["a"]))), Opaque)
    assert len(roundtrip("x" * 10**6)) == 2000                        # strings are cut
    assert isinstance(roundtrip(np.zeros(3_000_000)), Opaque)          # too many numbers


def _nested(depth):
    x = [1]
    for _ in range(depth):
        x = [x]
    return x


def test_longdouble_and_float32_answers_are_numbers():
    assert roundtrip(np.longdouble(1.5)) == 1.5
    out = roundtrip(np.array([1.25, 2.5], dtype=np.longdouble))
    assert out.dtype == np.float64 and out.tolist() == [1.25, 2.5]
    assert roundtrip(np.float32(0.5)) == 0.5


def test_unwritable_tmpdir_is_named_as_such(monkeypatch, tmp_path):
    import tempfile

    from admit_course.grading.sandbox import SandboxError, preflight

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "missing"))
    with pytest.raises(SandboxError, match="TMPDIR") as info:
        preflight(cgroup=False)
    assert "namespaces" not in str(info.value)


def test_decode_never_raises_on_hostile_data():
    for data in ({"__nd__": [[1, 2], [3]]}, {"__nd__": "x"}, {"__raised__": 5},
                 {"__map__": [1]}, {"__sympy__": ["exec", "os.system('x')"]}, {"__sympy__": ["S"]},
                 {"__nd__": [10**30], "dtype": "i"}, _nested(40)):
        assert isinstance(decode(data), (Opaque, tuple))


def test_sympy_answers_travel_as_whitelisted_trees():
    import sympy as sp

    from admit_course.grading.symbolic import equal

    a = sp.Symbol("a", negative=True)
    q, r = sp.symbols("q r", positive=True)
    out = roundtrip((a + sp.sqrt(q / r), sp.Integer(3)))
    assert all(isinstance(x, SympyTree) for x in out)
    syms = {"a": {"negative": True}, "q": {"positive": True}, "r": {"positive": True}}
    pts = [dict(a=-1.0, q=2.0, r=3.0)]
    assert equal(out[0].tree, a + sp.sqrt(q) / sp.sqrt(r), syms, pts) == (True, "ok")
    assert not equal(out[0].tree, a + sp.sqrt(q), syms, pts)[0]
    assert isinstance(roundtrip(sp.Function("f")(a)), Opaque)        # not whitelisted
    assert isinstance(roundtrip(sp.sin(a)), Opaque)


def test_symbolic_checks_are_bounded_and_charged_to_the_submission():
    """Nested ^16 powers are refused by their degree; a check past the submission's clock fails
    that submission only and is not cached for the next one."""
    import sympy as sp

    from admit_course.grading import symbolic
    from admit_course.grading.symbolic import clock, degree_bound, equal, to_tree

    x = sp.Symbol("x", positive=True)
    nested = to_tree(sp.Pow(sp.Pow(sp.Pow(x + 1, 16, evaluate=False), 16, evaluate=False), 16,
                            evaluate=False))
    assert degree_bound(nested) == 4096
    syms, pts = {"x": {"positive": True}}, [dict(x=0.5)]
    t0 = time.monotonic()
    ok, msg = equal(nested, (x + 1) ** 4096, syms, pts)
    assert not ok and "degree 4096" in msg and time.monotonic() - t0 < 15
    honest = to_tree(x ** 2 + 2 * x + 1)
    with clock(time.monotonic() - 1):          # the submission's time is used up
        ok, msg = equal(honest, (x + 1) ** 2, syms, pts)
    assert not ok and "time" in msg
    assert equal(honest, (x + 1) ** 2, syms, pts) == (True, "ok")   # the next student: checked
    assert not any("time" in str(v) for v in symbolic._Service.CACHE.values())


_SERVICE_OF_A_THREAD = """
import gc, os, threading
from admit_course.grading import symbolic
pids = []
def check():
    service = symbolic._service()
    print(service.ask({"op": "evaluate"}, 60)[1])       # a malformed request: answered, the child started
    pids.append(service.proc.pid)
t = threading.Thread(target=check)
t.start(); t.join(); gc.collect()
try:
    os.kill(pids[0], 0)
    print("child", pids[0], "still there")
except ProcessLookupError:
    print("child gone")
"""


def test_the_symbolic_service_of_a_finished_thread_leaves_no_process_or_pipe():
    """Each grading thread has its own symbolic-check child. Before: when the thread ended, the
    child was left running (then a zombie) with its two pipes open until the grader exited:
    ``ResourceWarning: subprocess ... is still running`` and two unclosed files."""
    r = subprocess.run([sys.executable, "-W", "always::ResourceWarning", "-c", _SERVICE_OF_A_THREAD],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "child gone", r.stdout
    assert "ResourceWarning" not in r.stderr, r.stderr


_SERVICE_TIMED_OUT = """
import gc, subprocess, sys
from admit_course.grading import symbolic
class Silent(symbolic._Service):
    def _start(self):                                 # a child that reads the question, never answers
        return subprocess.Popen([sys.executable, "-c", "import sys, time; sys.stdin.readline(); time.sleep(60)"],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
service = Silent()
print(service.ask({"op": "evaluate"}, 0.5)[1])        # past its timeout: the child stopped
gc.collect()                                          # the stopped child's Popen collected
print("service kept", service.proc is None)
"""


def test_a_timed_out_symbolic_check_closes_the_stopped_childs_pipes():
    """A check past its timeout stops the child; its two pipes are closed then, not left to the
    garbage collector (``ResourceWarning: unclosed file`` for each)."""
    r = subprocess.run([sys.executable, "-W", "always::ResourceWarning", "-c", _SERVICE_TIMED_OUT],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["could not be checked within 0.5 s", "service kept True"], r.stdout
    assert "ResourceWarning" not in r.stderr, r.stderr


def test_judge_never_crashes_on_odd_outputs():
    c = Case("ex02_momentum.momentum_input", "t", 1,
             lambda: [dict(tau=np.ones(2), C=np.eye(2), qd=np.ones(2), G=np.zeros(2))],
             close(lambda tau, C, qd, G: tau + C.T @ qd - G))
    for out in ([Opaque("x", "y")], [(1.0, 2.0, 3.0)], [{"a": 1}], ["text"], [np.ones(3)],
                [Raised(("ValueError",), "no")], [], [np.array([np.nan, np.nan])]):
        ok, msg = judge(c, out)
        assert not ok and msg
    assert judge(c, [np.array([2.0, 2.0])]) == (True, "ok")
    r = Case("ex02_momentum.momentum_input", "r", 1, lambda: [dict(tau=1.0)],
             raises("ValueError", match="shape"))
    assert r.kind == "bad_input"
    assert judge(r, [Raised(("ValueError", "Exception"), "bad shape")]) == (True, "ok")
    assert not judge(r, [Raised(("TypeError",), "bad shape")])[0]
    assert not judge(r, [np.ones(2)])[0]


def test_check_prints_a_line_per_test(capsys):
    from admit_course.grading import check

    assert check("ex02_momentum.momentum_input") == (4, 4)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("PASS [2/2 pt] ex02_momentum.momentum_input")
    assert out[-1] == "ex02_momentum.momentum_input: 4/4 points"
    with pytest.raises(ValueError, match="no tests for exercise"):
        check("ex99_nothing")


def test_package_never_imports_an_exercise():
    bad = []
    for p in (ROOT / "admit_course").rglob("*.py"):
        rel = p.relative_to(ROOT / "admit_course")
        if rel.parts[0] in ("exercises", "grading"):
            continue
        text = p.read_text()
        if "admit_course.exercises" in text or "from .exercises" in text or \
                "from ..exercises" in text:
            bad.append(str(rel))
    assert not bad


def test_a_grading_process_that_ends_early_leaves_its_submissions_a_row():
    """``grade_all --jobs N`` forks N grading processes; one that dies mid-run (here: on its
    second submission) costs the submissions it held a row saying so, never the batch."""
    from admit_course.grading import grader as G

    class FakeRun:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        sandboxed = True

    def grade_one(run, i):
        if i == 1:
            os._exit(7)               # the process grading submission 1 dies
        return G.Grade(student=f"s{i}", score=i, max=9)

    names = [f"s{i}" for i in range(4)]
    lost = "its grading process ended before its grade reached the grader"
    got = dict(G._in_processes(1, 4, FakeRun, grade_one, 9, names))
    assert sorted(got) == [0, 1, 2, 3]
    for i in (1, 2, 3):                    # 0's grade may be lost with the process that sent it
        assert got[i].score == 0 and lost in got[i].notes[0], got[i]
    got = dict(G._in_processes(2, 4, FakeRun, grade_one, 9, names))
    assert sorted(got) == [0, 1, 2, 3] and lost in got[1].notes[0]
    assert all(got[i].score == i for i in range(4) if not got[i].notes)
