"""Command line: ``python -m admit_course <command> ...``.

Each command lives in its own module under :mod:`admit_course.commands`, exposing
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Register a new
command by adding its module name to :data:`COMMANDS`.

Exit status: 0 success, 2 an error (one line on stderr naming the file, key or option), 130
interrupted (Ctrl-C; one line on stderr, also when the interrupt arrives inside a compiled
kernel and numba wraps it in a ``SystemError``).

Importing the package points numba's cache of compiled kernels at the package's
cache folder (:func:`admit_course.cache.configure_numba_cache`), so that
``$ADMIT_COURSE_CACHE`` reaches it and a read-only install with an unwritable home still runs.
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


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (exit 2), like the commands' own."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m admit_course",
        description="Force-sensorless admittance control of a simulated Baxter (Yang et al.).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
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


#: exit status of an interrupted command (128 + SIGINT)
EXIT_INTERRUPTED = 130


def _interrupted(exc: BaseException | None) -> bool:
    """``exc`` is, or was caused by, a ``KeyboardInterrupt`` (numba raises ``SystemError: ...
    returned a result with an exception set`` around a Ctrl-C that arrived inside a kernel)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _say_interrupted() -> int:
    print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return _say_interrupted()
    except (ValueError, RuntimeError, FileNotFoundError, OSError, SystemError) as exc:
        if _interrupted(exc):
            return _say_interrupted()
        if isinstance(exc, SystemError):
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
