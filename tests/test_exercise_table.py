"""The exercise table and the per-student problems.

- ``python -m admit_course.grading --list``: at least 14 graded exercises over notebooks 01–10,
  at least 10 of them thinking ones (tune, diagnose, derive, design, identify, predict) carrying
  at least 70 % of the points, each with its check cell in its notebook, inside the section that
  teaches its idea (``tools/append_exercises.py``'s ``ANCHORS``; notebook 09's one is placed by
  its own author);
- every graded exercise draws its problem from the student id: two ids give different inputs
  and different right answers, and the answers right for one id score less than half of the
  exercise's points for the other (:data:`SAME_FOR_EVERYONE` lists, with the reason, the ones
  that do not, so the report says it).
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from admit_course.grading.__main__ import exercise_table, main
from admit_course.grading.cases import (call_all, case_inputs, exercise_function, full_inputs,
                                        judge, load_cases, score)
from admit_course.grading.codec import decode
from admit_course.grading.guard import delegation_guard
from admit_course.grading.registry import EXERCISES
from admit_course.grading.students import set_student

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

#: graded exercises whose answer is the same for every student, and why (none)
SAME_FOR_EVERYONE: dict[str, str] = {}


def test_table_totals(capsys):
    assert main(["--list"]) == 0
    out = capsys.readouterr().out
    rows, tot = exercise_table()
    assert tot["graded"] >= 14 and tot["thinking"] >= 10, tot
    assert tot["thinking_share_pct"] >= 70.0, tot
    assert f"graded: {tot['graded']} (thinking: {tot['thinking']})" in out
    for r in rows:
        assert r["exercise"] in out
        if r["graded"]:
            assert r["cell"] >= 0, f"{r['exercise']} has no check cell in notebook {r['notebook']}"


def test_each_exercise_sits_in_the_section_of_its_idea():
    import append_exercises as A

    rows, _ = exercise_table()
    for r in rows:
        if r["notebook"] in ("09", "10"):
            continue
        anchor = A.ANCHORS[r["exercise"]]
        cells = json.loads((ROOT / "notebooks" / r["file"]).read_text())["cells"]
        heading = [i for i, c in enumerate(cells) if c["cell_type"] == "markdown"
                   and any(l.startswith(anchor) for l in "".join(c["source"]).splitlines())]
        assert heading, (r["exercise"], anchor)
        nxt = [i for i, c in enumerate(cells) if i > heading[0] and c["cell_type"] == "markdown"
               and "".join(c["source"]).lstrip().startswith(("# ", "## "))]
        end = nxt[0] if nxt else len(cells)
        assert heading[0] < r["cell"] < end, (r["exercise"], heading[0], r["cell"], end)


def _answers(cases, sid):
    """Per case, the reference solution's encoded outputs for student ``sid``."""
    set_student(sid)
    try:
        out = []
        for c in cases:
            fn = exercise_function(c.exercise)
            with delegation_guard(c.exercise):
                out.append(call_all(fn, case_inputs(c), c.driver))
        return out, [full_inputs(c) for c in cases]
    finally:
        set_student(None)


def _fingerprint(inputs) -> str:
    from admit_course.grading.codec import encode
    return json.dumps([[{k: encode(v) for k, v in kw.items()} for kw in case] for case in inputs],
                      sort_keys=True, allow_nan=True)


@pytest.fixture(scope="module")
def two_students():
    cases = load_cases(hidden=True)
    return cases, _answers(cases, "alice"), _answers(cases, "bob")


@pytest.mark.parametrize("exercise", list(EXERCISES))
def test_two_ids_differ_and_a_copied_answer_fails(exercise, two_students):
    cases, (out_a, in_a), (out_b, in_b) = two_students
    idx = [i for i, c in enumerate(cases) if c.exercise == exercise]
    mine = [cases[i] for i in idx]
    if exercise in SAME_FOR_EVERYONE:
        pytest.skip(SAME_FOR_EVERYONE[exercise])
    assert _fingerprint([in_a[i] for i in idx]) != _fingerprint([in_b[i] for i in idx]), \
        f"{exercise}: alice and bob get the same problem"
    assert json.dumps([out_a[i] for i in idx]) != json.dumps([out_b[i] for i in idx]), \
        f"{exercise}: alice and bob have the same right answers"
    # bob hands in alice's answers
    set_student("bob")
    try:
        passed = {}
        for i in idx:
            ok, _ = judge(cases[i], [decode(o) for o in out_a[i]])
            passed[cases[i].id] = ok
        got = sum(score(mine, passed).values())
        right = {cases[i].id: judge(cases[i], [decode(o) for o in out_b[i]])[0] for i in idx}
        full = sum(score(mine, right).values())
    finally:
        set_student(None)
    total = sum(c.points for c in mine)
    assert full == total, f"{exercise}: bob's own reference answers score {full}/{total}"
    assert got < total / 2, f"{exercise}: alice's answers score {got}/{total} for bob"


def test_set_student_and_seed_checks():
    from admit_course.grading.problems import problem
    from admit_course.grading.students import student_id, student_seed

    assert student_seed("ex04_push.peak_bend", sid="alice") != student_seed("ex04_push.peak_bend", sid="bob")
    assert problem("ex04_push.peak_bend", sid="alice") == problem("ex04_push.peak_bend", sid="alice")
    with pytest.raises(ValueError, match="student id"):
        set_student("no spaces allowed")
    set_student("carol")
    try:
        assert student_id() == "carol"
    finally:
        set_student(None)
    with pytest.raises(ValueError, match="no drawn problem"):
        problem("ex01_angles.vector_angle")


def test_instructors_guide_table_is_the_commands():
    """docs/instructors.md's table lists every exercise with the notebook, cell and kind of --list."""
    text = (ROOT / "docs" / "instructors.md").read_text()
    rows, tot = exercise_table()
    for r in rows:
        assert f"| `{r['exercise']}` | {r['notebook']}, {r['cell']} | {r['kind']} |" in text, r["exercise"]
    assert f"{tot['graded']} graded, {tot['thinking']} thinking" in text
