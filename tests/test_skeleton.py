"""Tests of admit_course.teleop.skeleton: schema, Recording, the three loaders and the writer."""
from pathlib import Path

import numpy as np
import pytest

from admit_course.teleop.skeleton import (
    INFERRED, JOINT_INDEX, JOINTS, N_JOINTS, NOT_TRACKED, TRACKED, Recording, SkeletonFormatError,
    TimeUnitError, detect_format, frame_rate_problem, load_ntu, load_recording, reject_jumps, save_recording,
)

SHARED = Path(__file__).resolve().parents[2] / "shared"
KINECT = SHARED / "kinect"
REAL = ["Ges01_wavehand.csv", "Ges06_chickenwing.csv"]
REPO = Path(__file__).resolve().parents[1]


def _rec(T=5, seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.normal(0, 0.3, (T, N_JOINTS, 3)) + [0, 0, 3]
    st = np.full((T, N_JOINTS), TRACKED)
    st[1 % T, 3] = INFERRED
    st[-1, 7] = NOT_TRACKED
    pos[-1, 7] = np.nan
    return Recording(np.arange(T) / 30.0, pos, st, {"note": "test"})


def _kinect_line(ticks, pos, st):
    fields = [str(ticks)]
    for j in range(N_JOINTS):
        fields += [repr(float(c)) for c in pos[j]] + [str(int(st[j]))]
    return ",".join(fields) + ","


def test_schema_matches_kinect_v2_sdk_order():
    assert N_JOINTS == 25 and len(set(JOINTS)) == 25
    assert JOINT_INDEX["SpineBase"] == 0 and JOINT_INDEX["ShoulderRight"] == 8
    assert JOINT_INDEX["SpineShoulder"] == 20 and JOINT_INDEX["ThumbRight"] == 24
    assert (NOT_TRACKED, INFERRED, TRACKED) == (0, 1, 2)


def test_admit_roundtrip(tmp_path):
    rec = _rec()
    p = save_recording(rec, tmp_path / "r.csv", meta={"seed": 3}, decimals=6)
    assert detect_format(p) == "admit"
    back = load_recording(p)
    np.testing.assert_allclose(back.t, rec.t, atol=1e-6)
    np.testing.assert_allclose(back.positions, rec.positions, atol=1e-6)  # NaN == NaN here
    np.testing.assert_array_equal(back.states, rec.states)
    assert back.meta["seed"] == "3" and back.meta["note"] == "test" and back.meta["format"] == "admit"


def test_kinect_csv_synthetic(tmp_path):
    rec = _rec(3)
    pos = np.nan_to_num(rec.positions)
    lines = [_kinect_line(1000 + 333333 * k, pos[k], rec.states[k]) for k in range(3)]
    p = tmp_path / "k.csv"
    p.write_text("\n".join(lines) + "\n")
    assert detect_format(p) == "kinect_csv"
    r = load_recording(p)
    np.testing.assert_allclose(r.t, [0, 0.0333333, 0.0666666])
    p.write_text("\n\n" + p.read_text())  # leading blank lines: skipped by detection and loader
    assert detect_format(p) == "kinect_csv"
    np.testing.assert_array_equal(load_recording(p).positions, r.positions)
    np.testing.assert_allclose(r.positions, pos)
    np.testing.assert_array_equal(r.states, rec.states)


def _ntu_text(frames, bodies=1):
    out = [str(len(frames))]
    for pos in frames:
        out.append(str(bodies))
        for b in range(bodies):
            out.append("72057594037931101 0 1 1 1 1 0 0.1 0.2 2")
            out.append("25")
            for j in range(N_JOINTS):
                x, y, z = pos[j] + b
                out.append(f"{x} {y} {z} 100 200 300 400 0.1 0.2 0.3 0.4 2")
    return "\n".join(out) + "\n"


def test_ntu_format(tmp_path):
    rec = _rec(4)
    pos = np.nan_to_num(rec.positions)
    p = tmp_path / "S001C001P001R001A001.skeleton"
    p.write_text(_ntu_text(pos, bodies=2))
    assert detect_format(p) == "ntu"
    r = load_recording(p)
    np.testing.assert_allclose(r.positions, pos)
    np.testing.assert_allclose(r.t, np.arange(4) / 30)
    r1 = load_ntu(p, body=1)
    np.testing.assert_allclose(r1.positions, pos + 1)


def test_ntu_missing_body_is_untracked(tmp_path):
    pos = np.nan_to_num(_rec(2).positions)
    text = _ntu_text(pos).split("\n")
    text[1] = "0"  # frame 0 has no body: remove its 27 lines
    del text[2:2 + 27]
    p = tmp_path / "x.skeleton"
    p.write_text("\n".join(text))
    r = load_recording(p)
    assert np.all(r.states[0] == NOT_TRACKED) and np.all(np.isnan(r.positions[0]))
    np.testing.assert_allclose(r.positions[1], pos[1])


def test_ntu_truncated(tmp_path):
    pos = np.nan_to_num(_rec(2).positions)
    text = _ntu_text(pos)
    p = tmp_path / "t.skeleton"
    p.write_text(text[: len(text) // 2])
    with pytest.raises(SkeletonFormatError, match=r"(truncated|expected 12 fields)"):
        load_recording(p)


@pytest.mark.parametrize("mutate, match", [
    (lambda L: L[:1] + [L[1][: len(L[1]) // 2]], r"line 2: expected 101 fields .*truncated"),
    (lambda L: [L[0] + "5,"], r"line 1: expected 101 fields \(timestamp \+ 25 joints x 4\), found 102$"),
    (lambda L: [L[0].replace(",2,", ",7,", 1)], r"line 1 \(frame 0\), joint SpineBase: tracking state 7"),
    (lambda L: [L[0].replace(L[0].split(",")[1], "abc", 1)], r"line 1: non-numeric field 'abc'"),
    (lambda L: [L[0].replace(L[0].split(",")[5], "nan", 1)], r"frame 0\), joint SpineMid: non-finite coordinates"),
    (lambda L: [L[1], L[0]], r"frame 1: time .* does not increase"),
    (lambda L: [L[0], "nan" + L[1][L[1].index(","):]], r"line 2 \(frame 1\): non-finite time 'nan'$"),
])
def test_kinect_csv_bad_input(tmp_path, mutate, match):
    rec = _rec(2)
    pos = np.nan_to_num(rec.positions)
    st = np.full((2, N_JOINTS), TRACKED)
    lines = [_kinect_line(1000 + 333333 * k, pos[k], st[k]) for k in range(2)]
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(mutate(lines)) + "\n")
    with pytest.raises(SkeletonFormatError, match=match):
        load_recording(p, "kinect_csv")


def test_byte_order_mark_is_ignored(tmp_path):
    rec = _rec(2)
    pos = np.nan_to_num(rec.positions)
    p = tmp_path / "bom.csv"
    p.write_text("\ufeff" + "\n".join(_kinect_line(1000 + 333333 * k, pos[k], rec.states[k]) for k in range(2)),
                 encoding="utf-8")
    assert detect_format(p) == "kinect_csv"
    np.testing.assert_allclose(load_recording(p).positions, pos)
    q = save_recording(rec, tmp_path / "r.csv")
    q.write_text("\ufeff" + q.read_text(encoding="utf-8"), encoding="utf-8")
    assert load_recording(q).meta["note"] == "test"


def test_ntu_body_index_checked(tmp_path):
    p = tmp_path / "x.skeleton"
    p.write_text(_ntu_text(np.nan_to_num(_rec(2).positions)))
    with pytest.raises(ValueError, match="body must be a non-negative integer index, got -1"):
        load_ntu(p, body=-1)


def test_empty_missing_and_unknown(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_recording(tmp_path / "nope.csv")
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(SkeletonFormatError, match="empty"):
        load_recording(tmp_path / "e.csv")
    (tmp_path / "w.txt").write_text("hello world\n")
    with pytest.raises(SkeletonFormatError, match="cannot detect"):
        load_recording(tmp_path / "w.txt")
    (tmp_path / "b.bin").write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(SkeletonFormatError, match="not a text file"):
        load_recording(tmp_path / "b.bin", "kinect_csv")
    with pytest.raises(ValueError, match="unknown skeleton format"):
        load_recording(tmp_path / "w.txt", "bvh")


def test_admit_bad_header_and_field_count(tmp_path):
    p = save_recording(_rec(2), tmp_path / "r.csv")
    lines = p.read_text().splitlines()
    (tmp_path / "h.csv").write_text("\n".join(["# admit-course skeleton v1", "t,x"] + lines[-2:]))
    with pytest.raises(SkeletonFormatError, match="header line"):
        load_recording(tmp_path / "h.csv")
    (tmp_path / "f.csv").write_text("\n".join(lines[:-1] + [lines[-1].rsplit(",", 3)[0]]))
    with pytest.raises(SkeletonFormatError, match=r"expected 101 fields, found 98"):
        load_recording(tmp_path / "f.csv")


def test_recording_validation():
    rec = _rec(2)
    with pytest.raises(SkeletonFormatError, match=r"positions must have shape \(2, 25, 3\)"):
        Recording(rec.t, rec.positions[:, :24], rec.states)
    with pytest.raises(SkeletonFormatError, match="strictly increasing"):
        Recording(np.array([0.0, 0.0]), rec.positions, rec.states)
    bad = rec.states.copy()
    bad[1, 4] = 5
    with pytest.raises(SkeletonFormatError, match="frame 1, joint ShoulderLeft: tracking state 5"):
        Recording(rec.t, rec.positions, bad)
    pos = rec.positions.copy()
    pos[1, 9, 2] = np.nan  # ElbowRight, tracked
    with pytest.raises(SkeletonFormatError, match=r"frame 1, joint ElbowRight: non-finite coordinates .* state 2"):
        Recording(rec.t, pos, rec.states)
    with pytest.raises(ValueError, match="unknown Kinect joint 'Elbow'"):
        rec.joint("Elbow")
    assert rec.joint("Head").shape == (2, 3) and rec.state("Head").shape == (2,)


@pytest.mark.parametrize("name", REAL)
def test_real_kinect_recordings(name):
    path = KINECT / name
    if not path.is_file():
        pytest.skip("../shared/kinect is absent")
    rec = load_recording(path)
    assert rec.meta["format"] == "kinect_csv"
    assert len(rec) >= 150 and 28 < rec.rate < 31
    assert np.all(np.isfinite(rec.positions))
    assert np.all(np.diff(rec.t) > 0.02) and np.all(np.diff(rec.t) < 0.1)
    # the person stands about 2.6 m in front of the sensor, right shoulder at camera +x
    assert 2.0 < np.median(rec.joint("SpineMid")[:, 2]) < 3.5
    assert np.median(rec.joint("ShoulderRight")[:, 0]) > np.median(rec.joint("ShoulderLeft")[:, 0])


def test_shipped_recordings_load():
    for name in ("fig8_static", "fig9_elbow"):
        rec = load_recording(REPO / "data" / "recordings" / f"{name}.csv")
        truth = np.loadtxt(REPO / "data" / "recordings" / f"{name}_truth.csv", delimiter=",", skiprows=1)
        assert truth.shape == (len(rec), 8)
        assert np.all(np.abs(rec.t - truth[:, 0]) < 0.01)
        assert rec.meta["truth"] == f"{name}_truth.csv"


def test_shipped_recordings_are_reproducible(tmp_path):
    """data/recordings is exactly what the seeded generator writes (no hand-edited data)."""
    from admit_course.teleop.operator import write_paper_recordings

    for name, paths in write_paper_recordings(tmp_path).items():
        for p in paths:
            assert p.read_bytes() == (REPO / "data" / "recordings" / p.name).read_bytes(), p.name


# ----------------------------------------------------------------------------- wrong time unit, jumps
from admit_course.teleop.skeleton import MAX_JOINT_SPEED, reject_jumps  # noqa: E402

SHIPPED_KINECT = REPO / "data" / "kinect" / "Ges01_wavehand.csv"
SHIPPED_ADMIT = REPO / "data" / "recordings" / "fig9_elbow.csv"


def _retimed_kinect(tmp_path, scale, name="k.csv"):
    """The shipped Kinect recording with its tick timestamps multiplied by ``scale``."""
    lines = SHIPPED_KINECT.read_text().splitlines()
    out = []
    for ln in lines:
        f = ln.split(",")
        f[0] = repr(int(f[0]) * scale) if isinstance(scale, int) else repr(float(f[0]) * scale)
        out.append(",".join(f))
    p = tmp_path / name
    p.write_text("\n".join(out) + "\n")
    return p


@pytest.mark.parametrize("scale, unit, word", [(1e-4, "ms", "milliseconds"), (0.1, "us", "microseconds"),
                                               (1e-7, "s", "seconds"), (100, "ns", "nanoseconds")])
def test_kinect_timestamps_in_the_wrong_unit_are_detected(tmp_path, scale, unit, word):
    p = _retimed_kinect(tmp_path, scale)
    with pytest.raises(TimeUnitError, match=rf"k.csv: the timestamps are not in Kinect ticks.*30 Hz.*read as "
                                            rf"{word} they give 30.3 Hz: the file's timestamps are in {word} "
                                            rf"\(time unit '{unit}'\)$") as exc:
        load_recording(p)
    assert exc.value.unit == unit   # the caller's interface adds its own way to pass it (angles: --time-unit)
    r = load_recording(p, time_unit=unit)
    ref = load_recording(SHIPPED_KINECT)
    np.testing.assert_allclose(r.t, ref.t, rtol=1e-6, atol=1e-9)
    assert r.meta["time_unit"] == unit


def test_admit_timestamps_in_milliseconds(tmp_path):
    lines = SHIPPED_ADMIT.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("t,"))
    body = []
    for ln in lines[k + 1:]:
        f = ln.split(",")
        f[0] = f"{float(f[0]) * 1000:.3f}"
        body.append(",".join(f))
    p = tmp_path / "ms.csv"
    p.write_text("\n".join(lines[: k + 1] + body) + "\n")
    with pytest.raises(SkeletonFormatError, match=r"not in seconds: .* 33.4 s \(0.03 Hz\).* in milliseconds \(time unit 'ms'\)"):
        load_recording(p)
    np.testing.assert_allclose(load_recording(p, time_unit="ms").t, load_recording(SHIPPED_ADMIT).t, atol=1e-6)
    with pytest.raises(ValueError, match="time_unit must be one of"):
        load_recording(p, time_unit="minutes")


def test_shipped_recordings_pass_the_rate_check():
    for p in [*(REPO / "data" / "kinect").glob("*.csv"), *(REPO / "data" / "recordings").glob("fig?_*[!h].csv")]:
        r = load_recording(p)
        assert 25 < r.rate < 35, p


def test_one_frame_outlier_is_rejected_and_counted():
    rec = load_recording(SHIPPED_KINECT)
    pos = rec.positions.copy()
    j = JOINT_INDEX["ElbowLeft"]
    pos[77, j, 0] += 0.5          # 0.5 m for one frame: 15 m/s out and back
    pos[120, JOINT_INDEX["WristLeft"]] = 0.0   # a joint reported at the sensor's origin
    bad = Recording(rec.t, pos, rec.states, rec.meta)
    clean, info = reject_jumps(bad, ["ElbowLeft", "WristLeft", "ShoulderLeft"])
    assert info["n_rejected"] == 2 and info["rejected"] == {"ElbowLeft": 1, "WristLeft": 1}
    assert info["max_speed_m_s"] == MAX_JOINT_SPEED == 10.0
    assert [s[:3] for s in info["samples"]] == [[77, rec.t[77], "ElbowLeft"], [120, rec.t[120], "WristLeft"]]
    assert clean.states[77, j] == NOT_TRACKED and np.all(np.isnan(clean.positions[77, j]))
    keep = np.ones(len(rec), bool)
    keep[[77, 120]] = False
    np.testing.assert_array_equal(clean.positions[keep], rec.positions[keep])
    same, info0 = reject_jumps(rec)   # the shipped recording: nothing to reject, the same object
    assert same is rec and info0["n_rejected"] == 0
    first = rec.positions.copy()
    first[0, j] += [0.0, 1.0, 0.0]  # the very first frame an outlier: still found
    _, inf1 = reject_jumps(Recording(rec.t, first, rec.states), ["ElbowLeft"])
    assert inf1["samples"][0][:1] == [0]


def test_a_jump_that_stays():
    """A displacement that stays is accepted once the time since the last plausible sample allows
    it at 10 m/s (the samples between are rejected and bridged); one that cannot be reached within
    max_gap = 0.2 s (more than 2 m) is refused: the sensor tracked another body."""
    rec = load_recording(SHIPPED_KINECT)
    pos = rec.positions.copy()
    pos[80:, JOINT_INDEX["ElbowLeft"], 2] += 1.0    # the elbow "moves" 1 m in 33 ms and stays
    _, info = reject_jumps(Recording(rec.t, pos, rec.states, rec.meta), ["ElbowLeft"])
    assert [s[0] for s in info["samples"]] == [80, 81]   # 1 m is reachable at 10 m/s after 0.1 s
    pos[80:, JOINT_INDEX["ElbowLeft"], 2] += 2.0    # 3 m: never within 0.2 s
    with pytest.raises(SkeletonFormatError, match=r"joint ElbowLeft at frame 8\d \(t = 2.\d\d\d s\) is 3.00 m from frame 79.*"
                                                  r"faster than a human joint moves \(max 10 m/s\).* within 0.2 s"):
        reject_jumps(Recording(rec.t, pos, rec.states, rec.meta), ["ElbowLeft"])
    with pytest.raises(ValueError, match="max_speed must be a finite number > 0, got 0.0"):
        reject_jumps(rec, max_speed=0)


def test_save_recording_meta_keys_round_trip_or_are_refused(tmp_path):
    rec = _rec()
    p = save_recording(rec, tmp_path / "r.csv", meta={"note": "line 1\nline 2\rline 3", "url": "http://x:80"})
    back = load_recording(p)
    assert back.meta["note"] == "line 1 line 2 line 3" and back.meta["url"] == "http://x:80"
    assert back.meta["source"] == str(p) and back.meta["format"] == "admit"
    for key in ("a\nb", "a\rb", "a:b", "", " a", "#a", "a\u2028b"):
        with pytest.raises(ValueError, match=r"meta key .* cannot be written as a '# key: value' line"):
            save_recording(rec, tmp_path / "k.csv", meta={key: "x"})
    with pytest.raises(ValueError, match="meta key 3 must be a str, got int"):
        save_recording(rec, tmp_path / "k.csv", meta={3: "x"})
    with pytest.raises(ValueError, match="meta key 'source' is reserved"):
        save_recording(rec, tmp_path / "k.csv", meta={"source": "elsewhere.csv"})
    assert not (tmp_path / "k.csv").exists()


def test_a_file_comment_does_not_rename_the_source(tmp_path):
    p = save_recording(_rec(), tmp_path / "r.csv")
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:1] + ["# source: other.csv", "# format: ntu"] + lines[1:]) + "\n")
    r = load_recording(p)
    assert r.meta["source"] == str(p) and r.meta["format"] == "admit"


def test_save_recording_decimals_and_folder_checked(tmp_path):
    rec = _rec()
    for bad, match in ((-1, "decimals must be an integer >= 0, got -1"), (2.5, "decimals must be an integer >= 0, got 2.5"),
                       ("3", "decimals must be an integer >= 0, got '3'")):
        with pytest.raises(ValueError, match=match):
            save_recording(rec, tmp_path / "d.csv", decimals=bad)
    assert load_recording(save_recording(rec, tmp_path / "d0.csv", decimals=0)).positions.shape == rec.positions.shape
    with pytest.raises(IsADirectoryError, match=rf"save_recording: {tmp_path} is a folder; name the file to write"):
        save_recording(rec, tmp_path)


def test_recording_states_must_be_integers():
    rec = _rec()
    for bad in ("2", True, 2.5):
        st = rec.states.astype(object)
        st[3, 4] = bad
        with pytest.raises(SkeletonFormatError, match=r"frame 3, joint ShoulderLeft: tracking state .* must be an integer"):
            Recording(rec.t, rec.positions, st)
    with pytest.raises(SkeletonFormatError, match="must be an integer"):
        Recording(rec.t, rec.positions, rec.states.astype(str))
    assert Recording(rec.t, rec.positions, rec.states.astype(float)).states.dtype == np.int8   # whole floats: read


def test_reject_jumps_arguments_checked():
    rec = load_recording(SHIPPED_KINECT)
    for kw, match in (({"max_speed": 0.01, "max_gap": float("nan")}, "max_gap must be a finite number > 0, got nan"),
                      ({"max_gap": 0}, "max_gap must be a finite number > 0, got 0.0"),
                      ({"max_speed": "10"}, r"max_speed must be a finite number > 0, got '10' \(str\)"),
                      ({"max_speed": float("inf")}, "max_speed must be a finite number > 0, got inf")):
        with pytest.raises(ValueError, match=match):
            reject_jumps(rec, **kw)


def test_frame_rate_problem():
    t = np.arange(10) / 30.0
    assert frame_rate_problem(t, "s") is None
    what, unit = frame_rate_problem(t * 1e7, "s")   # ticks read as seconds
    assert unit == "tick" and "not in seconds" in what and "(time unit 'tick')" in what
    with pytest.raises(ValueError, match="unit must be one of"):
        frame_rate_problem(t, "minutes")


def test_ntu_frame_count_disagreeing_with_the_content_is_refused(tmp_path):
    """Before: a header saying 2 frames over a file holding 154 read 2 frames and ignored 152."""
    pos = np.nan_to_num(_rec(154).positions)
    lines = _ntu_text(pos).split("\n")
    lines[0] = "2"
    p = tmp_path / "short_count.skeleton"
    p.write_text("\n".join(lines))
    with pytest.raises(SkeletonFormatError, match=rf"^{p}: line 1 says 2 frame\(s\), but the file holds 154 \(line 58 "):
        load_recording(p)
    lines[0] = "200"     # a count above the content: a truncated file
    p.write_text("\n".join(lines))
    with pytest.raises(SkeletonFormatError, match="truncated file"):
        load_recording(p)
    lines[0] = "154"
    p.write_text("\n".join(lines))
    assert len(load_recording(p)) == 154
