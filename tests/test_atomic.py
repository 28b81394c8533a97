"""Tests of admit_course.atomic: complete files or none, unwritable folders found first."""
import json
import os

import pytest

from admit_course.atomic import atomic_open, check_writable, remove, save_figure, write_json, write_text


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


def test_save_figure_is_atomic(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    path = save_figure(fig, tmp_path / "fig.png")
    old = path.read_bytes()
    assert old[:8] == b"\x89PNG\r\n\x1a\n"
    ax.plot([0, 1], [1, 0])

    def broken(fh, **kw):     # a figure that fails half-way through writing
        fh.write(b"\x89PNG half")
        raise KeyboardInterrupt

    fig.savefig = broken
    with pytest.raises(KeyboardInterrupt):
        save_figure(fig, path)
    assert path.read_bytes() == old and sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    plt.close(fig)


def test_the_package_writes_its_outputs_only_through_atomic():
    """No experiment, command or loader writes a result file in place (savefig, open(..., "w"),
    write_text, json.dump): a Ctrl-C or a full disk could leave a half file that looks complete."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "admit_course"
    pattern = re.compile(r"\.savefig\(\s*(out|path|Path)|open\([^)]*[\"']w|\.write_text\(|json\.dump\(")
    offenders = []
    for sub in ("experiments", "commands", "loop", "teleop"):
        for f in sorted((root / sub).rglob("*.py")):
            for k, line in enumerate(f.read_text().splitlines(), 1):
                if pattern.search(line) and "atomic" not in line:
                    offenders.append(f"{f.relative_to(root)}:{k}: {line.strip()}")
    assert offenders == []
