"""Command line: ``python -m admit_course <command> ...``.

Each command lives in its own module under :mod:`admit_course.commands`, exposing
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Register a new
command by adding its module name to :data:`COMMANDS`.

Exit status, always with at most one line on stderr and never a traceback:

- 0 success;
- 2 an error of the input (a ``ValueError``, ``TypeError``, ``OSError``, ``RuntimeError`` or
  ``MemoryError``, the package's own errors included): the line names the file, key or option;
- 3 an internal error (any other exception: a bug): the line names it and where to report it
  (``ADMIT_COURSE_DEBUG=1`` shows the traceback);
- 130 interrupted (Ctrl-C), whenever it arrives: in the imports, in a compilation, inside a
  compiled kernel (numba wraps it in a ``SystemError``), inside a C extension that holds the
  interpreter for seconds (PyBullet loading meshes), or inside a finalizer or a C library's
  callback, where Python would print "Exception ignored" and carry on. ``python -m admit_course``
  runs the command in a child process (:func:`launch`) and waits: the waiting launcher sees the
  Ctrl-C at once, gives the command 0.5 s to end in order and then ends it, so a Ctrl-C ends
  every command within a second, under load too; processes leave without the interpreter's
  slow teardown (:func:`exit_now`).

  One span is out of the package's reach: the interpreter's own start-up, before
  ``python -m`` runs the package's first line. Until Python installs its SIGINT handler (the
  first ~20 ms) a Ctrl-C ends the process by the signal's default action, silently (a shell shows
  status 130); while ``site`` then runs the environment's ``.pth`` files (in a virtual
  environment with the system's site-packages, every one of them: tens to hundreds of ms under
  load) a Ctrl-C is Python's "Fatal Python error: init_import_site" and its traceback, status 1.
  Only code in a ``.pth`` file or ``sitecustomize`` runs there, and such code would run at the
  start of every Python program of the user's environment, so the package installs none.

Importing the package points numba's cache of compiled kernels at the package's
cache folder (:func:`admit_course.cache.configure_numba_cache`), so that
``$ADMIT_COURSE_CACHE`` reaches it and a read-only install with an unwritable home still runs.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading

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
#: exit status of an internal error (a bug)
EXIT_INTERNAL = 3
#: seconds a Ctrl-C gives the command to end in order before :func:`launch` ends its processes
INTERRUPT_GRACE = 0.5
#: where an internal error is reported
REPORT_TO = ("this is a bug of admit_course: please report it to the course's maintainers with the command "
             "line and this message (ADMIT_COURSE_DEBUG=1 shows the traceback)")
#: the exceptions that are errors of the input (exit 2); anything else is internal (exit 3)
INPUT_ERRORS = (ValueError, TypeError, OSError, RuntimeError, MemoryError)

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
    if not _LAUNCHED:     # under launch(), the launcher says it
        print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    return EXIT_INTERRUPTED


def exit_now(code: int) -> None:
    """Leave the process with ``code`` at once: streams flushed and ``atexit`` functions run, but
    without the interpreter's teardown of every module (seconds under load, during which a Ctrl-C
    would kill the process without its line)."""
    import atexit

    try:
        atexit._run_exitfuncs()
    except BaseException:   # noqa: BLE001 - leaving anyway
        pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


class InterruptWatch:
    """While a command runs in this process: SIGINT raises ``KeyboardInterrupt`` (as Python's own
    handler does, put back if a library changed it; ``seen`` says one came), and a ``KeyboardInterrupt`` that Python could only
    report as "Exception ignored" (raised inside a finalizer or a C library's callback, where it
    cannot propagate) is not printed; :func:`launch` ends such a process after
    :data:`INTERRUPT_GRACE` seconds."""

    def __enter__(self):
        self._hook = None
        self.seen = False
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, self._on_sigint)
            self._hook = sys.unraisablehook
            sys.unraisablehook = self._unraisable
        return self

    def _on_sigint(self, signum, frame):
        """Python's own answer (``KeyboardInterrupt``), remembered: a library that turns the
        interrupt into an error of its own (numpy's import turns it into an ``ImportError`` that
        does not chain it) still ends the command as interrupted."""
        self.seen = True
        raise KeyboardInterrupt

    def _unraisable(self, info):
        if info.exc_type is not None and issubclass(info.exc_type, KeyboardInterrupt):
            return
        self._hook(info)

    def __exit__(self, *exc):
        if self._hook is not None:
            sys.unraisablehook = self._hook
        return False


#: set in the process :func:`launch` runs a command in: the launcher says "interrupted" itself
_LAUNCHED = False


def launch(argv: list[str] | None = None, command=None) -> int:
    """``python -m admit_course``: run the command (``command(argv)``, default :func:`main`) in a
    child process of its own process group and wait for it, so that a Ctrl-C always ends it
    within a second. ``command`` answers a ``KeyboardInterrupt`` with :data:`EXIT_INTERRUPTED`
    and says nothing of it (the launcher's line is the one); ``python -m admit_course.grading``
    runs its tools this way too.

    The launcher does nothing but wait (``os.waitpid``), so its SIGINT handler runs at once,
    whatever the command is doing: a C extension holding the interpreter for seconds (PyBullet
    loading meshes, a numba compilation), a ``KeyboardInterrupt`` swallowed in a finalizer, a worker
    process. It passes the Ctrl-C on to the command's process group, gives it
    :data:`INTERRUPT_GRACE` seconds to end in order (temporary files removed, nothing renamed
    half-way), then kills what is left; it prints the one line and returns 130. Any other end of
    the command is passed on: its exit status, or, killed by a signal (out of memory, a crash),
    one line and 3."""
    import time

    class _Interrupt(KeyboardInterrupt):
        pass

    def on_signal(signum, frame):
        raise _Interrupt

    sys.stdout.flush()
    sys.stderr.flush()
    # SIGINT and SIGTERM held (blocked) from here until each process is inside the ``try`` that
    # answers them: one that arrives meanwhile waits and is answered there, never between two lines
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    child = os.fork()
    if child == 0:                         # the command
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        code = EXIT_INTERNAL
        try:
            os.setpgid(0, 0)
        except OSError:
            pass
        try:
            global _LAUNCHED
            _LAUNCHED = True
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
            code = (main if command is None else command)(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        except BaseException:  # noqa: BLE001 - the launcher reports
            code = EXIT_INTERRUPTED
        while True:   # held again until this process ends: from here the launcher answers a Ctrl-C
            try:
                signal.pthread_sigmask(signal.SIG_BLOCK, held)
                break
            except KeyboardInterrupt:
                code = EXIT_INTERRUPTED
        exit_now(code)
    try:
        try:
            os.setpgid(child, child)       # also here: the group exists before any Ctrl-C is passed on
        except OSError:
            pass
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
        _, status = os.waitpid(child, 0)
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # the command has ended: its status is the answer
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    except _Interrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _signal_group(child, signal.SIGINT)
        deadline = time.monotonic() + INTERRUPT_GRACE
        while True:
            try:
                pid, status = os.waitpid(child, os.WNOHANG)
            except ChildProcessError:      # reaped already: the Ctrl-C came as the command ended
                pid = child
            if pid or time.monotonic() >= deadline:
                break
            time.sleep(0.01)
        if not pid:
            _signal_group(child, signal.SIGKILL)
            try:
                os.waitpid(child, 0)
            except ChildProcessError:
                pass
        else:
            _signal_group(child, signal.SIGKILL)   # workers the command started, if any are left
        print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    code = os.waitstatus_to_exitcode(status)
    if code == EXIT_INTERRUPTED:            # the command alone was interrupted (its own line is the launcher's)
        print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    if code < 0:
        name = signal.Signals(-code).name if -code in signal.valid_signals() else str(-code)
        print(f"internal error: the command was ended by signal {name} (killed: out of memory, or a crash); "
              f"{REPORT_TO}", file=sys.stderr, flush=True)
        return EXIT_INTERNAL
    return code


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except OSError:
        try:
            os.kill(pid, sig)
        except OSError:
            pass


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, MemoryError):
        return f"error: out of memory ({text}): the run needs more memory than this machine has available"
    if isinstance(exc, OSError) and not str(exc).strip():
        return f"error: {type(exc).__name__}"
    return f"error: {text}"


def main(argv: list[str] | None = None) -> int:
    with InterruptWatch() as watch:
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            return int(args._run(args) or 0)
        except KeyboardInterrupt:
            return _say_interrupted()
        except SystemExit:
            raise
        except BaseException as exc:  # noqa: BLE001 - every failure becomes one line
            if watch.seen or _interrupted(exc):
                return _say_interrupted()
            if os.environ.get("ADMIT_COURSE_DEBUG"):
                import traceback

                traceback.print_exc()
            if isinstance(exc, INPUT_ERRORS) and not isinstance(exc, SystemError):
                print(_one_line(exc), file=sys.stderr, flush=True)
                return 2
            where = ""
            tb = exc.__traceback__
            while tb is not None and tb.tb_next is not None:
                tb = tb.tb_next
            if tb is not None:
                where = f" at {os.path.basename(tb.tb_frame.f_code.co_filename)}:{tb.tb_lineno}"
            print(f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())}{where}; {REPORT_TO}",
                  file=sys.stderr, flush=True)
            return EXIT_INTERNAL


if __name__ == "__main__":
    exit_now(launch())
