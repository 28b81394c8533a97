"""Exercises' checks, the student release and the instructor's grader.

- :func:`check` — run an exercise's public tests in a notebook, one line per test with points.
- ``python -m admit_course.grading release DEST`` — the student release.
- ``python -m admit_course.grading grade SUBMISSION... --out grades.csv`` — the grader (each
  submission in its own bubblewrap sandbox, :mod:`.sandbox`).
- ``python -m admit_course.grading points`` — the point table.

See ``docs/instructors.md``.
"""
from .check import ExerciseCheckFailed, check

__all__ = ["check", "ExerciseCheckFailed"]
