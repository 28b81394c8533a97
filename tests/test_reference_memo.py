"""teleop_reference remembers the references of recording files made in this process: a second
request for the same unchanged file with the same arguments gets a copy of the same numbers."""
import shutil

import numpy as np

from admit_course.experiments import REPO_ROOT, load_config
from admit_course.teleop import pipeline


def test_same_file_same_arguments_gives_the_same_reference_as_a_fresh_one(tmp_path, monkeypatch):
    cfg = load_config("tracking")
    src = tmp_path / "rec.csv"
    shutil.copy(REPO_ROOT / cfg["reference"]["recording"], src)
    calls = []
    real = pipeline.teleop_trajectory
    monkeypatch.setattr(pipeline, "teleop_trajectory", lambda *a, **k: calls.append(1) or real(*a, **k))
    a, rep_a = pipeline.teleop_reference(src, "right", ("e1", "w0"), 200.0)
    b, rep_b = pipeline.teleop_reference(src, "right", ("e1", "w0"), 200.0)
    assert len(calls) == 1                                   # conditioned once
    for name in ("t", "q", "qd", "qdd"):
        assert np.array_equal(getattr(a, name), getattr(b, name)) and getattr(a, name) is not getattr(b, name)
    assert rep_a == rep_b and rep_a is not rep_b
    a.q[0, 0] += 1.0                                         # a caller's change reaches no other caller
    assert pipeline.teleop_reference(src, "right", ("e1", "w0"), 200.0)[0].q[0, 0] == b.q[0, 0]
    pipeline.teleop_reference(src, "right", ("e1", "w0"), 100.0)   # other arguments: made afresh
    assert len(calls) == 2
    text = src.read_text()
    src.write_text(text)                                     # the file rewritten: made afresh
    import os
    os.utime(src, ns=(src.stat().st_atime_ns, src.stat().st_mtime_ns + 10**9))
    pipeline.teleop_reference(src, "right", ("e1", "w0"), 200.0)
    assert len(calls) == 3
    fresh = real(src, "right", 200.0).columns(("e1", "w0"))
    assert np.array_equal(fresh[0], b.q)
