"""Tests of admit_course.atomic: complete files or none, unwritable folders found first."""
import json
import os

import pytest

from admit_course.atomic import atomic_open, check_writable, remove, write_json, write_text


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_write_and_replace(tmp_path):
    p = tmp_path / "a.json"
    write_json(p, {"x": 1})
    assert json.loads(p.read_text()) == {"x": 1}
    write_json(p, {"x": 2})
    assert json.loads(p.read_text()) == {"x": 2}
    mask = os.umask(0)
    os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~mask   # an ordinary file's permissions, not mkstemp's 0600
    assert _leftovers(tmp_path) == []


def test_interrupted_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "out.csv"
    write_text(p, "old,complete\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(p) as fh:
            fh.write("t,q\n0.0,")
            raise KeyboardInterrupt   # Ctrl-C halfway through
    assert p.read_text() == "old,complete\n"
    assert _leftovers(tmp_path) == []
    q = tmp_path / "new.csv"
    with pytest.raises(RuntimeError):
        with atomic_open(q) as fh:
            fh.write("partial")
            raise RuntimeError("disk full")
    assert not q.exists() and _leftovers(tmp_path) == []


def test_unserialisable_json_leaves_the_file(tmp_path):
    p = tmp_path / "m.json"
    write_json(p, {"ok": True})
    with pytest.raises(TypeError):
        write_json(p, {"bad": object()})
    assert json.loads(p.read_text()) == {"ok": True}


def test_check_writable(tmp_path):
    d = check_writable(tmp_path / "new" / "deeper")
    assert d.is_dir() and list(d.iterdir()) == []
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError, match=r"cannot write to the output folder .*file/sub"):
        check_writable(blocker / "sub")
    with pytest.raises(OSError, match="it is a file, not a folder"):
        check_writable(blocker)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(PermissionError, match="cannot write to the output folder"):
            check_writable(ro)
    finally:
        ro.chmod(0o700)


def test_remove(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.write_text("x")
    (tmp_path / "d").mkdir()
    remove(a, b, tmp_path / "d")
    assert not a.exists() and (tmp_path / "d").is_dir()
