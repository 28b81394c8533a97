"""Tests of admit_course.atomic: complete files or none, unwritable folders found first."""
import json
import os
from pathlib import Path

import numpy as np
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


def test_save_figure_is_atomic(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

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
    monkeypatch.setattr(FigureCanvasAgg, "print_png", lambda self, fh, **kw: broken(fh))   # a plain PNG's writer
    for dpi in (None, 50):   # the plain PNG (drawn by the canvas) and one at another dpi (savefig)
        with pytest.raises(KeyboardInterrupt):
            save_figure(fig, path, **({"dpi": dpi} if dpi else {}))
        assert path.read_bytes() == old and sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    plt.close(fig)


def _figure(layout):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 3.5), dpi=80, layout=layout)
    axes = fig.subplots(2, 1, sharex=True)
    t = np.linspace(0.0, 3.0, 2000)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin((k + 1) * t), label=r"$\hat{\tau}_%d$" % k)
        ax.set_ylabel("torque (N m)")
        ax.legend()
    fig.suptitle("τ̂ against τ_ext")
    return fig


@pytest.mark.parametrize("layout", ["constrained", None])
@pytest.mark.parametrize("kwargs", [{}, {"dpi": 80}, {"dpi": 50}, {"bbox_inches": "tight"}])
def test_save_figure_writes_the_file_savefig_writes(tmp_path, layout, kwargs):
    """A PNG drawn once by the canvas (with the layout engine in that draw) is byte for byte what
    ``savefig`` writes (which lays the figure out in a pass of its own first); options the canvas
    does not take (another dpi, a tight box) go through ``savefig``. The figure keeps its canvas
    and layout engine. Reference: ``savefig`` on an identical figure."""
    import io

    path = save_figure(fig := _figure(layout), tmp_path / "fig.png", **kwargs)
    canvas, engine = fig.canvas, fig.get_layout_engine()
    ref = io.BytesIO()
    _figure(layout).savefig(ref, format="png", **kwargs)
    assert path.read_bytes() == ref.getvalue()
    assert fig.canvas is canvas and fig.get_layout_engine() is engine
    assert save_figure(fig, tmp_path / "again.png", **kwargs).read_bytes() == ref.getvalue()   # saved twice: the same
    if layout == "constrained" and not kwargs:   # the check sees a different figure: another layout
        other = io.BytesIO()
        _figure(None).savefig(other, format="png")
        assert other.getvalue() != path.read_bytes()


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


# ----------------------------------------------------------------------------- outputs that are theirs
def test_a_device_fifo_or_socket_is_never_replaced(tmp_path):
    """Before: an atomic write onto /dev/null (as root) replaced the device node by a regular file."""
    import socket
    import stat

    from admit_course.atomic import OutputSet, check_target

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    sock_path = tmp_path / "s.sock"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    link = tmp_path / "null-link"
    link.symlink_to("/dev/null")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    stdout = tmp_path / "stdout-link"
    stdout.symlink_to("/proc/self/fd/1")
    try:
        with pytest.raises(ValueError, match="character device, not a regular file"):
            check_target(Path("/dev/null"), "--out")     # only checked here: a failing write would replace it
        # writes are tried only on names in tmp_path (a regression replaces a link, never a device)
        for target, kind in ((fifo, "FIFO"), (sock_path, "socket"), (link, "character device"),
                             (dangling, "symlink to nothing"), (stdout, "not a regular file")):
            with pytest.raises(ValueError, match=kind):
                check_target(target, "--out")
            with pytest.raises(ValueError, match=kind):
                write_text(target, "x")
            with pytest.raises(ValueError, match=kind):
                OutputSet([tmp_path / "ok.txt", target])
        assert stat.S_ISFIFO(os.stat(fifo).st_mode) and stat.S_ISCHR(os.stat("/dev/null").st_mode)
        assert link.is_symlink() and not (tmp_path / "ok.txt").exists()
    finally:
        sock.close()
    # a symlink to a regular file is followed: the file it names is replaced, the link kept
    real = tmp_path / "real.txt"
    real.write_text("old")
    alias = tmp_path / "alias.txt"
    alias.symlink_to(real)
    write_text(alias, "new")
    assert alias.is_symlink() and real.read_text() == "new"


def test_output_set_is_replaced_together(tmp_path, monkeypatch):
    """Before: a failure while writing the second file left the new first file beside the old second."""
    from admit_course.atomic import OutputSet

    a, b = tmp_path / "o.csv", tmp_path / "r.json"
    a.write_text("old table")
    b.write_text("old report")
    with pytest.raises(OSError, match="No space"):
        with OutputSet([a, b]) as out:
            out.write_text(a, "new table")
            with out.open(b) as fh:
                fh.write("new rep")
                raise OSError(28, "No space left on device")
    assert (a.read_text(), b.read_text()) == ("old table", "old report")
    assert _leftovers(tmp_path) == []
    with OutputSet([a, b]) as out:
        out.write_text(a, "new table")
        out.write_text(b, "new report")
    assert (a.read_text(), b.read_text()) == ("new table", "new report")
    # a rename that fails part-way: no file of the set survives (neither the new first nor the old second)
    from admit_course import atomic

    real_rename = atomic._rename
    calls = []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(5, "Input/output error")
        real_rename(src, dst)

    monkeypatch.setattr(atomic, "_rename", second_fails)
    with pytest.raises(OSError):
        with OutputSet([a, b]) as out:
            out.write_text(a, "newer table")
            out.write_text(b, "newer report")
    monkeypatch.setattr(atomic, "_rename", real_rename)
    assert calls == [a, b]
    assert not a.exists() and not b.exists() and _leftovers(tmp_path) == []
    with pytest.raises(RuntimeError, match="incomplete"):
        with OutputSet([a, b]) as out:
            out.write_text(a, "only one")
    assert not a.exists() and _leftovers(tmp_path) == []


def test_the_temporary_file_of_a_killed_write_is_removed_by_the_next_run(tmp_path):
    """Before: a SIGKILL during a write left a hidden .NAME.XXXX.tmp that no later run removed."""
    import signal
    import subprocess
    import sys
    import time

    from admit_course import atomic

    code = ("import sys, time\nfrom admit_course.atomic import atomic_open\n"
            "with atomic_open(sys.argv[1]) as fh:\n    fh.write('half'); fh.flush(); print('writing', flush=True)\n"
            "    time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "out.csv")], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    left = _leftovers(tmp_path)
    assert len(left) == 1 and left[0].startswith(".out.csv.")
    old_style = tmp_path / ".old.json.abcd1234.tmp"     # the name without a process id, untouched for two hours
    old_style.write_text("x")
    os.utime(old_style, (time.time() - 7200, time.time() - 7200))
    mine = tmp_path / f".mine.csv.{os.getpid()}-zz.tmp"  # this process's own write in progress: kept
    mine.write_text("x")
    atomic._SWEPT.discard(os.path.abspath(tmp_path))
    write_text(tmp_path / "other.txt", "a later run into the folder")
    assert _leftovers(tmp_path) == [mine.name]
    assert not (tmp_path / "out.csv").exists()


_KILLED_SET = """
import os, signal, sys
from pathlib import Path
from admit_course import atomic

k, paths = int(sys.argv[1]), [Path(a) for a in sys.argv[2:]]
real, count = os.replace, [0]

def rename(tmp, path):
    if Path(path) in paths:                       # a rename of the set's files (not of a journal)
        if count[0] == k:
            os.kill(os.getpid(), signal.SIGKILL)     # killed just before rename number k
        count[0] += 1
    real(tmp, path)

atomic.os.replace = rename
if k == len(paths):                               # after the last rename, before the journals go
    atomic.os.unlink = lambda *a, **kw: os.kill(os.getpid(), signal.SIGKILL)
with atomic.OutputSet(paths) as out:
    for p in paths:
        out.write_text(p, "new " + p.name)
"""


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_a_set_killed_between_two_renames_is_detected_and_finished_by_the_next_run(tmp_path, k):
    """Before: a SIGKILL between two renames of an output set left the new table beside the old
    report, and nothing marked it. Now the set's journal marks it (incomplete_sets) and the next
    write into the folder finishes the renames: the set is the new one, whole, in two folders too."""
    import signal
    import subprocess
    import sys

    from admit_course import atomic

    other = tmp_path / "reports"
    other.mkdir()
    paths = [tmp_path / "o.csv", tmp_path / "run.npz", other / "r.json"]
    for p in paths:
        p.write_text("old " + p.name)
    proc = subprocess.run([sys.executable, "-c", _KILLED_SET, str(k), *map(str, paths)], timeout=120)
    assert proc.returncode == -signal.SIGKILL
    texts = [p.read_text() for p in paths]
    assert texts == ["new " + p.name for p in paths[:k]] + ["old " + p.name for p in paths[k:]]   # mixed, as killed
    assert atomic.incomplete_sets(tmp_path) and atomic.incomplete_sets(other)
    atomic._SWEPT.discard(os.path.abspath(tmp_path))
    write_text(tmp_path / "next.txt", "a later run into the folder")           # its first write recovers
    assert [p.read_text() for p in paths] == ["new " + p.name for p in paths]
    assert atomic.incomplete_sets(tmp_path) == [] and atomic.incomplete_sets(other) == []
    assert _leftovers(tmp_path) == [] and _leftovers(other) == []


def test_a_set_killed_before_its_journal_keeps_the_old_set(tmp_path):
    """Killed while the files are still being written (no journal yet): the old set stays whole and
    the next run removes the temporary files."""
    import signal
    import subprocess
    import sys

    from admit_course import atomic

    paths = [tmp_path / "o.csv", tmp_path / "r.json"]
    for p in paths:
        p.write_text("old " + p.name)
    code = _KILLED_SET.replace("with atomic.OutputSet(paths) as out:\n    for p in paths:\n        out.write_text(p, \"new \" + p.name)",
                               "with atomic.OutputSet(paths) as out:\n    out.write_text(paths[0], 'new')\n"
                               "    os.kill(os.getpid(), signal.SIGKILL)")
    assert "os.kill(os.getpid(), signal.SIGKILL)\n" in code.split("atomic.OutputSet")[1]
    proc = subprocess.run([sys.executable, "-c", code, "0", *map(str, paths)], timeout=120)
    assert proc.returncode == -signal.SIGKILL
    assert atomic.incomplete_sets(tmp_path) == [] and len(_leftovers(tmp_path)) == 1
    atomic._SWEPT.discard(os.path.abspath(tmp_path))
    write_text(tmp_path / "next.txt", "a later run")
    assert [p.read_text() for p in paths] == ["old " + p.name for p in paths] and _leftovers(tmp_path) == []
