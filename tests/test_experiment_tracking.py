import json

import numpy as np
import pytest

from admit_course.experiments import config_path, get, load_config
from admit_course.experiments import tracking as T


def short_config(duration=0.8):
    cfg = load_config("tracking")
    cfg["duration"] = duration
    cfg["t_steady"] = duration / 2
    return cfg


def test_registered_and_config_has_paper_values():
    assert get("tracking") is T and config_path("tracking").is_file()
    cfg = load_config("tracking")
    assert cfg["funnel"]["rho0"] == 0.2 and cfg["funnel"]["rho_inf"] == 0.03 and cfg["funnel"]["sigma"] == 5.0
    assert cfg["gains"]["k1"] == [12.0, 1.0] and cfg["gains"]["k2"] == [15.0, 1.0]
    assert cfg["q0"] == [0.0, 0.1] and cfg["duration"] == 20.0


def test_run_writes_figures_and_metrics(tmp_path):
    m = T.run(short_config(), tmp_path, progress=False)
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk.keys() == m.keys()
    for kind in ("proposed", "no_transformation", "pd", "proposed_payload"):
        for key in ("funnel_violations", "overshoot_pct", "settling_time_s", "steady_max_abs_error_rad",
                    "rms_error_rad", "max_abs_torque_nm", "final_weight_norm",        # issue 5's list
                    "overshoot_strict_pct", "overshoot_peak_time_s", "zero_crossings_after_settling"):
            assert key in m[kind]
        for tr, st in zip(m[kind]["overshoot_pct"], m[kind]["overshoot_strict_pct"]):
            assert tr is None or tr <= st                                    # transient window ⊂ whole run
    assert m["proposed"]["funnel_violations"] == [0, 0]
    assert m["proposed_payload"]["funnel_violations"] == [0, 0]
    assert m["pd"]["final_weight_norm"] is None
    acc = m["acceptance"]["proposed"]
    assert acc["zero_funnel_violations"] and acc["weights_bounded"]
    assert set(acc) == {"zero_funnel_violations", "steady_max_abs_error_within_rho_inf", "no_overshoot",
                        "torques_within_effort_limits", "weights_bounded", "no_overshoot_strict"}
    assert set(acc) == set(T.ISSUE_LINES) | set(T.EXTRA_FLAGS)
    assert all(np.isfinite(m["proposed"]["final_weight_norm"]))
    for name in ("fig10_tracking.png", "fig11_errors.png", "fig12_weights.png", "fig13_torques.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_teleop_fallback_is_reported():
    cfg = short_config()
    cfg["reference"]["kind"] = "teleop"
    cfg["reference"]["recording"] = "data/recordings/does_not_exist.json"
    ref, info = T.make_reference(cfg)
    assert info["kind"] == "sinusoid" and info["fallback_from"] == "teleop"
    np.testing.assert_allclose(ref(0.0)[0], cfg["reference"]["start"], atol=1e-12)   # the fallback starts where the recording would


def test_unknown_controller():
    with pytest.raises(ValueError, match="unknown controller 'lqr'"):
        T.make_controller("lqr", load_config("tracking"), 1e-3)


def test_shifted_reference_sample_matches_calls():
    ref, info = T.make_reference(load_config("tracking"))
    t = np.linspace(0.0, 21.0, 401)           # includes the held end
    q, qd, qdd = ref.sample(t)
    for k in (0, 7, 200, 400):
        a = ref(t[k])
        np.testing.assert_allclose(q[k], a[0], atol=1e-12)
        np.testing.assert_allclose(qd[k], a[1], atol=1e-12)
        np.testing.assert_allclose(qdd[k], a[2], atol=1e-12)


def test_acceptance_lines_judge_each_condition():
    cfg = load_config("tracking")
    ok = {"funnel_violations": [0, 0], "steady_max_abs_error_rad": [0.001, 0.02], "overshoot_pct": [0.0, 0.0],
          "overshoot_strict_pct": [0.0, 0.0], "clip_steps": 0, "max_abs_torque_nm": [40.0, 14.0], "effort_nm": [50.0, 15.0], "final_weight_norm": [1.0, 2.0]}
    assert all(T.acceptance({"proposed": ok, "proposed_payload": ok}, cfg)["proposed"].values())
    bad = {
        "zero_funnel_violations": {"funnel_violations": [0, 1]},
        "steady_max_abs_error_within_rho_inf": {"steady_max_abs_error_rad": [0.001, 0.031]},
        "no_overshoot": {"overshoot_pct": [0.0, 1e-9]},                     # each line judged on its own key
        "torques_within_effort_limits": {"clip_steps": 1},
        "weights_bounded": {"final_weight_norm": None},
        "no_overshoot_strict": {"overshoot_strict_pct": [1.1, 0.0]},    # ripple after settling only: the expected case
    }
    for line, change in bad.items():
        acc = T.acceptance({"proposed": ok, "proposed_payload": {**ok, **change}}, cfg)
        assert all(acc["proposed"].values())
        assert [k for k, v in acc["proposed_payload"].items() if not v] == [line]
    acc = T.acceptance({"proposed": {**ok, "overshoot_pct": [None, 0.0], "overshoot_strict_pct": [None, 0.0]},
                        "proposed_payload": ok}, cfg)
    assert not acc["proposed"]["no_overshoot"] and not acc["proposed"]["no_overshoot_strict"]   # e(0) = 0: no pass
    assert T.PAPER["proposed"]["overshoot_pct"] == [0.0, 0.0]   # the paper's "no overshoot" (transient, Fig. 11)
    cfg["funnel"]["near"] = "sideways"
    with pytest.raises(ValueError, match="near must be 'initial' or 'opposite'"):
        T.funnel_from(cfg)
