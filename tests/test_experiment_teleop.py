"""The capstone teleoperation experiment (admit_course.experiments.teleop)."""
import copy
import json

import numpy as np
import pytest

from admit_course.experiments import load_config
from admit_course.experiments import teleop


@pytest.fixture(scope="module")
def cfg():
    return load_config("teleop")


def test_recording_shorter_than_the_run_is_an_error(cfg):
    c = copy.deepcopy(cfg)
    c["duration"] = 60.0
    with pytest.raises(ValueError, match=r"duration = 60.0 s is longer than the recording Ges01_wavehand.csv"):
        teleop.load_operator(c)


@pytest.mark.parametrize("window", [(-0.5, 1.0), (4.0, 7.0), (2.0, 1.0)])
def test_push_outside_the_recording_is_an_error(cfg, window):
    c = copy.deepcopy(cfg)
    c["force"]["t_start"], c["force"]["t_end"] = window
    with pytest.raises(ValueError, match=r"force window .* must lie inside the run"):
        teleop.load_operator(c)


def test_missing_recording_is_named(cfg, tmp_path):
    c = copy.deepcopy(cfg)
    c["recording"]["path"] = str(tmp_path / "nope.csv")
    with pytest.raises(FileNotFoundError, match=r"recording.path: no such file .*nope.csv"):
        teleop.load_operator(c)


def test_reference_follows_the_operator(cfg):
    rec, traj, ref = teleop.load_operator(cfg)
    q, _, _ = traj.columns(cfg["active"])
    assert np.allclose(ref(1.0)[0], q[np.searchsorted(traj.t, 1.0)], atol=1e-3)
    assert np.ptp(ref.q, axis=0).min() > 0.05          # both joints move with the operator


def test_short_capstone_run_writes_everything(cfg, tmp_path):
    c = copy.deepcopy(cfg)
    c["force"]["t_start"], c["force"]["t_end"] = 0.6, 0.9
    c["remedies"]["tare"] = [0.1, 0.5]
    c["metrics"]["steady_window"] = [0.7, 0.9]
    c["metrics"]["return_delay"] = 1.0
    c["animation"]["fps"] = 4.0
    c["animation"]["width"], c["animation"]["height"] = 160, 120
    m = teleop.run(c, tmp_path, progress=False, duration=2.0)
    for name in teleop.RUNS:
        meta = json.loads((tmp_path / f"{name}.json").read_text())
        assert meta["controller"] == "PrescribedPerformanceNN"
        assert meta["tau_hat_in_control"] is True
        assert meta["admittance"] == "MassDamperSpringAdmittance + ReferenceGuard"
        assert meta["admittance_model"] == "mdk"
        assert (tmp_path / f"{name}.npz").is_file()
        assert set(m[name]["acceptance"]) >= {"joint_stop_contacts_0", "clip_steps_0", "funnel_violations_0"}
    assert m["payload"]["payload_weight_torque_nm"]["max"] != [0.0, 0.0]
    gif = tmp_path / "teleop.gif"
    assert gif.is_file() and gif.stat().st_size == m["animation"]["bytes"] > 0
    assert m["animation"]["frames"] == 8
    assert (tmp_path / "teleop.png").is_file()
    assert json.loads((tmp_path / "metrics.json").read_text())["joints"] == ["e1", "w0"]
