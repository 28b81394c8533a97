"""Outputs and inputs as data: a small JSON codec shared by the grader and its workers.

A student's function runs in a worker process; what it returns is turned into plain JSON
(:func:`encode`) and read back (:func:`decode`) in the grader's process, where the
comparison happens. The in-notebook ``check(...)`` and the public pytest tests send every
output through the same round trip, so all three give the same verdict.

Encoding: ``None``, ``bool``, ``int``, ``float`` (NaN and ±inf allowed) and ``str`` (cut to
:data:`MAX_STR` characters) as themselves; numpy scalars as Python numbers; arrays as
``{"__nd__": nested list, "dtype": str}``; tuples and lists as lists; dicts with ``str`` keys
as ``{"__map__": {...}}``; a sympy expression as ``{"__sympy__": tree}`` (a tree of
whitelisted node kinds, :mod:`admit_course.grading.symbolic`); anything else as
``{"__repr__": repr(value)[:200], "type": type name}`` (it never compares equal to a number).
An exception is recorded as :class:`Raised` (``{"__raised__": [type names of the MRO], "msg": str}``);
an output too large to send as ``{"__oversize__": size}``.

:func:`decode` never trusts its input: whatever a worker sent (nesting, sizes, types) comes
back as data or as an :class:`Opaque` value, never as an exception.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Raised", "Opaque", "SympyTree", "encode", "decode", "data_only", "dumps", "loads",
           "roundtrip",
           "MAX_STR", "MAX_ELEMENTS"]

#: longest string an output keeps (characters)
MAX_STR = 2000
#: most numbers one output may hold (an array, or the numbers of a nested list)
MAX_ELEMENTS = 2_000_000
#: deepest nesting of lists / maps an output may have
MAX_DEPTH = 20
#: most nodes of a sympy expression
MAX_SYMPY_NODES = 5000


@dataclass(frozen=True)
class Raised:
    """A call that raised: the exception's class names (its MRO, most derived first)."""

    types: tuple[str, ...]
    msg: str

    @classmethod
    def from_exception(cls, exc: BaseException) -> "Raised":
        try:
            names = tuple(str(k.__name__)[:100] for k in type(exc).__mro__)[:20]
        except Exception:  # a hostile class
            names = ("Exception",)
        try:
            msg = str(exc)[:500]
        except Exception:  # a hostile __str__
            msg = "<unprintable message>"
        return cls(names, msg)

    def is_a(self, name: str) -> bool:
        return name in self.types

    def __str__(self) -> str:
        return f"raised {self.types[0] if self.types else '?'}: {self.msg}"


@dataclass(frozen=True)
class Opaque:
    """A returned object the codec cannot represent (compared as a wrong answer)."""

    type: str
    repr: str

    def __str__(self) -> str:
        return f"returned an unsupported {self.type} ({self.repr})"


@dataclass(frozen=True)
class SympyTree:
    """A sympy expression as data: the JSON text of its tree (see :mod:`.symbolic`).

    Never turned back into sympy by :func:`decode`; the comparisons that need sympy rebuild
    it from whitelisted node kinds, with bounded sizes, where a runaway can be stopped.
    """

    text: str

    @property
    def tree(self):
        return json.loads(self.text)

    def __str__(self) -> str:
        return f"a sympy expression ({len(self.text)} characters of tree)"


class _TooBig(Exception):
    pass


def _repr(value: Any) -> str:
    try:
        return repr(value)[:200]
    except Exception:  # a hostile __repr__
        return "<unrepresentable>"


def _type_name(value: Any) -> str:
    try:
        return str(type(value).__name__)[:100]
    except Exception:
        return "?"


def _sympy_encode(value: Any):
    """The tree of a sympy expression, or None if ``value`` is not one."""
    import sys

    sympy = sys.modules.get("sympy")
    if sympy is None or not isinstance(value, sympy.Basic):
        return None
    from .symbolic import to_tree

    return to_tree(value, max_nodes=MAX_SYMPY_NODES)


def encode(value: Any, _depth: int = 0, _budget: list | None = None) -> Any:
    """``value`` as JSON-compatible data (see the module docstring)."""
    budget = [MAX_ELEMENTS] if _budget is None else _budget
    try:
        return _encode(value, _depth, budget)
    except _TooBig:
        if _depth:
            raise
        return {"__oversize__": "more than %d numbers" % MAX_ELEMENTS}
    except RecursionError:
        if _depth:
            raise
        return {"__repr__": "<too deep>", "type": _type_name(value)}


def _spend(budget: list, n: int) -> None:
    budget[0] -= n
    if budget[0] < 0:
        raise _TooBig


def _encode(value: Any, depth: int, budget: list) -> Any:
    if depth > MAX_DEPTH:
        return {"__repr__": "<too deep>", "type": _type_name(value)}
    if isinstance(value, Raised):
        return {"__raised__": list(value.types), "msg": value.msg}
    if type(value) is SympyTree:
        return {"__sympy__": value.tree}
    if type(value) is Opaque:
        return {"__repr__": value.repr, "type": value.type}
    if value is None or type(value) is bool:
        return value
    if type(value) is str:
        return value[:MAX_STR]
    if type(value) is int:
        return value if -2**63 <= value < 2**63 else float(value)
    if type(value) is float:
        return value
    if isinstance(value, np.generic):
        if isinstance(value, np.floating):      # np.longdouble's item() is itself
            return float(value)
        if isinstance(value, (np.bool_, np.integer)):
            return _encode(value.item(), depth + 1, budget)
        return {"__repr__": _repr(value), "type": _type_name(value)}
    if type(value) is np.ndarray:
        if value.dtype.kind in "biuf":
            _spend(budget, int(value.size))
            kind = value.dtype.kind
            if kind == "u":
                value = value.astype(np.float64) if value.dtype.itemsize >= 8 else value.astype(np.int64)
                kind = value.dtype.kind
            elif kind == "f" and value.dtype != np.float64:   # float16/32, longdouble
                value = value.astype(np.float64)
            return {"__nd__": value.tolist(), "dtype": kind}
        return {"__repr__": _repr(value), "type": f"ndarray[{value.dtype}]"}
    if type(value) in (tuple, list):
        _spend(budget, 1)
        return [_encode(v, depth + 1, budget) for v in value]
    if type(value) is dict and all(type(k) is str for k in value):
        _spend(budget, 1)
        return {"__map__": {k[:200]: _encode(v, depth + 1, budget) for k, v in value.items()}}
    try:
        tree = _sympy_encode(value)
    except Exception as exc:  # an unsupported node, or too large
        return {"__repr__": f"sympy expression not accepted: {exc}"[:200], "type": _type_name(value)}
    if tree is not None:
        return {"__sympy__": tree}
    return {"__repr__": _repr(value), "type": _type_name(value)}


def decode(data: Any) -> Any:
    """Inverse of :func:`encode`: arrays come back as float/int/bool ndarrays.

    Malformed data (anything a hostile worker could send) decodes to :class:`Opaque`.
    """
    try:
        return _decode(data, 0)
    except (RecursionError, MemoryError, OverflowError, ValueError, TypeError):
        return Opaque("malformed output", "the worker sent data the codec cannot read")


def _decode(data: Any, depth: int) -> Any:
    if depth > MAX_DEPTH + 2:
        return Opaque("nesting", "too deep")
    if isinstance(data, list):
        return tuple(_decode(v, depth + 1) for v in data)
    if isinstance(data, dict):
        if "__nd__" in data:
            kind = data.get("dtype", "f")
            dtype = {"b": bool, "i": np.int64}.get(kind, float)
            arr = np.array(data["__nd__"], dtype=dtype)
            if arr.size > MAX_ELEMENTS:
                return Opaque("oversize", f"an array of {arr.size} numbers")
            return arr
        if "__raised__" in data:
            types = data["__raised__"]
            if not isinstance(types, list) or not all(isinstance(t, str) for t in types):
                return Opaque("malformed exception", "")
            return Raised(tuple(t[:100] for t in types[:20]), str(data.get("msg", ""))[:500])
        if "__map__" in data:
            m = data["__map__"]
            if not isinstance(m, dict):
                return Opaque("malformed map", "")
            return {str(k)[:200]: _decode(v, depth + 1) for k, v in m.items()}
        if "__sympy__" in data:
            from .symbolic import check_tree

            tree = data["__sympy__"]
            problem = check_tree(tree, max_nodes=MAX_SYMPY_NODES)
            if problem:
                return Opaque("sympy expression", problem)
            return SympyTree(json.dumps(tree, separators=(",", ":")))
        if "__oversize__" in data:
            return Opaque("oversize", str(data.get("__oversize__"))[:100])
        return Opaque(str(data.get("type", "?"))[:100], str(data.get("__repr__", ""))[:200])
    if isinstance(data, str):
        return data[:MAX_STR]
    if isinstance(data, bool) or data is None:
        return data
    if isinstance(data, int):
        return data if -2**63 <= data < 2**63 else float(data)
    if isinstance(data, float):
        return data
    return Opaque(type(data).__name__, "")


def dumps(value: Any) -> str:
    return json.dumps(encode(value), allow_nan=True)


def loads(text: str) -> Any:
    return decode(json.loads(text))


def roundtrip(value: Any) -> Any:
    """``decode(encode(value))`` through JSON text, as the grader sees it."""
    return loads(dumps(value))


def data_only(value: Any) -> Any:
    """A decoded worker reply reduced to what a verdict may use and nothing a student could
    write a message in: numbers, booleans, ``None``, arrays, tuples of them, a sympy tree of
    whitelisted nodes, an exception's type names (its message dropped); a string, a map or an
    unsupported object become an :class:`Opaque` with no text."""
    if value is None or isinstance(value, (bool, int, float, np.ndarray, SympyTree)):
        return value
    if isinstance(value, tuple):
        return tuple(data_only(v) for v in value)
    if isinstance(value, Raised):
        return Raised(tuple(t for t in value.types if t.isidentifier())[:20], "")
    if isinstance(value, Opaque):
        return Opaque(value.type if value.type.isidentifier() else "object", "")
    return Opaque({str: "str", dict: "map"}.get(type(value), "object"), "")


def decode_inputs(data: dict) -> dict:
    """Keyword arguments for a call: lists decoded to arrays, scalars kept."""
    out = {}
    for k, v in data.items():
        d = decode(v)
        out[k] = np.array(d, dtype=float) if isinstance(d, tuple) else d
    return out


def finite(x: Any) -> bool:
    """``True`` if every number in ``x`` (nested tuples / arrays / numbers) is finite."""
    if isinstance(x, tuple):
        return all(finite(v) for v in x)
    if isinstance(x, np.ndarray):
        return bool(x.dtype.kind in "biu" or np.all(np.isfinite(x)))
    if isinstance(x, bool):
        return True
    if isinstance(x, (int, float)):
        return math.isfinite(x)
    return True
