"""Atomic file output: a file is either absent, its old content, or its complete new content.

Every file is written to a temporary name in the *same folder* (``.<name>.<random>.tmp``), flushed
to disk and moved onto its name with :func:`os.replace` (atomic on POSIX and Windows within one
file system). An interruption (Ctrl-C, a crash, a full disk) leaves the old file untouched and
removes the temporary one; a reader never sees a half-written file.

>>> from admit_course.atomic import write_json
>>> write_json("results/metrics.json", {"rms": 1e-3})     # doctest: +SKIP

:func:`check_writable` finds an output folder that cannot be written *before* a long computation
(it creates and removes a temporary file there), and :func:`remove` deletes a previous run's
summary when a new run starts, so that a failed rerun never leaves stale results beside new ones.

**Only regular files are replaced.** An output path naming an existing device, FIFO, socket or a
symlink to one (``/dev/null``, ``/dev/stdout``) is refused (:func:`check_target`): a rename onto
it would replace the node itself. A symlink to a regular file is followed: the file it names is
replaced, the link kept.

**A run's outputs are a set.** :class:`OutputSet` writes every file of a run (a table and its
report) to temporary names first and renames them into place only once all of them are
complete: a failure while writing (a full disk) leaves the previous set untouched, and a rename
that fails part-way removes every file of the set, so no old report survives beside a new table.
Before the first rename a *journal* (``.<first name>.<pid>.set.json``, in every folder of the
set) lists each complete temporary file and the name it goes to, and it is removed after the
last: a process killed between two renames (SIGKILL, a power cut) leaves the journal, which marks
the folder's set as incomplete (:func:`incomplete_sets`), and the next write into that folder (or
:func:`recover`) finishes the renames before anything else, so the set is the new one, whole.

**Leftovers are swept.** A temporary name carries the writing process's id
(``.<name>.<pid>-<random>.tmp``); the first write into a folder (and :func:`check_writable`)
removes the temporary files there whose process no longer runs (a run killed with SIGKILL
mid-write), and older-style ``.<name>.<random>.tmp`` files untouched for an hour; journals of a
process that no longer runs are finished first (:func:`recover`).
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import stat
import tempfile
import time
from pathlib import Path

from admit_course.drawing import LOCK

__all__ = ["atomic_open", "write_text", "write_bytes", "write_json", "save_figure", "check_writable", "remove",
           "check_target", "OutputSet", "sweep", "recover", "incomplete_sets"]

#: a temporary file of :func:`atomic_open` / :func:`check_writable`: ``.<name>.<pid>-<random>.tmp``
_TEMP = re.compile(r"^\..+\.(\d+)-[A-Za-z0-9_]+\.tmp$")
#: the older temporary name without a process id, ``.<name>.<8 random characters>.tmp``
_OLD_TEMP = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
#: an old-style temporary file untouched this long (s) is a leftover, not a write in progress
_OLD_TEMP_AGE = 3600.0
_SWEPT: set = set()
#: the journal of an output set being renamed into place: ``.<first name>.<pid>.set.json``
_JOURNAL = re.compile(r"^\..+\.(\d+)\.set\.json$")

_KINDS = ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def _temp_prefix(path: Path) -> str:
    return f".{path.name}.{os.getpid()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True     # another user's process (or a pid this system cannot have): left alone
    return True


def _journals(directory) -> list[tuple[str, int]]:
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return []
    out = []
    for e in entries:
        m = _JOURNAL.match(e.name)
        if m is not None:
            out.append((e.path, int(m.group(1))))
    return out


def incomplete_sets(directory) -> list[Path]:
    """The journals in ``directory`` of output sets whose renames a process that no longer runs
    left unfinished (module docstring): non-empty means some files of a set there may still be
    the previous run's."""
    return [Path(j) for j, pid in _journals(directory) if not _alive(pid)]


def recover(directory) -> list[Path]:
    """Finish the output sets a killed process left half-renamed in ``directory``: each
    journal's temporary files that still exist are renamed onto their names (they were complete
    before the journal was written), then the journal is removed. Returns the files renamed."""
    done = []
    for journal, pid in _journals(directory):
        if _alive(pid):
            continue
        try:
            with open(journal, encoding="utf-8") as fh:
                entries = json.load(fh)["renames"]
            pairs = [(str(a), str(b)) for a, b in entries]
        except (OSError, ValueError, KeyError, TypeError):
            pairs = []     # unreadable: written by no complete journal write, so no rename had begun
        for tmp, final in pairs:
            if os.path.isfile(tmp) and not os.path.islink(tmp):
                try:
                    os.replace(tmp, check_target(final))     # still a regular file (or none), never a device
                    done.append(Path(final))
                except (OSError, ValueError):
                    continue
        for other in {os.path.dirname(final) for _, final in pairs} | {os.path.dirname(journal)}:
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(other, os.path.basename(journal)))
    return done


def sweep(directory) -> list[Path]:
    """Remove the temporary files an interrupted write left in ``directory`` (module docstring):
    those of a process that no longer runs, and old-style ones untouched for an hour. Returns
    what was removed; an unreadable folder is left alone."""
    directory = Path(directory)
    removed = []
    recover(directory)     # a half-renamed set first: its temporary files are the new set's
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    now = time.time()
    for e in entries:
        name = e.name
        if not (name.startswith(".") and name.endswith(".tmp")):
            continue
        m = _TEMP.match(name)
        try:
            if not e.is_file(follow_symlinks=False):
                continue
            if m is not None:
                stale = not _alive(int(m.group(1)))
            else:
                stale = bool(_OLD_TEMP.match(name)) and now - e.stat(follow_symlinks=False).st_mtime > _OLD_TEMP_AGE
            if stale:
                os.unlink(e.path)
                removed.append(Path(e.path))
        except OSError:
            continue
    return removed


def _sweep_once(directory: Path) -> None:
    key = os.path.abspath(directory)
    if key not in _SWEPT:
        _SWEPT.add(key)
        sweep(directory)


def _hops(path) -> list[str]:
    """``path`` and every name its symlinks lead through (absolute), at most 40 hops."""
    hops = [os.path.abspath(path)]
    for _ in range(40):
        if not os.path.islink(hops[-1]):
            break
        hops.append(os.path.abspath(os.path.join(os.path.dirname(hops[-1]), os.readlink(hops[-1]))))
    return hops


def check_target(path, what: str = "output file") -> Path:
    """The file to write for ``path``: ``path`` itself, or the regular file a symlink names.

    Raises ``ValueError`` naming ``what`` and ``path`` if it exists and is not a regular file (a
    device such as ``/dev/null``, a FIFO, a socket, a folder, anything under ``/dev`` or ``/proc``
    such as ``/dev/stdout``, a symlink to one of them or to nothing): writing there atomically
    would replace the node itself."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise ValueError(f"{what} {path} is a symlink to nothing ({os.readlink(path)}); "
                             f"remove it or choose another path") from None
        return path
    except OSError:
        return path     # no such file under a folder that cannot be read or is a file: the write says why
    real = os.path.realpath(path)
    special = next((h for h in _hops(path) if h.startswith(("/dev/", "/proc/"))), None)
    if not stat.S_ISREG(st.st_mode) or special is not None:
        kind = next((k for test, k in _KINDS if test(st.st_mode)), f"a special file ({special})")
        via = f" (a symlink to {real})" if os.path.islink(path) else ""
        raise ValueError(f"{what} {path}{via} is {kind}, not a regular file: refusing to replace it; "
                         f"name a file to write")
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def _umask_mode() -> int:
    """The permissions a plain ``open(path, "w")`` would give a new file (0o666 minus the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", encoding: str | None = "utf-8", newline: str | None = None):
    """``with atomic_open(path) as fh: ...``: write ``fh``; on leaving the block without an
    exception the file replaces ``path`` at once, else ``path`` is left as it was.

    ``mode`` is ``"w"`` (text, ``encoding``) or ``"wb"``. The folder must exist. The new file has
    the permissions of an ordinary new file (``0o666`` minus the umask), or those of the file it
    replaces.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode must be 'w' or 'wb', got {mode!r}")
    path = check_target(path)
    _sweep_once(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_temp_prefix(path), suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": encoding, "newline": newline})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.chmod(tmp, path.stat().st_mode & 0o7777 if path.exists() else _umask_mode())
        except OSError:
            pass
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_json(path, obj, *, indent: int | None = 2, default=None) -> Path:
    """``json.dumps(obj)`` to ``path`` atomically (serialised first: an object that cannot be
    written leaves ``path`` untouched); returns the path."""
    return write_text(path, json.dumps(obj, indent=indent, default=default))


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (the format from the suffix, as ``savefig`` chooses
    it for a file name), holding :data:`admit_course.drawing.LOCK`; returns the path.

    A PNG at the figure's own size, dpi and colours (no other ``savefig`` option) is drawn once by
    the Agg canvas and written by its ``print_png``: the file ``savefig`` writes, without the
    extra pass over every artist that ``savefig`` makes before drawing a figure with a layout
    engine (``layout="constrained"``; the engine runs in the one draw instead)."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".").lower() or None)
    with atomic_open(path, "wb") as fh, LOCK:
        if not _plain_png(fig, kwargs):
            fig.savefig(fh, **kwargs)
            return path
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = fig.canvas
        try:
            FigureCanvasAgg(fig).print_png(fh)   # the canvas savefig draws a PNG on (fig.canvas meanwhile)
        finally:
            fig.set_canvas(canvas)
    return path


def _plain_png(fig, kwargs: dict) -> bool:
    """A PNG that ``savefig`` would draw exactly as the Agg canvas draws the figure: no option
    but the format (and the figure's own dpi), the rcParams' defaults for the saved file's dpi,
    colours and box, a figure on a plain or Agg canvas and with no animated artist (``savefig``
    draws those; a canvas leaves them out)."""
    import matplotlib as mpl
    from matplotlib.backend_bases import FigureCanvasBase
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rc = mpl.rcParams
    return (kwargs.get("format") == "png" and set(kwargs) <= {"format", "dpi"}
            and kwargs.get("dpi", "figure") in ("figure", fig.dpi) and rc["savefig.dpi"] in ("figure", fig.dpi)
            and rc["savefig.bbox"] in (None, "standard")
            and all(str(rc[f"savefig.{c}"]) == "auto" for c in ("facecolor", "edgecolor"))
            and type(fig.canvas) in (FigureCanvasBase, FigureCanvasAgg)
            and not fig.findobj(lambda a: a.get_animated()))


def check_writable(directory, what: str = "output folder") -> Path:
    """Create ``directory`` (and its parents) if needed and prove that files can be created in it
    (a temporary file is created and removed). Raises ``OSError`` naming the folder and the
    reason; returns the folder. Call it before a long computation whose results go there."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".write-test.{os.getpid()}-", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        reason = ("it is a file, not a folder" if isinstance(exc, FileExistsError)
                  else exc.strerror or type(exc).__name__)
        err = type(exc)(f"cannot write to the {what} {directory}: {reason}")
        err.errno = exc.errno
        raise err from None
    _sweep_once(directory)
    return directory


def remove(*paths) -> None:
    """Delete each file of ``paths`` that exists (a previous run's summary); a folder is left alone."""
    for p in paths:
        p = Path(p)
        if p.is_file() or p.is_symlink():
            p.unlink(missing_ok=True)


class OutputSet:
    """The files one run writes, replaced together (module docstring).

    >>> with OutputSet(["o.csv", "r.json"], what="output") as out:      # doctest: +SKIP
    ...     with out.open("o.csv") as fh:
    ...         fh.write(table)
    ...     out.write_text("r.json", report)

    Every path is checked when the set is made (:func:`check_target`). Inside the block each
    file is written to a temporary name; on leaving the block without an exception, and only if
    every file of the set was written, they are renamed into place one after the other. An
    exception in the block removes the temporary files and leaves every previous file as it was;
    a rename that fails removes every file of the set (old and new alike) before the error is
    raised.
    """

    def __init__(self, paths, what: str = "output file"):
        self._paths = [check_target(p, what) for p in paths]
        if len({os.path.abspath(p) for p in self._paths}) != len(self._paths):
            raise ValueError(f"the {what}s {[str(p) for p in paths]} name one file twice")
        self._staged: dict = {}

    def __enter__(self):
        return self

    def _key(self, path) -> Path:
        target = check_target(path)
        for p in self._paths:
            if os.path.abspath(p) == os.path.abspath(target):
                return p
        raise ValueError(f"{path} is not one of this run's outputs {[str(p) for p in self._paths]}")

    @contextlib.contextmanager
    def open(self, path, mode: str = "w", encoding: str | None = "utf-8", newline: str | None = None):
        """Write one file of the set (``mode`` ``"w"`` or ``"wb"``), staged until the set is complete."""
        if mode not in ("w", "wb"):
            raise ValueError(f"OutputSet.open: mode must be 'w' or 'wb', got {mode!r}")
        key = self._key(path)
        _sweep_once(key.parent)
        if key in self._staged:    # written again: the first attempt's file goes
            with contextlib.suppress(OSError):
                os.unlink(self._staged.pop(key))
        fd, tmp = tempfile.mkstemp(dir=key.parent, prefix=_temp_prefix(key), suffix=".tmp")
        self._staged[key] = tmp
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": encoding, "newline": newline})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())

    def write_text(self, path, text: str) -> None:
        with self.open(path, "w") as fh:
            fh.write(text)

    def write_bytes(self, path, data: bytes) -> None:
        with self.open(path, "wb") as fh:
            fh.write(data)

    def _discard(self) -> None:
        for tmp in self._staged.values():
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self._staged.clear()

    def __exit__(self, kind, exc, tb):
        if kind is not None:
            self._discard()
            return False
        missing = [str(p) for p in self._paths if p not in self._staged]
        if missing:
            self._discard()
            raise RuntimeError(f"output set incomplete: {', '.join(missing)} not written")
        journals = []
        try:
            for p in self._paths:
                with contextlib.suppress(OSError):
                    os.chmod(self._staged[p], p.stat().st_mode & 0o7777 if p.exists() else _umask_mode())
            journals = self._write_journals()
            for p in self._paths:
                _rename(self._staged[p], p)
        except BaseException:
            self._discard()
            for p in self._paths:     # no mixed set: neither the new files written so far nor the old rest
                with contextlib.suppress(OSError):
                    os.unlink(p)
            for j in journals:
                with contextlib.suppress(OSError):
                    os.unlink(j)
            raise
        for j in journals:            # the set is whole: its journals go
            with contextlib.suppress(OSError):
                os.unlink(j)
        self._staged.clear()
        return False

    def _write_journals(self) -> list[str]:
        """The journal (module docstring) written, complete and flushed, into every folder of the
        set; returns their paths."""
        first = self._paths[0]
        name = f".{first.name}.{os.getpid()}.set.json"
        text = json.dumps({"renames": [[os.path.abspath(self._staged[p]), os.path.abspath(p)] for p in self._paths]})
        written = []
        for folder in dict.fromkeys(os.path.dirname(os.path.abspath(p)) for p in self._paths):
            journal = os.path.join(folder, name)
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{name}.{os.getpid()}-", suffix=".tmp")
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, journal)
            written.append(journal)
        return written


def _rename(tmp: str, path: Path) -> None:
    """One rename of a set into place (a separate function, so that a test can stop a process
    between two of them)."""
    os.replace(tmp, path)
