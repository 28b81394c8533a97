"""Bounded reads: recordings and saved runs are checked for size and declared shapes before they
are read, a saved run's checksum before its arrays; degenerate inputs refused with one clear error."""
import hashlib
import io
import json
import zipfile

import numpy as np
import pytest

from admit_course.loop.simulate import FINGERPRINT, META_FINGERPRINT, ResultFileError, SimResult


def _small_run(tmp_path, name="r"):
    t = np.arange(5) * 1e-3
    res = SimResult(t=t, signals={"q": np.zeros((5, 2))}, meta={"dt": 1e-3, "steps": 5})
    res.save(tmp_path / name)
    return tmp_path / name


def _npy_member(shape, payload: bytes) -> bytes:
    """A .npy whose header declares ``shape`` (float64) followed by ``payload``."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buf.getvalue() + payload


def _forged(tmp_path, shape, name="big"):
    """A 1 kB .npz whose 't' header claims ``shape``, with a JSON recording its true SHA-256."""
    meta = {"dt": 1e-3}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("t.npy", _npy_member(shape, b"\0" * 64))
        zf.writestr(f"{META_FINGERPRINT}.npy", _npy_member((), b""))
    raw = buf.getvalue()
    (tmp_path / f"{name}.npz").write_bytes(raw)
    (tmp_path / f"{name}.json").write_text(json.dumps({**meta, FINGERPRINT: hashlib.sha256(raw).hexdigest()}))
    return tmp_path / name


def test_an_absurd_header_is_refused_before_any_allocation(tmp_path):
    """Before: a 1 kB .npz whose header claims 5e12 rows raised MemoryError for 72.8 TiB."""
    stem = _forged(tmp_path, (5_000_000_000_000,))
    assert (tmp_path / "big.npz").stat().st_size < 1024
    with pytest.raises(ResultFileError, match=r"big\.npz: not a readable saved run \(array 't' declares shape "
                                              r"\(5000000000000,\) of float64 \(4e\+13 bytes\) but holds 64 bytes"):
        SimResult.load(stem)


def test_the_checksum_is_checked_before_any_array_is_read(tmp_path, monkeypatch):
    stem = _small_run(tmp_path)
    (tmp_path / "r.npz").write_bytes((tmp_path / "r.npz").read_bytes()[:-1] + b"\1")   # one byte changed
    monkeypatch.setattr(np, "load", lambda *a, **k: pytest.fail("an array was read before the checksum"))
    with pytest.raises(ResultFileError, match=r"r\.json does not belong to r\.npz: the SHA-256"):
        SimResult.load(stem)


def test_oversized_saved_run_files_are_refused_unread(tmp_path, monkeypatch):
    import admit_course.loop.simulate as sim

    stem = _small_run(tmp_path)
    monkeypatch.setattr(sim, "MAX_NPZ_BYTES", 100)
    with pytest.raises(ResultFileError, match=r"r\.npz: .* MiB, more than a saved run's file may be"):
        SimResult.load(stem)
    monkeypatch.setattr(sim, "MAX_NPZ_BYTES", 4 << 30)
    monkeypatch.setattr(sim, "MAX_META_BYTES", 10)
    with pytest.raises(ResultFileError, match=r"r\.json: .* MiB, more than a saved run's file may be"):
        SimResult.load(stem)
    monkeypatch.setattr(sim, "MAX_META_BYTES", 64 << 20)
    assert SimResult.load(stem).t.size == 5


def test_a_huge_recording_is_refused_before_it_is_read(tmp_path, capsys):
    """Before: a 2 GB file given as a recording was read whole (4.2 GB peak; MemoryError under a
    3.5 GB limit)."""
    from admit_course.cli import main
    from admit_course.teleop.skeleton import MAX_RECORDING_BYTES, SkeletonFormatError, load_recording

    big = tmp_path / "huge.csv"
    with open(big, "wb") as fh:       # sparse: no disk space used
        fh.write(b"# admit-course skeleton v1\n")
        fh.truncate(MAX_RECORDING_BYTES + 1)
    with pytest.raises(SkeletonFormatError, match=r"huge\.csv: 512 MiB, more than a recording may be"):
        load_recording(big)
    assert main(["angles", str(big), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "more than a recording may be" in err


def test_an_ntu_count_beyond_the_file_is_refused_before_parsing(tmp_path):
    from admit_course.teleop.skeleton import SkeletonFormatError, load_recording

    p = tmp_path / "x.skeleton"
    p.write_text("5000000000000\n1\n")
    with pytest.raises(SkeletonFormatError, match=r"line 1 says 5000000000000 frame\(s\), but the file has 2 lines"):
        load_recording(p, "ntu")


def test_rbf_widths_that_overflow_the_expanded_form_are_refused():
    """Before: RBFBasis(centres=[[1.0]], widths=1e-154) was accepted and the per-step path
    returned NaN at the centre, where eq. (21) gives 1.0."""
    from admit_course.control.rbfnn import RBFBasis, rbf_features

    with pytest.raises(ValueError, match=r"RBFBasis widths too small for their centres: node 0 \(centre \[1.0\], "
                                         r"width 1e-154\)"):
        RBFBasis(centres=[[1.0]], widths=1e-154)
    b = RBFBasis(centres=[[1.0]], widths=1e-140)    # small, but its terms stay finite
    z = np.array([1.0])
    np.testing.assert_allclose(b.features(z), rbf_features(z, [[1.0]], 1e-140))
    np.testing.assert_allclose(b.features(z), [1.0])


def test_fit_weights_without_samples_is_a_clear_error():
    """Before: LinAlgError: Singular matrix."""
    from admit_course.control.rbfnn import RBFBasis, fit_weights

    b = RBFBasis.grid([0.0], [1.0], [3])
    for Z, Y in ((np.zeros((0, 1)), np.zeros(0)), ([], [])):
        with pytest.raises(ValueError, match=r"fit_weights needs at least one sample, got Z of shape"):
            fit_weights(b, Z, Y)


def test_a_configuration_with_a_byte_order_mark_is_read(tmp_path):
    """Before: 'Invalid statement (at line 1, column 1)' (recordings accept one)."""
    from admit_course.experiments import config_path, load_config

    p = tmp_path / "tracking.toml"
    p.write_bytes(b"\xef\xbb\xbf" + config_path("tracking").read_bytes())
    assert load_config(p) == load_config("tracking")


def test_a_zip_of_an_unknown_version_is_refused_in_one_line(tmp_path):
    """Found by the property suite: a damaged 'version needed' field made zipfile raise
    NotImplementedError, a traceback instead of the file's name."""
    stem = _small_run(tmp_path)
    data = bytearray((tmp_path / "r.npz").read_bytes())
    k = data.find(b"PK\x01\x02")
    data[k + 6:k + 8] = b"\xff\x00"          # version needed to extract: 25.5
    (tmp_path / "r.npz").write_bytes(bytes(data))
    with pytest.raises(ResultFileError, match=r"r\.npz: not a readable saved run \(NotImplementedError"):
        SimResult.load(stem)


def test_load_takes_the_stem_or_either_file(tmp_path):
    stem = _small_run(tmp_path)
    for name in ("r", "r.npz", "r.json"):
        assert SimResult.load(tmp_path / name).t.size == 5
    (tmp_path / "d.npz").mkdir()
    (tmp_path / "d.json").write_text("{}")
    with pytest.raises(ResultFileError, match=r"d\.npz: a folder, not a saved run's file"):
        SimResult.load(tmp_path / "d")
    with pytest.raises(FileNotFoundError, match=r"nope\.npz: no such file"):
        SimResult.load(tmp_path / "nope.npz")


@pytest.mark.parametrize("make, error, match", [
    (lambda d: 5, TypeError, r"SimResult.load needs a path \(str or os.PathLike\) naming a saved run \(STEM, STEM.npz "
                             r"or STEM.json\), got 5 \(int\)"),
    (lambda d: None, TypeError, r"got None \(NoneType\)"),
    (lambda d: "", ValueError, r"SimResult.load needs a path naming a saved run .*, got ''"),
    (lambda d: ".", ValueError, r"got '.'"),
    (lambda d: d, ResultFileError, r": a folder: a saved run is STEM.npz \+ STEM.json \(name the stem or one of the two "
                                   r"files; here \S+\.npz does not exist\)"),
    (lambda d: d / "notes.txt", ResultFileError, r"notes.txt: not a saved run's file: a saved run is STEM.npz"),
])
def test_load_names_what_it_was_given_when_that_is_no_saved_run(tmp_path, make, error, match):
    """Before: a number or None was a bare "expected str, bytes or os.PathLike object" TypeError; ''
    was ".npz: no such file"; a folder or another file (notes.txt) was "notes.txt.npz: no such file",
    about a file the user never named."""
    (tmp_path / "notes.txt").write_text("not a run")
    with pytest.raises(error, match=match):
        SimResult.load(make(tmp_path))
