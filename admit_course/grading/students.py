"""Whose exercise this is: the student id and the numbers drawn from it.

Every graded exercise draws its parameters (a plant, a specification, a recording segment) from
the student's id, so two students' answers differ and a copied answer is wrong for the other
student. The id is read, in this order, from

1. :func:`set_student` (a notebook's first exercise cell: ``set_student("jdoe")``),
2. the environment variable ``ADMIT_STUDENT_ID``,
3. the file ``student_id.txt`` (its first line) in the current folder or the course's root,

and is ``"demo"`` when none is set (the course's own executed notebooks use it).

:func:`student_rng` is the one random generator of a student's problem: seeded with a SHA-256
of ``"<id>:<exercise>:<salt>"``, so the same id always gives the same numbers, on every machine,
and another id or another exercise gives unrelated ones.
"""
from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_ID", "ENV_VAR", "student_id", "set_student", "student_seed", "student_rng"]

DEFAULT_ID = "demo"
ENV_VAR = "ADMIT_STUDENT_ID"
ID_FILE = "student_id.txt"
_ID_RE = re.compile(r"^[A-Za-z0-9._-]{1,64}$")
_state: dict[str, str | None] = {"id": None}


def _valid(sid: str, source: str) -> str:
    sid = str(sid).strip()
    if not _ID_RE.match(sid):
        raise ValueError(f"student id from {source} must be 1-64 letters, digits, '.', '_' or '-', "
                         f"got {sid!r}")
    return sid


def set_student(sid: str | None) -> str:
    """Use ``sid`` as the student id in this process (``None``: back to the default lookup)."""
    _state["id"] = None if sid is None else _valid(sid, "set_student")
    return student_id()


def student_id() -> str:
    """The current student id (module docstring for where it comes from)."""
    if _state["id"] is not None:
        return _state["id"]
    env = os.environ.get(ENV_VAR, "").strip()
    if env:
        return _valid(env, ENV_VAR)
    root = Path(__file__).resolve().parents[2]
    for folder in (Path.cwd(), root):
        f = folder / ID_FILE
        if f.is_file():
            lines = f.read_text().strip().splitlines()
            if lines:
                return _valid(lines[0], str(f))
    return DEFAULT_ID


def student_seed(exercise: str, salt: str = "", sid: str | None = None) -> int:
    """A 64-bit seed from ``"<id>:<exercise>:<salt>"`` (SHA-256)."""
    sid = student_id() if sid is None else _valid(sid, "student_seed")
    digest = hashlib.sha256(f"{sid}:{exercise}:{salt}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def student_rng(exercise: str, salt: str = "", sid: str | None = None) -> np.random.Generator:
    """The random generator of one student's problem in ``exercise``."""
    return np.random.default_rng(student_seed(exercise, salt, sid))
