"""Command line: ``python -m admit_course <command> ...``.

Each command lives in its own module under :mod:`admit_course.commands`, exposing
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Register a new
command by adding its module name to :data:`COMMANDS`.
"""
from __future__ import annotations

import argparse
import importlib
import sys

#: command name -> module under admit_course.commands
COMMANDS = {
    "demo": "demo",
    "reproduce": "reproduce",
    "experiment": "experiment",
    "angles": "angles",
    "book": "book",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m admit_course",
        description="Force-sensorless admittance control of a simulated Baxter (Yang et al.).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, modname in COMMANDS.items():
        try:
            mod = importlib.import_module(f"admit_course.commands.{modname}")
        except ModuleNotFoundError as exc:
            if exc.name == f"admit_course.commands.{modname}":
                continue  # command not built yet
            raise
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, RuntimeError, FileNotFoundError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
