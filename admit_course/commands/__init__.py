"""The commands of ``python -m admit_course`` (one module each, see :mod:`admit_course.cli`)."""
from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["folder"]


def folder(value: str) -> Path:
    """An ``--out`` folder given on the command line: a non-empty path (an empty string would
    mean the current folder, where a command's files would land unannounced)."""
    if not value.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string")
    return Path(value)
