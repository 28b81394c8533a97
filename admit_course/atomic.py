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
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_open", "write_text", "write_bytes", "write_json", "save_figure", "check_writable", "remove"]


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
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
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
    it for a file name); returns the path."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".").lower() or None)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, **kwargs)
    return path


def check_writable(directory, what: str = "output folder") -> Path:
    """Create ``directory`` (and its parents) if needed and prove that files can be created in it
    (a temporary file is created and removed). Raises ``OSError`` naming the folder and the
    reason; returns the folder. Call it before a long computation whose results go there."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".write-test.", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        reason = ("it is a file, not a folder" if isinstance(exc, FileExistsError)
                  else exc.strerror or type(exc).__name__)
        err = type(exc)(f"cannot write to the {what} {directory}: {reason}")
        err.errno = exc.errno
        raise err from None
    return directory


def remove(*paths) -> None:
    """Delete each file of ``paths`` that exists (a previous run's summary); a folder is left alone."""
    for p in paths:
        p = Path(p)
        if p.is_file() or p.is_symlink():
            p.unlink(missing_ok=True)
