"""Exercises' checks, the student release and the instructor's grader.

- :func:`check` — run an exercise's public tests in a notebook, one line per test with points.
- ``python -m admit_course.grading release DEST`` — the student release.
- ``python -m admit_course.grading grade SUBMISSION... --out grades.csv`` — the grader (each
  submission in its own bubblewrap sandbox, :mod:`.sandbox`).
- ``python -m admit_course.grading points`` — the point table.

See ``docs/instructors.md``.
"""
try:
    from .check import ExerciseCheckFailed, check
except KeyboardInterrupt:
    import sys as _sys

    if _sys.argv[:1] != ["-m"]:   # a library user's import: their Ctrl-C
        raise
    import os as _os              # `python -m admit_course.grading` starting: one line, exit 130

    print("interrupted (Ctrl-C)", file=_sys.stderr, flush=True)
    _os._exit(130)

__all__ = ["check", "ExerciseCheckFailed"]
