"""Reading a submission: only regular files with exercise names, capped in size.

A submission is a folder holding the ``exNN_*.py`` files, directly or under
``admit_course/exercises/``, or a ``.zip`` of them (members flattened by name). Nothing is
followed or trusted:

- the submission itself is looked up by name in its collection folder (``lstat``, then opened
  with ``O_NOFOLLOW`` relative to that folder's descriptor) and must be a real folder or a
  regular ``.zip`` file with one name; what is read is the descriptor that was checked
  (a symbolic link, or a file swapped between the check and the opening, is refused);
- a zip's end record is read first: more than :data:`MAX_ENTRIES` entries, or a central
  directory larger than :data:`MAX_CENTRAL`, is refused before the archive is parsed; the
  archive is then opened in a child process with its own memory and CPU limits
  (:func:`read_zip_limited`);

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

import base64
import csv
import io
import json
import os
import re
import stat
import struct
import subprocess
import sys
import unicodedata
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .registry import ALL_EXERCISES

__all__ = ["IntakeError", "RosterError", "Intake", "read_submission", "read_roster", "safe_text",
           "csv_cell", "student_id", "STUDENT_ID", "MAX_FILE", "EX_FILE"]

EX_FILE = re.compile(r"^ex\d\d_[A-Za-z0-9_]+\.py$")
MAX_FILE = 256 * 1024
MAX_ENTRIES = 10_000
MAX_ZIP = 32 << 20
#: largest central directory of a zip (bytes): MAX_ENTRIES entries with names of ~100 bytes
MAX_CENTRAL = 2 << 20
#: memory (bytes), CPU and wall seconds of the process that opens an archive
ZIP_MEMORY = 768 << 20
ZIP_CPU = 20
ZIP_WALL = 60
#: a student id: letters, digits, ``.``, ``_``, ``-``; starts with a letter or a digit
STUDENT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
#: the exercise modules a submission may hold: graded and warm-up (a warm-up earns nothing, but
#: a handed-in notebook folder has it)
MODULE_FILES = frozenset(e.module + ".py" for e in ALL_EXERCISES.values())


class IntakeError(ValueError):
    """Nothing of the submission can be graded (the message is one line)."""


class RosterError(ValueError):
    """The roster cannot be used (the message is one line)."""


def safe_text(text, cap: int = 200) -> str:
    """A string any student may have chosen, made safe for a log line, a CSV cell or a feedback
    file: control, format (bidirectional overrides) and separator characters become ``?``; cut
    to ``cap`` characters."""
    try:
        text = str(text)
    except Exception:   # a hostile __str__
        text = "<unprintable>"
    out = "".join("?" if unicodedata.category(ch)[0] in "CZ" and ch != " " else ch
                  for ch in text[:cap + 1])
    return out[:cap] + ("…" if len(text) > cap else "")


def csv_cell(value):
    """``value`` for a spreadsheet: a text starting with ``= + - @``, a tab or a carriage return
    is prefixed by ``'`` so that no spreadsheet reads it as a formula (numbers pass unchanged)."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def student_id(name: str) -> str | None:
    """The student id a submission's file name stands for (``alice`` or ``alice.zip``), or
    ``None`` if it is not one (:data:`STUDENT_ID`)."""
    stem = name[:-4] if name.endswith(".zip") else name
    return stem if STUDENT_ID.match(stem) else None


def read_roster(path: Path | str) -> list[str]:
    """The student ids of a roster CSV: one id per row, in its first column (a first row
    ``student`` or ``id`` is a header). An id that is not a :data:`STUDENT_ID`, an empty roster
    or an id listed twice is a :class:`RosterError` (one line)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise RosterError(f"cannot open the roster {safe_text(path)}: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise RosterError(f"the roster {safe_text(path)} is not a regular file")
        data = fh.read(MAX_FILE + 1)
    if len(data) > MAX_FILE:
        raise RosterError(f"the roster {safe_text(path)} is more than {MAX_FILE} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise RosterError(f"the roster {safe_text(path)} is not UTF-8 text") from None
    ids: list[str] = []
    seen: dict[str, int] = {}
    for k, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or not row[0].strip():
            continue
        sid = row[0].strip()
        if k == 1 and sid.lower() in ("student", "id", "student_id"):
            continue
        if not STUDENT_ID.match(sid):
            raise RosterError(f"roster line {k}: {safe_text(sid, 80)!r} is not a student id "
                              "(letters, digits, '.', '_', '-')")
        if sid in seen:
            raise RosterError(f"roster line {k}: {sid} is listed twice (line {seen[sid]} too)")
        seen[sid] = k
        ids.append(sid)
    if not ids:
        raise RosterError(f"the roster {safe_text(path)} lists no student")
    return ids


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


def _open_submission(path: Path) -> tuple[int, os.stat_result]:
    """The submission's descriptor, opened by name in its folder without following anything."""
    parent = path.parent if str(path.parent) else Path(".")
    name = path.name
    shown = safe_text(name, 100)
    if name in ("", ".", ".."):
        raise IntakeError(f"not a submission folder or .zip: {safe_text(path)}")
    try:
        pfd = os.open(parent, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise IntakeError(f"cannot open the collection folder of {shown}: {exc.strerror}") from None
    try:
        try:
            st = os.stat(name, dir_fd=pfd, follow_symlinks=False)
        except FileNotFoundError:
            raise IntakeError(f"no such submission: {shown}") from None
        except OSError as exc:
            raise IntakeError(f"cannot read the submission {shown}: {exc.strerror}") from None
        if stat.S_ISDIR(st.st_mode):
            flags = os.O_RDONLY | os.O_DIRECTORY
        elif stat.S_ISREG(st.st_mode) and name.endswith(".zip"):
            flags = os.O_RDONLY | os.O_NONBLOCK
        elif stat.S_ISLNK(st.st_mode):
            raise IntakeError(f"the submission {shown} is a symbolic link: refused")
        elif stat.S_ISREG(st.st_mode):
            raise IntakeError(f"not a submission folder or .zip: {shown}")
        else:
            raise IntakeError(f"not a submission folder or .zip: {shown} is {_kind(st.st_mode)}")
        try:
            fd = os.open(name, flags | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=pfd)
        except OSError as exc:
            raise IntakeError(f"cannot open the submission {shown}: {exc.strerror}") from None
    finally:
        os.close(pfd)
    fst = os.fstat(fd)
    if (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino):
        os.close(fd)
        raise IntakeError(f"the submission {shown} changed while it was opened: refused")
    if stat.S_ISREG(fst.st_mode) and fst.st_nlink > 1:
        os.close(fd)
        raise IntakeError(f"the submission {shown} is a hard link ({fst.st_nlink} names for one "
                          "file): refused")
    return fd, fst


def _read_folder(top: int) -> Intake:
    out = Intake()
    nested = None
    ac = _open_subdir(top, "admit_course")
    if ac is not None:
        try:
            nested = _open_subdir(ac, "exercises")
        finally:
            os.close(ac)
    else:
        try:
            if stat.S_ISLNK(os.stat("admit_course", dir_fd=top, follow_symlinks=False).st_mode):
                out.problems.append("admit_course is a symbolic link: refused")
        except OSError:
            pass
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
    return out


def zip_end_record(data: bytes) -> tuple[int, int]:
    """``(entries, central directory bytes)`` from a zip's end record (zip64 included), read
    before anything parses the archive; IntakeError if there is none."""
    tail = data[-(0xFFFF + 22):]
    i = tail.rfind(b"PK\x05\x06")
    if i < 0 or len(tail) - i < 22:
        raise IntakeError("not a readable zip archive: no end record")
    entries, cd_size = struct.unpack("<HI", tail[i + 10:i + 16])
    if entries == 0xFFFF or cd_size == 0xFFFFFFFF:
        j = i - 20
        if j < 0 or tail[j:j + 4] != b"PK\x06\x07":
            raise IntakeError("not a readable zip archive: a zip64 end record is missing")
        (off,) = struct.unpack("<Q", tail[j + 8:j + 16])
        rec = data[off:off + 56]
        if len(rec) < 56 or rec[:4] != b"PK\x06\x06":
            raise IntakeError("not a readable zip archive: a zip64 end record is missing")
        entries, cd_size = struct.unpack("<QQ", rec[32:48])
    return entries, cd_size


def read_zip_bytes(data: bytes) -> Intake:
    """The exercise files of a zip held in ``data`` (entry count checked first)."""
    entries, cd_size = zip_end_record(data)
    if entries > MAX_ENTRIES:
        raise IntakeError(f"the archive has {entries} entries, more than {MAX_ENTRIES}: refused")
    if cd_size > MAX_CENTRAL:
        raise IntakeError(f"the archive's directory is {cd_size} bytes, more than {MAX_CENTRAL}: "
                          "refused")
    out = Intake()
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, OSError, ValueError, struct.error) as exc:
        raise IntakeError(f"not a readable zip archive: {safe_text(exc, 100)}") from None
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
                    data_m = fh.read(MAX_FILE + 1)
            except (zipfile.BadZipFile, OSError, RuntimeError, ValueError, NotImplementedError,
                    EOFError, struct.error) as exc:
                out.problems.append(f"{name}: cannot be extracted ({safe_text(exc, 80)}): refused")
                continue
            if len(data_m) > MAX_FILE:
                out.problems.append(f"{name} is more than {MAX_FILE} bytes: refused")
                continue
            out.files[name] = data_m
    if not out.files and not out.problems:
        raise IntakeError("the archive holds no exercise file (exNN_*.py)")
    return out


def _zip_child() -> None:  # pragma: no cover - runs in the intake's child process
    data = sys.stdin.buffer.read(MAX_ZIP + 1)
    try:
        got = read_zip_bytes(data)
        reply = {"files": {k: base64.b64encode(v).decode() for k, v in got.files.items()},
                 "problems": got.problems}
    except IntakeError as exc:
        reply = {"error": str(exc)}
    sys.stdout.write(json.dumps(reply))


def read_zip_limited(data: bytes) -> Intake:
    """:func:`read_zip_bytes` in a child process with :data:`ZIP_MEMORY` bytes of memory and
    :data:`ZIP_CPU` CPU seconds (:data:`ZIP_WALL` of wall time): a crafted archive can cost
    the grader neither (IntakeError, one line, if the child does not finish)."""
    from .sandbox import limited_python

    cmd = limited_python(ZIP_MEMORY, ZIP_CPU, "admit_course.grading.intake", "_zip_child")
    try:
        r = subprocess.run(cmd, input=data, capture_output=True,
                           timeout=ZIP_WALL, env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"})
        reply = json.loads(r.stdout) if r.returncode == 0 else None
    except (subprocess.TimeoutExpired, ValueError, OSError):
        reply = None
    if not isinstance(reply, dict):
        raise IntakeError("the archive could not be read within the intake's limits "
                          f"({ZIP_MEMORY >> 20} MB, {ZIP_CPU} s): refused")
    if "error" in reply:
        raise IntakeError(str(reply["error"]))
    return Intake(files={k: base64.b64decode(v) for k, v in reply["files"].items()},
                  problems=[str(x) for x in reply["problems"]])


def _read_all(fd: int, cap: int) -> bytes:
    chunks, size = [], 0
    while size <= cap:
        b = os.read(fd, 1 << 20)
        if not b:
            break
        chunks.append(b)
        size += len(b)
    return b"".join(chunks)


def read_submission(path: Path | str) -> Intake:
    """The exercise files of a submission folder or ``.zip`` (module docstring)."""
    fd, st = _open_submission(Path(path))
    try:
        if stat.S_ISDIR(st.st_mode):
            return _read_folder(fd)
        if st.st_size > MAX_ZIP:
            raise IntakeError(f"the archive is {st.st_size} bytes, more than {MAX_ZIP}")
        data = _read_all(fd, MAX_ZIP)
        if len(data) > MAX_ZIP:
            raise IntakeError(f"the archive is more than {MAX_ZIP} bytes")
    finally:
        os.close(fd)
    entries, _ = zip_end_record(data)       # refused here, before any child is started
    if entries > MAX_ENTRIES:
        raise IntakeError(f"the archive has {entries} entries, more than {MAX_ENTRIES}: refused")
    return read_zip_limited(data)
