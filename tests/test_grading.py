"""Tests of the grader (issue 6): sample submissions, sandboxing, CSV, 30 submissions."""
import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from admit_course.grading.cases import Case, close, judge, load_cases, raises, run_inprocess
from admit_course.grading.codec import Opaque, Raised, decode, encode, roundtrip
from admit_course.grading.grader import find_exercise_files, grade_all, grade_submission
from admit_course.grading.registry import EXERCISES, points_table
from admit_course.grading.release import stub_source

ROOT = Path(__file__).resolve().parents[1]
SUBS = ROOT / "tests" / "submissions"
FULL = 104   # public 44 + hidden 60 points
#: expected score of each sample submission (see tests/submissions/README.md)
EXPECTED = {"all_correct": FULL, "one_wrong": FULL - 9, "untouched_release": 0,
            "monkeypatch": 0, "crashing": FULL - 10}


@pytest.fixture(scope="module")
def cases():
    return load_cases(hidden=True)


def test_point_table_covers_every_exercise(cases):
    table = points_table(cases)
    assert set(table) == set(EXERCISES)
    assert all(v["public"] > 0 and v["hidden"] > 0 for v in table.values())
    assert sum(v["public"] + v["hidden"] for v in table.values()) == FULL
    assert len({e.notebook for e in EXERCISES.values()}) == 8   # one or more per notebook 01-08


def test_reference_solutions_pass_every_case_in_process(cases):
    for c in cases:
        assert run_inprocess(c) == (True, "ok"), c.id


@pytest.fixture(scope="module")
def graded(cases):
    """Each sample submission graded once (the tests below read the grades)."""
    return {name: grade_submission(SUBS / name, cases, timeout=5.0) for name in EXPECTED}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_sample_submission_scores(graded, name):
    g = graded[name]
    assert g.max == FULL
    assert g.score == EXPECTED[name], (g.score, g.notes,
                                       [t for t in g.tests if t["points"] < t["max"]][:3])


def test_crashing_submission_keeps_the_other_exercises(graded):
    g = graded["crashing"]
    assert g.per_exercise["ex02_momentum.momentum_input"][0] == 0
    assert any("worker crashed" in n for n in g.notes)
    assert g.per_exercise["ex08_metrics.error_metrics"] == [10, 10]
    assert g.per_exercise["ex01_angles.plane_angle"] == [7, 7]   # [0, 2 pi) answers accepted


def test_infinite_loop_is_killed_within_the_timeout(cases):
    g = grade_submission(SUBS / "infinite_loop", cases, timeout=0.3)
    assert g.score == 0 and g.max == FULL
    assert sum("timeout after 0.3 s" in n for n in g.notes) == len(EXERCISES)


def test_monkeypatching_numpy_and_math_changes_no_verdict(graded):
    text = (SUBS / "monkeypatch" / "ex01_angles.py").read_text()
    assert "numpy.allclose = " in text and "math.isclose = " in text
    g = graded["monkeypatch"]
    assert g.score == 0 and all(t["points"] == 0 for t in g.tests)
    # the grader's own numpy and math are untouched
    assert not np.allclose(0.0, 1.0) and not math.isclose(0.0, 1.0)


def test_untouched_release_sample_is_the_current_stub():
    for f in sorted((ROOT / "admit_course" / "exercises").glob("ex*.py")):
        assert (SUBS / "untouched_release" / f.name).read_text() == stub_source(f.read_text()), f.name


def test_missing_file_is_graded_as_a_stub_not_the_solution(cases, tmp_path):
    sub = tmp_path / "partial"
    sub.mkdir()
    shutil.copy(SUBS / "all_correct" / "ex02_momentum.py", sub)
    g = grade_submission(sub, cases, timeout=5.0)
    assert g.score == g.per_exercise["ex02_momentum.momentum_input"][0] == 10
    assert any("missing ex01_angles.py" in n for n in g.notes)


def test_release_tree_is_a_submission_worth_zero(cases, tmp_path):
    from admit_course.grading.release import build_release

    dest = build_release(tmp_path / "release")
    assert set(find_exercise_files(dest)) == {e.module + ".py" for e in EXERCISES.values()}
    assert grade_submission(dest, cases, timeout=5.0).score == 0


def test_grading_30_submissions_writes_every_row(tmp_path):
    kinds = sorted(EXPECTED)
    subs = []
    for i in range(30):
        kind = kinds[i % len(kinds)]
        d = tmp_path / "subs" / f"student{i:02d}"
        shutil.copytree(SUBS / kind, d)
        subs.append((d, kind))
    out = tmp_path / "grades.csv"
    grades = grade_all([d for d, _ in subs], out, timeout=5.0, jobs=2, progress=False)
    assert [g.student for g in grades] == [d.name for d, _ in subs]
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["student", "score", "max", "per_exercise", "notes"]
    assert len(rows) == 30
    for row, (d, kind) in zip(rows, subs):
        assert row["student"] == d.name
        assert int(row["score"]) == EXPECTED[kind], (kind, row)
        assert int(row["max"]) == FULL
        assert row["per_exercise"].count("=") == len(EXERCISES)
    details = json.loads(out.with_suffix(".json").read_text())
    assert len(details) == 30 and all(len(d["tests"]) > 0 for d in details)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]   # atomic writes


def test_cli_grade_and_points(tmp_path):
    out = tmp_path / "g.csv"
    r = subprocess.run([sys.executable, "-m", "admit_course.grading", "grade",
                        str(SUBS / "all_correct"), str(SUBS / "untouched_release"),
                        "--out", str(out), "--public-only", "--timeout", "5"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "[2/2]" in r.stderr
    rows = list(csv.DictReader(open(out)))
    assert [(x["student"], x["score"], x["max"]) for x in rows] == [
        ("all_correct", "44", "44"), ("untouched_release", "0", "44")]


def test_cli_errors_and_points(tmp_path, capsys):
    from admit_course.grading.__main__ import main

    assert main(["grade", str(tmp_path / "nope"), "--out", str(tmp_path / "g.csv")]) == 2
    assert "not a submission folder or .zip" in capsys.readouterr().err
    assert main(["points"]) == 0
    out = capsys.readouterr().out
    assert "total" in out and " 44 " in out and " 60" in out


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


def test_judge_never_crashes_on_odd_outputs():
    c = Case("ex02_momentum.momentum_input", "t", 1,
             lambda: [dict(tau=np.ones(2), C=np.eye(2), qd=np.ones(2), G=np.zeros(2))],
             close(lambda tau, C, qd, G: tau + C.T @ qd - G))
    for out in ([Opaque("x", "y")], [(1.0, 2.0, 3.0)], [{"a": 1}], ["text"], [np.ones(3)],
                [Raised(("ValueError",), "no")], []):
        ok, msg = judge(c, out)
        assert not ok and msg
    assert judge(c, [np.array([2.0, 2.0])]) == (True, "ok")
    r = Case("ex02_momentum.momentum_input", "r", 1, lambda: [dict(tau=1.0)],
             raises("ValueError", match="shape"))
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


def test_syntax_error_and_prints_are_contained(cases, tmp_path):
    sub = tmp_path / "messy"
    sub.mkdir()
    (sub / "ex02_momentum.py").write_text("def momentum_input(tau, C, qd, G:\n    pass\n")
    text = (SUBS / "all_correct" / "ex07_controller.py").read_text()
    (sub / "ex07_controller.py").write_text(
        "import os, sys\nprint('noise on stdout')\nos.write(1, b'{\"event\": \"done\"}\\n')\n" + text)
    g = grade_submission(sub, cases, timeout=5.0)
    assert any("import failed: SyntaxError" in n for n in g.notes)
    assert g.per_exercise["ex02_momentum.momentum_input"][0] == 0
    assert g.per_exercise["ex07_controller.desired_velocity"] == [8, 8]
    assert g.score == 8


def test_zip_submission(cases, tmp_path):
    import zipfile

    archive = tmp_path / "bob.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.write(SUBS / "all_correct" / "ex07_controller.py", "bob/admit_course/exercises/ex07_controller.py")
        zf.writestr("../../evil/ex02_momentum.py", "import os\nos._exit(1)\n")   # flattened, contained
    g = grade_submission(archive, cases, timeout=5.0)
    assert g.student == "bob"
    assert g.per_exercise["ex07_controller.desired_velocity"] == [8, 8]
    assert not (tmp_path.parent / "evil").exists()
