"""Tests of ``python -m admit_course angles``."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from admit_course.cli import main
from admit_course.commands.angles import columns

REPO = Path(__file__).resolve().parents[1]
FIG8 = REPO / "data" / "recordings" / "fig8_static.csv"
KINECT = Path(__file__).resolve().parents[2] / "shared" / "kinect"


def test_columns():
    cols = columns()
    assert cols[0] == "t" and len(cols) == 1 + 14 + 14
    assert cols[1:8] == ["shoulder_yaw", "shoulder_pitch", "shoulder_roll", "elbow_pitch", "elbow_roll", "wrist_yaw", "wrist_pitch"]
    assert cols[8:15] == ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]
    assert cols[15] == "shoulder_yaw_vel" and cols[-1] == "w2_vel"


def test_angles_writes_csv(tmp_path, capsys):
    out = tmp_path / "a.csv"
    assert main(["angles", str(FIG8), "--out", str(out), "--rate", "50"]) == 0
    assert "no target outside the joint limits" in capsys.readouterr().out
    header = out.read_text().splitlines()[0].split(",")
    assert header == columns()
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape[1] == 29 and np.allclose(np.diff(data[:, 0]), 0.02, atol=1e-6)
    assert np.all(np.isfinite(data))
    # e1 = pi - elbow pitch (the mapping table), static arm: elbow at 160 degrees
    np.testing.assert_allclose(data[:, 11], np.pi - data[:, 4], atol=2e-6)
    assert np.median(data[:, 11]) == pytest.approx(0.35, abs=0.03)


def test_velocity_columns_are_the_derivatives(tmp_path):
    """The ``*_vel`` columns against finite differences of the position columns (Fig. 9, moving)."""
    out = tmp_path / "v.csv"
    assert main(["angles", str(REPO / "data" / "recordings" / "fig9_elbow.csv"), "--out", str(out), "--rate", "200"]) == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    pos, vel = data[:, 1:15], data[:, 15:29]
    assert np.abs(vel[:, 3]).max() > 0.3  # the elbow moves
    fd = np.gradient(pos, data[:, 0], axis=0)
    assert np.abs(fd - vel)[1:-1].max() < 2e-3
    np.testing.assert_allclose(vel[:, 10], -vel[:, 3], atol=2e-6)  # e1 = pi - elbow pitch


def test_options_and_report(tmp_path):
    import json

    out, rep = tmp_path / "o.csv", tmp_path / "r.json"
    assert main(["angles", str(FIG8), "--out", str(out), "--missing", "hold", "--causal", "--report", str(rep)]) == 0
    r = json.loads(rep.read_text())
    assert r["conditioning"]["policy"] == "hold" and r["conditioning"]["smoother"] is False


def test_left_arm_and_subprocess(tmp_path):
    out = tmp_path / "l.csv"
    r = subprocess.run([sys.executable, "-m", "admit_course", "angles", str(FIG8), "--out", str(out), "--arm", "left"],
                       capture_output=True, text=True, cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.is_file()


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_bad_files_exit_nonzero_with_one_line(tmp_path, capsys):
    out = tmp_path / "o.csv"
    assert main(["angles", str(tmp_path / "missing.csv"), "--out", str(out)]) != 0
    assert "not found" in _one_line_error(capsys)
    bad = tmp_path / "trunc.csv"
    lines = FIG8.read_text().splitlines()
    bad.write_text("\n".join(lines[:20] + [lines[20][:300]]) + "\n")
    assert main(["angles", str(bad), "--out", str(out)]) != 0
    assert "line 21: expected 101 fields" in _one_line_error(capsys)
    nan = tmp_path / "nan.csv"
    f = lines[15].split(",")
    f[1 + 4 * 9] = "nan"  # ElbowRight x, state 2
    nan.write_text("\n".join(lines[:15] + [",".join(f)] + lines[16:]) + "\n")
    assert main(["angles", str(nan), "--out", str(out)]) != 0
    assert "joint ElbowRight: non-finite coordinates" in _one_line_error(capsys)
    assert main(["angles", str(FIG8), "--out", str(out), "--rate", "-1"]) != 0
    assert "--rate must be a positive" in _one_line_error(capsys)
    assert main(["angles", str(FIG8), "--out", str(out), "--rate", "1e7"]) != 0  # a typo, not 100 GB
    assert "at most 1e+06" in _one_line_error(capsys)
    copy = tmp_path / "in.csv"
    copy.write_bytes(FIG8.read_bytes())
    assert main(["angles", str(copy), "--out", str(copy)]) != 0
    assert "is the input file" in _one_line_error(capsys)
    assert copy.read_bytes() == FIG8.read_bytes()
    assert not out.exists()


def test_untracked_arm_exits_nonzero(tmp_path, capsys):
    """A recording where the arm is never tracked cannot give a trajectory: one clear line."""
    lines = FIG8.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")] + [lines[len([l for l in lines if l.startswith('#')])]]
    body = lines[len(head):]
    new = []
    for ln in body:
        f = ln.split(",")
        f[1 + 4 * 9: 1 + 4 * 9 + 4] = ["nan", "nan", "nan", "0"]  # ElbowRight not tracked
        new.append(",".join(f))
    p = tmp_path / "untracked.csv"
    p.write_text("\n".join(head + new) + "\n")
    assert main(["angles", str(p), "--out", str(tmp_path / "o.csv")]) != 0
    err = _one_line_error(capsys)
    assert f"{p}: shoulder_yaw, shoulder_pitch" in err   # the file, then every angle without a sample
    assert "no valid sample in the whole recording (295 frames): ElbowRight never tracked" in err


def test_real_recording(tmp_path):
    src = KINECT / "Ges06_chickenwing.csv"
    if not src.is_file():
        pytest.skip("../shared/kinect is absent")
    out = tmp_path / "c.csv"
    assert main(["angles", str(src), "--out", str(out), "--rate", "30"]) == 0
    assert np.all(np.isfinite(np.loadtxt(out, delimiter=",", skiprows=1)))


# ----------------------------------------------------------------------------- gaps, units, outliers, atomic output
SHIPPED_KINECT = REPO / "data" / "kinect" / "Ges01_wavehand.csv"


def _kinect_variant(tmp_path, name, fix):
    """The shipped Kinect recording, each line's fields changed by ``fix(k, fields)``."""
    out = []
    for k, ln in enumerate(SHIPPED_KINECT.read_text().splitlines()):
        f = ln.split(",")
        fix(k, f)
        out.append(",".join(f))
    p = tmp_path / name
    p.write_text("\n".join(out) + "\n")
    return p


def _pause(seconds):
    def fix(k, f):
        if k >= 77:
            f[0] = str(int(f[0]) + int(seconds * 1e7))
    return fix


def test_gap_refused_or_held(tmp_path, capsys):
    src = _kinect_variant(tmp_path, "gap.csv", _pause(3600.0))   # an hour: was 5.7e8 rad and a 1.26 GB file
    out = tmp_path / "o.csv"
    assert main(["angles", str(src), "--out", str(out), "--arm", "left"]) == 2
    err = _one_line_error(capsys)
    assert f"{src}: frame 77 (t = 3602.567 s) comes 3600.033 s after frame 76" in err   # the file, then where
    assert err.endswith("never interpolated across; --gaps hold holds the targets across it, --max-gap S bridges "
                        "gaps up to S seconds")
    assert not out.exists()
    src = _kinect_variant(tmp_path, "gap10.csv", _pause(10.0))
    rep = tmp_path / "r.json"
    assert main(["angles", str(src), "--out", str(out), "--arm", "left", "--gaps", "hold", "--report", str(rep)]) == 0
    assert "1 gap(s) longer than 0.2 s: targets HELD across them" in capsys.readouterr().out
    import json

    r = json.loads(rep.read_text())
    assert r["continuous"] is False and r["gaps"]["held"][0]["after"] == 77
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.abs(data[:, 1:8]).max() < np.pi   # human angles: no swing
    assert main(["angles", str(src), "--out", str(out), "--arm", "left", "--max-gap", "20"]) == 0   # bridged, as asked
    assert main(["angles", str(src), "--out", str(out), "--max-gap", "0"]) == 2
    assert "--max-gap must be a positive" in _one_line_error(capsys)


def test_wrong_time_unit(tmp_path, capsys):
    def to_ms(k, f):
        f[0] = repr(int(f[0]) / 1e4)
    src = _kinect_variant(tmp_path, "ms.csv", to_ms)
    out = tmp_path / "o.csv"
    assert main(["angles", str(src), "--out", str(out)]) == 2
    assert "the timestamps are not in Kinect ticks" in (err := _one_line_error(capsys))
    assert err.endswith("(time unit 'ms'); pass --time-unit ms") and "time_unit=" not in err
    assert main(["angles", str(src), "--out", str(out), "--time-unit", "ms"]) == 0


def test_outlier_removed_and_counted(tmp_path, capsys):
    col = 1 + 4 * 5   # ElbowLeft x

    def spike(k, f):
        if k == 77:
            f[col] = repr(float(f[col]) + 0.5)
    src = _kinect_variant(tmp_path, "spike.csv", spike)
    assert main(["angles", str(src), "--out", str(tmp_path / "o.csv"), "--arm", "left"]) == 0
    assert "1 joint sample(s) faster than 10 m/s removed as outliers" in capsys.readouterr().out


def test_interrupted_write_leaves_no_truncated_csv(tmp_path, capsys, monkeypatch):
    """Before: Ctrl-C during the write left a truncated CSV with a valid header."""
    out = tmp_path / "o.csv"
    out.write_text("previous,complete\n")
    real = np.savetxt

    def interrupted(fh, data, **kw):
        real(fh, data[:3], **kw)   # the header and three rows are out...
        raise KeyboardInterrupt    # ...when Ctrl-C arrives

    monkeypatch.setattr(np, "savetxt", interrupted)
    assert main(["angles", str(FIG8), "--out", str(out), "--rate", "50"]) == 130
    assert "interrupted" in _one_line_error(capsys)
    assert out.read_text() == "previous,complete\n"
    assert [p.name for p in tmp_path.iterdir()] == ["o.csv"]   # no temporary file left
    monkeypatch.setattr(np, "savetxt", real)
    out.unlink()
    monkeypatch.setattr(np, "savetxt", interrupted)
    assert main(["angles", str(FIG8), "--out", str(out)]) == 130
    assert not out.exists()


def test_unwritable_out_is_found_before_the_work(tmp_path, capsys, monkeypatch):
    import admit_course.teleop.pipeline as pipeline

    def never(*a, **k):
        raise AssertionError("the recording was processed before the output was checked")

    monkeypatch.setattr(pipeline, "teleop_trajectory", never)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["angles", str(FIG8), "--out", str(blocker / "o.csv")]) == 2
    assert "cannot write to the folder of --out" in _one_line_error(capsys)
    assert main(["angles", str(FIG8), "--out", str(tmp_path / "o.csv"), "--report", str(blocker / "r.json")]) == 2
    assert "cannot write to the folder of --report" in _one_line_error(capsys)
    assert main(["angles", str(FIG8), "--out", str(tmp_path)]) == 2
    assert "is a folder" in _one_line_error(capsys)


def test_a_rate_below_two_rows_is_refused(tmp_path, capsys):
    out = tmp_path / "o.csv"
    for rate in ("1e-9", "0.19"):
        assert main(["angles", str(SHIPPED_KINECT), "--out", str(out), "--rate", rate]) == 2
        assert (f"{SHIPPED_KINECT}: --rate {float(rate):g} Hz gives 1 row over the recording's 5.16693 s; at least 2 "
                f"are needed: --rate >= 0.193538 Hz") in _one_line_error(capsys)
    assert not out.exists()
    assert main(["angles", str(SHIPPED_KINECT), "--out", str(out), "--rate", "0.2"]) == 0
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape[0] == 2


def test_an_explicit_time_unit_is_named_as_the_cause(tmp_path, capsys):
    out = tmp_path / "o.csv"
    assert main(["angles", str(SHIPPED_KINECT), "--out", str(out), "--time-unit", "s"]) == 2
    err = _one_line_error(capsys)
    assert f"{SHIPPED_KINECT}: --time-unit s: the timestamps are not in seconds" in err
    assert "in that unit the recording lasts 5.17e+07 s and --rate 100 Hz would give 5.17e+09 rows; pass --time-unit tick" in err
    assert "lower the rate" not in err
    assert main(["angles", str(SHIPPED_KINECT), "--out", str(out), "--time-unit", "ms"]) == 2
    err = _one_line_error(capsys)
    assert "--time-unit ms: the timestamps are not in milliseconds" in err
    assert "in that unit the recording has a gap longer than --max-gap 0.2 s; pass --time-unit tick" in err
    assert not out.exists()


def test_time_unit_on_an_ntu_file_names_the_flag(tmp_path, capsys):
    p = tmp_path / "S001.skeleton"
    p.write_text("2\n0\n0\n")       # two frames without a body: readable, no timestamps
    assert main(["angles", str(p), "--out", str(tmp_path / "o.csv"), "--time-unit", "ms"]) == 2
    err = _one_line_error(capsys)
    assert err.endswith(f"{p}: an NTU .skeleton file has no timestamps (frames are 1/30 s apart): --time-unit ms does "
                        f"not apply") and "time_unit=" not in err


# ----------------------------------------------------------------------------- outputs that are theirs
def test_out_naming_a_device_or_fifo_is_refused(tmp_path, capsys):
    """Before: --out /dev/null (as root) replaced the device by a regular file holding the CSV, and
    --out /dev/stdout did the same while the summary said '-> /dev/stdout'."""
    import os
    import stat

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    null, stdout = tmp_path / "null", tmp_path / "stdout"
    null.symlink_to("/dev/null")             # the devices through links in tmp_path: a regression here
    stdout.symlink_to("/dev/stdout")         # replaces a link, never the machine's /dev/null
    for target in (str(null), str(stdout), str(fifo)):
        assert main(["angles", str(FIG8), "--out", target, "--rate", "50"]) == 2
        assert "not a regular file" in _one_line_error(capsys)
        assert main(["angles", str(FIG8), "--out", str(tmp_path / "o.csv"), "--report", target]) == 2
        assert "--report" in _one_line_error(capsys)
    assert null.is_symlink() and stdout.is_symlink() and stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert not (tmp_path / "o.csv").exists()


def test_table_and_report_are_replaced_together(tmp_path, capsys, monkeypatch):
    """Before: on a full disk the new table was in place while the report still held the previous
    run's: a stale pair."""
    import os

    from admit_course import atomic

    out, rep = tmp_path / "o.csv", tmp_path / "r.json"
    out.write_text("old table\n")
    rep.write_text('{"old": true}')
    real = atomic.OutputSet.write_text

    def disk_full(self, path, text):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.OutputSet, "write_text", disk_full)
    assert main(["angles", str(FIG8), "--out", str(out), "--report", str(rep), "--rate", "50"]) == 2
    assert "No space left" in _one_line_error(capsys)
    assert (out.read_text(), rep.read_text()) == ("old table\n", '{"old": true}')   # the previous pair, whole
    assert sorted(os.listdir(tmp_path)) == ["o.csv", "r.json"]
    monkeypatch.setattr(atomic.OutputSet, "write_text", real)
    assert main(["angles", str(FIG8), "--out", str(out), "--report", str(rep), "--rate", "50"]) == 0
    assert out.read_text().startswith("t,") and '"frames"' in rep.read_text()


@pytest.mark.parametrize("rate", ["1e308", "3e6", "inf", "nan", "-5"])
def test_a_rate_beyond_the_bound_is_refused(tmp_path, capsys, rate):
    """Before: --rate 1e308 ended in an OverflowError traceback; --rate 3e6 wrote 68,139 of
    102,209 rows with the previous row's time (6 decimals)."""
    assert main(["angles", str(FIG8), "--out", str(tmp_path / "o.csv"), "--rate", rate]) == 2
    assert "--rate must be a positive number of Hz, at most 1e+06" in _one_line_error(capsys)
    assert not (tmp_path / "o.csv").exists()


def test_times_have_enough_digits_for_the_rate(tmp_path):
    """At the highest rate every row's time differs from the one before (1 MHz: 8 decimals)."""
    from admit_course.commands.angles import time_decimals
    from admit_course.teleop.skeleton import load_recording, save_recording, Recording

    assert time_decimals(100.0) == 6 and time_decimals(1e6) == 8
    rec = load_recording(FIG8)
    short = Recording(rec.t[:3], rec.positions[:3], rec.states[:3], {})    # 0.067 s: 66,667 rows at 1 MHz
    src = save_recording(short, tmp_path / "short.csv")
    out = tmp_path / "o.csv"
    assert main(["angles", str(src), "--out", str(out), "--rate", "1e6"]) == 0
    t = np.loadtxt(out, delimiter=",", skiprows=1, usecols=0)
    assert t.size > 60_000 and np.all(np.diff(t) > 0)


# ----------------------------------------------------------------------------- no silent bridging at the ends
@pytest.mark.parametrize("end", ["first", "last"])
def test_an_untracked_end_is_refused_or_trimmed_with_its_range(tmp_path, capsys, end):
    """Before: the arm untracked for the recording's first (or last) 3 s: exit 0, '630 invalid
    angle samples bridged', a report saying continuous, up to 0.15 rad of invented motion."""
    import json

    n = len(SHIPPED_KINECT.read_text().splitlines())

    def untracked(k, f):
        if (k < 90) if end == "first" else (k >= n - 90):
            for j in (4, 5, 6, 7):                          # the left shoulder, elbow, wrist and hand
                f[1 + 4 * j: 1 + 4 * j + 4] = ["nan", "nan", "nan", "0"]

    src = _kinect_variant(tmp_path, f"untracked_{end}.csv", untracked)
    out, rep = tmp_path / "o.csv", tmp_path / "r.json"
    assert main(["angles", str(src), "--out", str(out), "--arm", "left"]) == 2
    err = _one_line_error(capsys)
    assert f"{src}: " in err and f"no valid sample over the recording's {end} 3.0" in err
    assert "--ends trim cuts the recording" in err and not out.exists()
    assert main(["angles", str(src), "--out", str(out), "--arm", "left", "--ends", "trim", "--report", str(rep)]) == 0
    said = capsys.readouterr().out
    assert "untracked ends TRIMMED: kept t = " in said
    cut = json.loads(rep.read_text())["conditioning"]["trimmed"]
    assert (cut["cut_start_s"] if end == "first" else cut["cut_end_s"]) == pytest.approx(3.0, abs=0.15)   # 90 frames of a jittery 30 Hz
    t = np.loadtxt(out, delimiter=",", skiprows=1, usecols=0)
    assert t[0] == pytest.approx(cut["t_start"], abs=1e-6) and t[-1] <= cut["t_end"] + 1e-9
