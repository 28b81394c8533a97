#!/usr/bin/env python
"""How often a classmate's answers pass: per graded exercise, over ordered pairs of student ids.

Usage::

    python tools/copied_answers.py --students 15 --out copied.json [exercise ...]

For ``N`` ids (``s0`` … ``s{N-1}``) the reference solution is run under each id; then, for every
ordered pair ``(i, j)``, ``i != j``, student ``j`` hands in ``i``'s answers, judged on ``j``'s
cases (public and hidden). Printed per exercise, and saved as JSON: the number of pairs in which
the copied answers score at least half of the exercise's points, and in which they score all.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from admit_course.grading.cases import (call_all, case_inputs, exercise_function, judge,  # noqa: E402
                                        load_cases, score)
from admit_course.grading.codec import decode  # noqa: E402
from admit_course.grading.guard import delegation_guard  # noqa: E402
from admit_course.grading.registry import EXERCISES  # noqa: E402
from admit_course.grading.students import set_student  # noqa: E402


def answers(cases, sid):
    set_student(sid)
    try:
        out = []
        for c in cases:
            with delegation_guard(c.exercise):
                out.append(call_all(exercise_function(c.exercise), case_inputs(c), c.driver))
        return out
    finally:
        set_student(None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("exercises", nargs="*", help="graded exercise ids (default: all)")
    ap.add_argument("--students", type=int, default=15)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    unknown = [e for e in args.exercises if e not in EXERCISES]
    if unknown:
        ap.error(f"not graded exercises: {unknown}")
    ids = [f"s{k}" for k in range(args.students)]
    result = {"students": ids, "exercises": {}}
    for eid in args.exercises or list(EXERCISES):
        cases = [c for c in load_cases(hidden=True) if c.exercise == eid]
        total = sum(c.points for c in cases)
        ans = {sid: answers(cases, sid) for sid in ids}
        half = full = own_full = 0
        for j in ids:
            set_student(j)
            try:
                own = {c.id: judge(c, [decode(o) for o in ans[j][k]])[0] for k, c in enumerate(cases)}
                own_full += sum(score(cases, own).values()) == total
                for i in ids:
                    if i == j:
                        continue
                    got = {c.id: judge(c, [decode(o) for o in ans[i][k]])[0] for k, c in enumerate(cases)}
                    pts = sum(score(cases, got).values())
                    half += pts >= total / 2
                    full += pts == total
            finally:
                set_student(None)
        pairs = len(ids) * (len(ids) - 1)
        row = {"points": total, "pairs": pairs, "copied_at_least_half": half, "copied_full": full,
               "own_full": own_full}
        result["exercises"][eid] = row
        print(f"{eid}: {half} of {pairs} copied answers score >= half ({100 * half / pairs:.1f} %), "
              f"{full} score all; own answers full marks for {own_full} of {len(ids)}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
