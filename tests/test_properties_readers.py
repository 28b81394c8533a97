"""Property tests (Hypothesis) of the recording readers: every file either reads as a consistent
recording holding exactly the frames it has, or is refused with one ``ValueError`` naming the file;
never another exception, never a silent wrong result. About 1050 cases per reader at the ``ci``
budget (:mod:`hypothesis_profiles`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hypothesis_profiles import examples

from admit_course.teleop.skeleton import (
    N_JOINTS, NOT_TRACKED, Recording, SkeletonFormatError, load_recording, save_recording,
)

FORMATS = ("admit", "kinect_csv", "ntu")


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """The folder the cases write their files into (pytest's temporary folder, kept for the last runs only)."""
    return tmp_path_factory.mktemp("readers")


@st.composite
def recordings(draw, max_frames=4):
    """A small recording with a Kinect's frame rate: 1-4 frames about 1/30 s apart; coordinates
    (m, 5 decimals) and tracking states drawn from a seeded generator (cheap to draw), with the
    extremes (every joint untracked, every joint tracked) among the cases."""
    n = draw(st.integers(1, max_frames))
    steps = draw(st.lists(st.integers(333_333 - 20_000, 333_333 + 20_000), min_size=n - 1, max_size=n - 1))
    ticks = np.concatenate([[0], np.cumsum(steps)]).astype(np.int64)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    pos = np.round(rng.uniform(-3.0, 3.0, (n, N_JOINTS, 3)), 5)
    kind = draw(st.sampled_from(("mixed", "tracked", "untracked")))
    states = {"mixed": rng.integers(0, 3, (n, N_JOINTS)), "tracked": np.full((n, N_JOINTS), 2),
              "untracked": np.zeros((n, N_JOINTS), int)}[kind]
    return ticks, pos, states


def _text(work: Path, fmt: str, ticks, pos, states) -> str:
    """The recording in ``fmt``, written as that format's files are."""
    n = len(ticks)
    if fmt == "admit":
        path = work / "w.csv"
        p = pos.copy()
        p[states == NOT_TRACKED] = np.nan
        save_recording(Recording(ticks * 1e-7, p, states, {}), path)
        return path.read_text()
    if fmt == "kinect_csv":
        rows = []
        for k in range(n):
            f = [str(int(ticks[k]) + 130_000_000_000)]
            for j in range(N_JOINTS):
                f += [f"{c:.5f}" for c in pos[k, j]] + [str(int(states[k, j]))]
            rows.append(",".join(f) + ",")
        return "\n".join(rows) + "\n"
    out = [str(n)]
    for k in range(n):
        out += ["1", "72057594037931101 0 1 1 1 1 0 0.1 0.2 2", str(N_JOINTS)]
        out += [f"{x:.5f} {y:.5f} {z:.5f} 100 200 300 400 0.1 0.2 0.3 0.4 {int(s)}"
                for (x, y, z), s in zip(pos[k], states[k])]
    return "\n".join(out) + "\n"


def _frames_in(fmt: str, text: str) -> int | None:
    """How many frames ``text`` holds, by its lines (``None`` if that cannot be told simply)."""
    lines = [ln.strip() for ln in text.splitlines()]
    if fmt == "kinect_csv":
        return sum(1 for ln in lines if ln)
    if fmt == "admit":
        i = next((k for k, ln in enumerate(lines) if not ln.startswith("#")), len(lines))
        return sum(1 for ln in lines[i + 1:] if ln)
    first = next((ln for ln in lines if ln), "")
    return int(first) if first.isdigit() else None


def _load(work: Path, fmt: str, data: bytes, name: str):
    path = work / f"{name}.{'skeleton' if fmt == 'ntu' else 'csv'}"
    path.write_bytes(data)
    try:
        return path, load_recording(path, fmt), None
    except ValueError as exc:           # SkeletonFormatError, TimeUnitError: the readers' one error type
        return path, None, exc


def _consistent(rec: Recording) -> None:
    assert rec.t.ndim == 1 and rec.t.size >= 1 and np.all(np.isfinite(rec.t))
    assert np.all(np.diff(rec.t) > 0)
    assert rec.positions.shape == (rec.t.size, N_JOINTS, 3) and rec.states.shape == (rec.t.size, N_JOINTS)
    assert np.isin(rec.states, (0, 1, 2)).all()
    tracked = rec.states != NOT_TRACKED
    assert np.all(np.isfinite(rec.positions[tracked]))


def _refused_well(path: Path, exc: Exception) -> None:
    msg = str(exc)
    assert isinstance(exc, SkeletonFormatError) or "time_unit" in msg, repr(exc)
    assert msg.startswith(str(path)) or str(path) in msg, msg
    assert "\n" not in msg.strip(), msg


@pytest.mark.parametrize("fmt", FORMATS)
@examples(300)
@given(rec=recordings())
def test_a_written_recording_reads_back(work, fmt, rec):
    ticks, pos, states = rec
    path, got, exc = _load(work, fmt, _text(work, fmt, ticks, pos, states).encode(), f"rt_{fmt}")
    assert exc is None, exc
    _consistent(got)
    want_t = np.arange(len(ticks)) / 30.0 if fmt == "ntu" else (ticks - ticks[0]) * 1e-7   # NTU: no timestamps
    np.testing.assert_allclose(got.t, want_t, atol=1e-6)
    np.testing.assert_array_equal(got.states, states)
    tracked = states != NOT_TRACKED
    np.testing.assert_allclose(got.positions[tracked], pos[tracked], atol=1e-5)


_ALPHABET = st.sampled_from(list(",.-+0123456789 naeEfix#\n\t") + ["nan", "inf", "1e309", "-0", "\ufeff", "\x00"])
mutation = st.tuples(
    st.sampled_from(("delete", "insert", "truncate", "duplicate_line", "drop_line", "swap_lines", "replace_field")),
    st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.lists(_ALPHABET, min_size=1, max_size=6).map("".join))


def _mutate(text: str, m) -> str:
    op, a, b, junk = m
    i, j = int(a * len(text)), int(b * len(text))
    lines = text.split("\n")
    li, lj = int(a * (len(lines) - 1)), int(b * (len(lines) - 1))
    if op == "delete":
        return text[:min(i, j)] + text[max(i, j) + 1:]
    if op == "insert":
        return text[:i] + junk + text[i:]
    if op == "truncate":
        return text[:i]
    if op == "duplicate_line":
        return "\n".join(lines[:li + 1] + [lines[li]] + lines[li + 1:])
    if op == "drop_line":
        return "\n".join(lines[:li] + lines[li + 1:])
    if op == "swap_lines":
        lines[li], lines[lj] = lines[lj], lines[li]
        return "\n".join(lines)
    fields = lines[li].replace(" ", ",").split(",")
    fields[int(b * (len(fields) - 1))] = junk
    lines[li] = ",".join(fields) if "," in lines[li] else " ".join(fields)
    return "\n".join(lines)


@pytest.mark.parametrize("fmt", FORMATS)
@examples(500)
@given(rec=recordings(max_frames=3), m=mutation)
def test_a_damaged_recording_is_refused_or_read_whole(work, fmt, rec, m):
    text = _mutate(_text(work, fmt, *rec), m)
    path, got, exc = _load(work, fmt, text.encode("utf-8", "surrogatepass"), f"mut_{fmt}")
    if exc is not None:
        _refused_well(path, exc)
        return
    _consistent(got)
    want = _frames_in(fmt, text)
    if want is not None:
        assert len(got) == want, (len(got), want)   # every frame it holds, and only those


@pytest.mark.parametrize("fmt", FORMATS)
@examples(250)
@given(data=st.binary(min_size=0, max_size=400))
def test_arbitrary_bytes_are_refused_or_read(work, fmt, data):
    path, got, exc = _load(work, fmt, data, f"bin_{fmt}")
    if exc is not None:
        _refused_well(path, exc)
    else:
        _consistent(got)
