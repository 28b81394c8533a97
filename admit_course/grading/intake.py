"""Reading a submission: only regular files with exercise names, capped in size.

A submission is a folder holding the ``exNN_*.py`` files, directly or under
``admit_course/exercises/``, or a ``.zip`` of them (members flattened by name). Nothing is
followed or trusted:

- folders are opened with ``O_NOFOLLOW`` component by component, files with ``O_NOFOLLOW`` and
  ``O_NONBLOCK`` and checked to be regular files after opening (a symbolic link, a FIFO, a
  device, a socket, a file with several hard links is refused, whatever it points to);
- only names of registered exercise modules are taken; other files are ignored;
- each file is at most :data:`MAX_FILE` bytes (a larger one is refused), read with a bounded
  read; at most :data:`MAX_ENTRIES` directory entries are looked at;
- a zip (at most :data:`MAX_ZIP` bytes) member must be a regular file (no link), at most
  :data:`MAX_FILE` bytes once extracted (read with a bounded read whatever the header claims);
  two members with the same name make both refused.

:func:`read_submission` returns the files' bytes and the problems, one line each; it raises
:class:`IntakeError` (one line) when there is nothing to grade at all: a missing path, a file
that is not a ``.zip``, an empty folder, an unreadable archive.
"""
from __future__ import annotations

import os
import re
import stat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .registry import EXERCISES

__all__ = ["IntakeError", "Intake", "read_submission", "MAX_FILE", "EX_FILE"]

EX_FILE = re.compile(r"^ex\d\d_[A-Za-z0-9_]+\.py$")
MAX_FILE = 256 * 1024
MAX_ENTRIES = 10_000
MAX_ZIP = 32 << 20
MODULE_FILES = frozenset(e.module + ".py" for e in EXERCISES.values())


class IntakeError(ValueError):
    """Nothing of the submission can be graded (the message is one line)."""


@dataclass
class Intake:
    files: dict[str, bytes] = field(default_factory=dict)   # exercise file name -> content
    problems: list[str] = field(default_factory=list)        # one line each


def _kind(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISDIR(mode):
        return "a folder"
    return "not a regular file"


def _read_fd(fd: int, name: str, out: Intake, key: str | None = None) -> None:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        out.problems.append(f"{name} is {_kind(st.st_mode)}, not a regular file: refused")
        return
    if st.st_nlink > 1:
        out.problems.append(f"{name} is a hard link ({st.st_nlink} names for one file): refused")
        return
    if st.st_size > MAX_FILE:
        out.problems.append(f"{name} is {st.st_size} bytes, more than {MAX_FILE}: refused")
        return
    chunks, size = [], 0
    while True:
        b = os.read(fd, 65536)
        if not b:
            break
        chunks.append(b)
        size += len(b)
        if size > MAX_FILE:
            out.problems.append(f"{name} is more than {MAX_FILE} bytes: refused")
            return
    out.files[key or name] = b"".join(chunks)


def _scan_dir(dfd: int, where: str, out: Intake) -> int:
    """Take the exercise files of the open folder ``dfd``; number of exercise names seen."""
    seen = 0
    with os.scandir(dfd) as it:
        for k, entry in enumerate(it):
            if k >= MAX_ENTRIES:
                out.problems.append(f"{where}: more than {MAX_ENTRIES} entries, the rest ignored")
                break
            name = entry.name
            if name not in MODULE_FILES:
                if EX_FILE.match(name):
                    out.problems.append(f"{where}{name}: not an exercise module of the course, ignored")
                continue
            seen += 1
            try:
                fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                             dir_fd=dfd)
            except OSError as exc:
                try:
                    mode = os.stat(name, dir_fd=dfd, follow_symlinks=False).st_mode
                    why = _kind(mode)
                except OSError:
                    why = exc.strerror or "unreadable"
                out.problems.append(f"{where}{name} is {why}, not a regular file: refused")
                continue
            try:
                _read_fd(fd, f"{where}{name}", out, key=name)
            finally:
                os.close(fd)
    return seen


def _open_subdir(dfd: int, name: str) -> int | None:
    try:
        return os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=dfd)
    except OSError:
        return None


def _read_folder(path: Path) -> Intake:
    out = Intake()
    try:
        top = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise IntakeError(f"cannot open the submission folder {path}: {exc.strerror}") from None
    try:
        nested = None
        ac = _open_subdir(top, "admit_course")
        if ac is not None:
            try:
                nested = _open_subdir(ac, "exercises")
            finally:
                os.close(ac)
        elif os.path.islink(path / "admit_course"):
            out.problems.append("admit_course is a symbolic link: refused")
        if nested is not None:
            try:
                if _scan_dir(nested, "admit_course/exercises/", out) or out.files:
                    return out
            finally:
                os.close(nested)
        _scan_dir(top, "", out)
        if not out.files and not out.problems:
            with os.scandir(top) as it:
                empty = next(iter(it), None) is None
            raise IntakeError("the submission folder is empty" if empty else
                              "the submission folder holds no exercise file (exNN_*.py)")
    finally:
        os.close(top)
    return out


def _read_zip(path: Path) -> Intake:
    out = Intake()
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise IntakeError(f"not a readable zip archive: {str(exc)[:100]}") from None
    with zf:
        infos = zf.infolist()[:MAX_ENTRIES]
        by_name: dict[str, list[zipfile.ZipInfo]] = {}
        for info in infos:
            name = info.filename.replace("\\", "/").rsplit("/", 1)[-1]
            if name in MODULE_FILES and not info.is_dir():
                by_name.setdefault(name, []).append(info)
        for name, members in sorted(by_name.items()):
            if len(members) > 1:
                out.problems.append(f"{name}: {len(members)} members of that name in the archive: refused")
                continue
            info = members[0]
            mode = (info.external_attr >> 16) & 0o170000
            if mode and mode != stat.S_IFREG:
                out.problems.append(f"{name} is {_kind(mode)} in the archive, not a regular file: refused")
                continue
            if info.file_size > MAX_FILE:
                out.problems.append(f"{name} is {info.file_size} bytes, more than {MAX_FILE}: refused")
                continue
            try:
                with zf.open(info) as fh:
                    data = fh.read(MAX_FILE + 1)
            except (zipfile.BadZipFile, OSError, RuntimeError, ValueError, NotImplementedError) as exc:
                out.problems.append(f"{name}: cannot be extracted ({str(exc)[:80]}): refused")
                continue
            if len(data) > MAX_FILE:
                out.problems.append(f"{name} is more than {MAX_FILE} bytes: refused")
                continue
            out.files[name] = data
    if not out.files and not out.problems:
        raise IntakeError("the archive holds no exercise file (exNN_*.py)")
    return out


def read_submission(path: Path | str) -> Intake:
    """The exercise files of a submission folder or ``.zip`` (module docstring)."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise IntakeError(f"no such submission: {path}") from None
    except OSError as exc:
        raise IntakeError(f"cannot read the submission {path}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        return _read_folder(path)
    if stat.S_ISREG(st.st_mode) and path.suffix == ".zip":
        if st.st_size > MAX_ZIP:
            raise IntakeError(f"the archive is {st.st_size} bytes, more than {MAX_ZIP}")
        return _read_zip(path)
    raise IntakeError(f"not a submission folder or .zip: {path}")
