"""Outputs and inputs as data: a small JSON codec shared by the grader and its workers.

A student's function runs in a worker process; what it returns is turned into plain JSON
(:func:`encode`) and read back (:func:`decode`) in the grader's process, where the
comparison happens. The in-notebook ``check(...)`` and the public pytest tests send every
output through the same round trip, so all three give the same verdict.

Encoding: ``None``, ``bool``, ``int``, ``float`` (NaN and ±inf allowed) and ``str`` as
themselves; numpy scalars as Python numbers; arrays as ``{"__nd__": nested list, "dtype": str}``;
tuples and lists as lists; dicts with ``str`` keys as ``{"__map__": {...}}``; anything else as
``{"__repr__": repr(value)[:200], "type": type name}`` (it never compares equal to a number).
An exception is recorded as :class:`Raised` (``{"__raised__": [type names of the MRO], "msg": str}``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Raised", "Opaque", "encode", "decode", "dumps", "loads", "roundtrip"]


@dataclass(frozen=True)
class Raised:
    """A call that raised: the exception's class names (its MRO, most derived first)."""

    types: tuple[str, ...]
    msg: str

    @classmethod
    def from_exception(cls, exc: BaseException) -> "Raised":
        names = tuple(k.__name__ for k in type(exc).__mro__)
        return cls(names, str(exc)[:500])

    def is_a(self, name: str) -> bool:
        return name in self.types

    def __str__(self) -> str:
        return f"raised {self.types[0]}: {self.msg}"


@dataclass(frozen=True)
class Opaque:
    """A returned object the codec cannot represent (compared as a wrong answer)."""

    type: str
    repr: str

    def __str__(self) -> str:
        return f"returned an unsupported {self.type} ({self.repr})"


def encode(value: Any, _depth: int = 0) -> Any:
    """``value`` as JSON-compatible data (see the module docstring)."""
    if _depth > 20:
        return {"__repr__": "<too deep>", "type": type(value).__name__}
    if isinstance(value, Raised):
        return {"__raised__": list(value.types), "msg": value.msg}
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)) and type(value) in (int, float):
        return value
    if isinstance(value, np.generic):
        return encode(value.item(), _depth + 1)
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biuf":
            return {"__nd__": value.tolist(), "dtype": value.dtype.kind}
        return {"__repr__": repr(value)[:200], "type": f"ndarray[{value.dtype}]"}
    if type(value) in (tuple, list):
        return [encode(v, _depth + 1) for v in value]
    if type(value) is dict and all(type(k) is str for k in value):
        return {"__map__": {k: encode(v, _depth + 1) for k, v in value.items()}}
    try:
        text = repr(value)[:200]
    except Exception:  # a hostile __repr__
        text = "<unrepresentable>"
    return {"__repr__": text, "type": type(value).__name__}


def decode(data: Any) -> Any:
    """Inverse of :func:`encode`: arrays come back as float/int/bool ndarrays."""
    if isinstance(data, list):
        return tuple(decode(v) for v in data)
    if isinstance(data, dict):
        if "__nd__" in data:
            kind = data.get("dtype", "f")
            dtype = {"b": bool, "i": np.int64, "u": np.int64}.get(kind, float)
            return np.array(data["__nd__"], dtype=dtype)
        if "__raised__" in data:
            return Raised(tuple(data["__raised__"]), str(data.get("msg", "")))
        if "__map__" in data:
            return {k: decode(v) for k, v in data["__map__"].items()}
        return Opaque(str(data.get("type", "?")), str(data.get("__repr__", "")))
    return data


def dumps(value: Any) -> str:
    return json.dumps(encode(value), allow_nan=True)


def loads(text: str) -> Any:
    return decode(json.loads(text))


def roundtrip(value: Any) -> Any:
    """``decode(encode(value))`` through JSON text, as the grader sees it."""
    return loads(dumps(value))


def decode_inputs(data: dict) -> dict:
    """Keyword arguments for a call: lists decoded to arrays, scalars kept."""
    out = {}
    for k, v in data.items():
        d = decode(v)
        out[k] = np.array(d, dtype=float) if isinstance(d, tuple) else d
    return out
