"""Exercises' checks, the student release and the instructor's grader.

- :func:`check` — run an exercise's public tests in a notebook, one line per test with points.
- ``python -m admit_course.grading release DEST`` — the student release.
- ``python -m admit_course.grading grade SUBMISSION... --out grades.csv`` — the grader (each
  submission in its own bubblewrap sandbox, :mod:`.sandbox`).
- ``python -m admit_course.grading points`` — the point table.

See ``docs/instructors.md``.
"""
from admit_course import _interrupted_while_starting

try:
    from .check import ExerciseCheckFailed, check
except KeyboardInterrupt:   # `python -m admit_course.grading` starting: one line, exit 130
    _interrupted_while_starting()

__all__ = ["check", "ExerciseCheckFailed"]
