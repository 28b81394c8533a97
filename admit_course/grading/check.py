"""``check(exercise)``: run an exercise's public tests in a notebook, a line per test."""
from __future__ import annotations

from pathlib import Path

from .cases import GATE_NOTE, load_cases, run_inprocess, score

__all__ = ["check", "ExerciseCheckFailed"]


class ExerciseCheckFailed(AssertionError):
    """Some public test of the exercise failed (the message lists which)."""


def check(exercise: str, root: str | Path | None = None, *, quiet: bool = False) -> tuple[int, int]:
    """Run the public tests of ``exercise`` and print one line per test with its points.

    Parameters
    ----------
    exercise : str
        ``"ex01_angles.vector_angle"`` (one function) or ``"ex01_angles"`` (a module).
    root : path, optional
        Repository root holding ``tests/exercises``; default the installed course.

    Returns
    -------
    (score, max) : tuple of int

    Raises
    ------
    NotImplementedError
        If the exercise is still a stub (after printing the table).
    ExerciseCheckFailed
        If any test failed (after printing the table), so a notebook cell shows it.
    """
    cases = load_cases(root, hidden=False, exercise=exercise)
    not_done = failed = 0
    results = {}
    for case in cases:
        try:
            passed, msg = run_inprocess(case)
        except NotImplementedError as exc:
            passed, msg = False, f"not implemented yet ({exc})"
            not_done += 1
        failed += not passed
        results[case.id] = (passed, msg)
    points = score(cases, {cid: r[0] for cid, r in results.items()})
    got_total = sum(points.values())
    total = sum(c.points for c in cases)
    if not quiet:
        for case in cases:
            passed, msg = results[case.id]
            got = points[case.id]
            line = f"{'PASS' if passed else 'FAIL'} [{got}/{case.points} pt] {case.exercise}: {case.name}"
            if not passed:
                line += f"\n      {msg}"
            elif got < case.points:
                line += f"\n      {GATE_NOTE}"
            print(line)
        print(f"{exercise}: {got_total}/{total} points")
    if not_done:
        raise NotImplementedError(f"{exercise}: {not_done} test(s) call an unimplemented stub")
    if failed:
        raise ExerciseCheckFailed(f"{exercise}: {failed} of {len(cases)} public tests failed")
    return got_total, total
