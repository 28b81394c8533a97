"""While an exercise runs in-process, the package's own implementation of it is a stub.

``with delegation_guard("ex01_angles.vector_angle"): ...`` replaces, for the duration of the
block, the code of every function :data:`~admit_course.grading.registry.PACKAGE_REFERENCES`
lists for that exercise by a ``raise NotImplementedError`` naming it. The function objects stay
the same (their ``__code__`` is swapped), so a reference the student's module imported under
another name, or reached through a class, is stubbed too. The grader's sandbox does the same in
source (its copy of the package has those bodies removed), so ``check(...)`` in a notebook and
the grade agree: delegating to the package earns nothing.

Used by :func:`admit_course.grading.cases.run_inprocess` (the public tests, ``check``).
"""
from __future__ import annotations

import contextlib
import importlib
import types

from .registry import PACKAGE_REFERENCES, WARMUP_REFERENCES

__all__ = ["delegation_guard", "resolve", "stub_message"]


def stub_message(reference: str, exercise: str) -> str:
    mod, qual = reference.split(":")
    return (f"{mod}.{qual} is the course's own implementation of exercise {exercise}: "
            "it is not available to the exercise (write the exercise yourself)")


def resolve(reference: str):
    """The function object named by ``"module:qualname"`` (a method's underlying function)."""
    mod_name, qual = reference.split(":")
    obj = importlib.import_module(mod_name)
    for part in qual.split("."):
        obj = obj.__dict__[part] if isinstance(obj, type) else getattr(obj, part)
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    return obj


def _stub_code(message: str) -> types.CodeType:
    ns: dict = {}
    exec(f"def _stub(*args, **kwargs):\n    raise NotImplementedError({message!r})\n", ns)
    return ns["_stub"].__code__


@contextlib.contextmanager
def delegation_guard(exercise: str):
    swapped = []
    try:
        for ref in PACKAGE_REFERENCES.get(exercise, WARMUP_REFERENCES.get(exercise, ())):
            try:
                fn = resolve(ref)
            except Exception:  # a module that cannot load here cannot be delegated to either
                continue
            code = getattr(fn, "__code__", None)
            if not isinstance(code, types.CodeType) or code.co_freevars:
                continue
            fn.__code__ = _stub_code(stub_message(ref, exercise))
            swapped.append((fn, code))
        yield
    finally:
        for fn, code in reversed(swapped):
            fn.__code__ = code
