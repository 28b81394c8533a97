import copy
import json
import math

import numpy as np
import pytest

from admit_course.experiments import config_path, get, load_config
from admit_course.experiments import tracking as T
from admit_course.loop.simulate import SimResult
from admit_course.notebook import override


def short_config(duration=0.8):
    """Every scenario in a short run: the push of the stress scenario moved inside it."""
    cfg = load_config("tracking")
    return override(cfg, duration=duration, t_steady=duration / 2,
                    stress={"t_start": duration / 2, "t_end": 0.75 * duration})


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """``experiment tracking`` on :func:`short_config` with the default (compiled) backend, once for
    the tests that read it: ``(configuration, metrics, folder)``."""
    cfg = short_config()
    before = copy.deepcopy(cfg)
    out = tmp_path_factory.mktemp("tracking")
    m = T.run(cfg, out, progress=False)
    assert cfg == before                                            # run does not modify its config
    return cfg, m, out


def acceptance_of(kind, cfg, scenario="nominal", duration=None):
    res = T.run_one(kind, cfg, scenario=scenario, duration=duration)[0]
    m = T.metrics_of(res)                                  # from the configuration stored with the run
    return T.acceptance({"run": m}, cfg)["run"], m


def test_registered_and_config_has_paper_values():
    assert get("tracking") is T and config_path("tracking").is_file()
    cfg = load_config("tracking")
    assert cfg["funnel"]["rho0"] == 0.2 and cfg["funnel"]["rho_inf"] == 0.03 and cfg["funnel"]["sigma"] == 5.0
    assert cfg["gains"]["k1"] == [12.0, 1.0] and cfg["gains"]["k2"] == [15.0, 1.0]
    assert cfg["q0"] == [0.0, 0.1] and cfg["duration"] == 20.0
    assert T.CONTROLLERS == ("proposed", "no_transformation", "pid") and "pid" in cfg
    assert T.PAPER["ref49"]["overshoot_pct"] == [8.7, 10.9]


def test_run_writes_figures_runs_and_metrics_and_the_saved_runs_give_the_same_acceptance(short_run):
    cfg, m, tmp_path = short_run
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk.keys() == m.keys()
    names = [T.run_name(k, s) for s in T.SCENARIOS for k in T.CONTROLLERS]
    assert sorted(m["runs"]) == sorted(names) and "left_out" not in m
    for name in names:
        for key in ("funnel_violations", "violated_bound", "overshoot_pct", "settling_time_s", "steady_max_abs_error_rad",
                    "rms_error_rad", "max_abs_torque_nm", "clip_steps", "final_weight_norm", "weight_growth_last_quarter",
                    "weight_bound", "zero_crossings_after_settling"):
            assert key in m[name], (name, key)
        assert set(m["acceptance"][name]) == set(T.ACCEPTANCE_LINES)
    assert m["pid"]["final_weight_norm"] is None and m["acceptance"]["pid"]["weights_bounded"] is None
    assert "overshoot_before_stress_pct" in m["proposed_stress"]
    assert m["required_runs"] == list(T.REQUIRED_RUNS)
    for name in ("fig10_tracking.png", "fig11_errors.png", "fig12_weights.png", "fig13_torques.png",
                 "fig_payload_errors.png", "fig_stress_errors.png"):
        assert (tmp_path / name).stat().st_size > 1000
    # every run saved: the metrics and acceptance lines recomputed from the files alone are the same
    saved = T.load_runs(tmp_path)
    assert sorted(saved) == sorted(names)
    again = {name: T.metrics_of(res) for name, res in saved.items()}
    assert T.acceptance(again, cfg) == m["acceptance"]
    assert json.loads(json.dumps(again, default=float)) == json.loads(json.dumps({n: m[n] for n in names}))
    res = SimResult.load(tmp_path / m["runs"]["proposed_stress"])
    assert res.meta["scenario"] == "stress" and res.meta["forces"][0]["t_start"] == cfg["stress"]["t_start"]


def _numbers(a, b, path=""):
    """Max |a − b| over every number of two JSON-like trees (their structure and non-numbers equal)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        return max([_numbers(a[k], b[k], f"{path}/{k}") for k in a] + [0.0])
    if isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), path
        return max([_numbers(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b))] + [0.0])
    if isinstance(a, (int, float)) and not isinstance(a, bool) and a is not None:
        assert isinstance(b, (int, float)) and not isinstance(b, bool), path
        if math.isnan(a) or math.isnan(b):
            assert math.isnan(a) and math.isnan(b), path
            return 0.0
        return abs(a - b)
    assert a == b, path
    return 0.0


def test_tracking_experiment_metrics_are_the_same_with_either_backend(short_run, tmp_path):
    """experiments.tracking.run with backend="numpy" (the readable law end to end) writes the
    metrics of the default backend (the shared short run, push included), every number to 1e-9."""
    from admit_course.control.adaptive import BACKENDS

    cfg, m_default, out_default = short_run
    assert BACKENDS == ("numba", "numpy") and cfg.get("backend", "numba") == "numba"
    m = T.run(cfg, tmp_path, progress=False, backend="numpy")
    assert "left_out" not in m and "overshoot_before_stress_pct" in m["proposed_stress"]   # the push is inside the run
    assert _numbers(m_default, m) <= 1e-9
    on_disk = [json.loads((d / "metrics.json").read_text()) for d in (out_default, tmp_path)]
    assert _numbers(*on_disk) <= 1e-9


def test_a_short_run_leaves_out_a_push_it_does_not_reach_and_a_push_outside_the_run_is_an_error(tmp_path):
    cfg = load_config("tracking")
    with pytest.raises(ValueError, match=r"stress.t_start = 25 s lies outside the run"):
        T.check_stress(override(cfg, stress={"t_start": 25.0, "t_end": 26.0}))
    with pytest.raises(ValueError, match=r"stress.t_end = 21 s must be after stress.t_start = 6 s and at most"):
        T.run(override(cfg, stress={"t_end": 21.0}), tmp_path, progress=False)
    with pytest.raises(ValueError, match="stress.t_start"):
        T.run_one("proposed", cfg, scenario="stress", duration=1.0)
    with pytest.raises(ValueError, match="unknown scenario 'windy'"):
        T.run_name("proposed", "windy")


# ---- every acceptance line fails on a real run that should fail (short runs)
def test_funnel_line_fails_when_the_push_drives_the_controller_without_the_transformation_out():
    # the shipped stress scenario up to just after the push's onset (6 s): the controller without the
    # transformation crosses e1's near bound rho(t) (e(0) < 0, near = "opposite": the upper one), the proposed
    # one stays inside
    cfg = override(load_config("tracking"), t_steady=6.2)
    acc, m = acceptance_of("no_transformation", cfg, "stress", duration=6.4)
    assert not acc["zero_funnel_violations"] and m["violated_bound"] == ["rho", None] and m["funnel_violations"][0] > 20
    acc, m = acceptance_of("proposed", cfg, "stress", duration=6.4)
    assert acc["zero_funnel_violations"] and m["funnel_violations"] == [0, 0]
    assert acc["torques_within_effort_limits"]


def test_overshoot_line_fails_for_the_pid():
    acc, m = acceptance_of("pid", override(load_config("tracking"), t_steady=0.5), duration=1.0)
    assert not acc["overshoot_below_ref49"] and m["overshoot_pct"][0] > 8.7       # 18 % on e1 at 0.34 s


def test_steady_error_line_fails_for_the_pid_with_the_payload():
    acc, m = acceptance_of("pid", override(load_config("tracking"), t_steady=2.0), "payload", duration=2.5)
    assert not acc["steady_max_abs_error_within_rho_inf"] and m["steady_max_abs_error_rad"][1] > 0.03


def test_torque_line_fails_with_the_printed_case_of_eq_28():
    cfg = override(load_config("tracking"), t_steady=0.3, funnel={"near": "initial"})
    acc, m = acceptance_of("proposed", cfg, duration=0.5)
    assert not acc["torques_within_effort_limits"] and m["clip_steps"] > 0 and m["max_abs_torque_nm"][0] > 50


def test_weights_line_fails_without_the_sigma_modification_and_holds_with_it():
    # the whole run: over its last quarter the proposed controller's weights have stopped growing, without
    # the sigma-modification they still grow (2 % on e1, 5 % on w0)
    cfg = load_config("tracking")
    off = override(cfg, network={"gamma_M": 1e-12, "gamma_C": 1e-12, "gamma_G": 1e-12})
    acc, m = acceptance_of("proposed", off)
    assert not acc["weights_bounded"] and max(m["weight_growth_last_quarter"]) > cfg["acceptance"]["max_weight_growth"]
    acc, m = acceptance_of("proposed", cfg)
    assert acc["weights_bounded"] and max(m["weight_growth_last_quarter"]) < cfg["acceptance"]["max_weight_growth"]
    assert all(w <= b for w, b in zip(m["max_weight_norm"], m["weight_bound"]))       # the sigma-modification bound


def test_acceptance_lines_judge_each_condition():
    cfg = load_config("tracking")
    ok = {"funnel_violations": [0, 0], "steady_max_abs_error_rad": [0.001, 0.02], "overshoot_pct": [8.6, 10.8],
          "clip_steps": 0, "max_abs_torque_nm": [40.0, 14.0], "effort_nm": [50.0, 15.0],
          "max_weight_norm": [1.0, 2.0], "weight_bound": [10.0, 10.0], "weight_growth_last_quarter": [0.0, 0.009]}
    assert all(T.acceptance({"a": ok}, cfg)["a"].values())
    bad = {
        "zero_funnel_violations": {"funnel_violations": [0, 1]},
        "overshoot_below_ref49": {"overshoot_pct": [8.7, 0.0]},             # at [49]'s is not below it
        "steady_max_abs_error_within_rho_inf": {"steady_max_abs_error_rad": [0.001, 0.031]},
        "torques_within_effort_limits": {"clip_steps": 1},
        "weights_bounded": {"weight_growth_last_quarter": [0.0, 0.011]},
    }
    for line, change in bad.items():
        acc = T.acceptance({"a": ok, "b": {**ok, **change}}, cfg)
        assert all(acc["a"].values())
        assert [k for k, v in acc["b"].items() if not v] == [line]
    for change in ({"overshoot_pct": [None, 0.0]}, {"max_weight_norm": [11.0, 2.0]}, {"weight_growth_last_quarter": [None, 0]}):
        assert not all(T.acceptance({"b": {**ok, **change}}, cfg)["b"].values())
    stress = {**ok, "overshoot_pct": [30.0, 0.0], "overshoot_before_stress_pct": [1.0, 0.0]}
    assert T.acceptance({"s": stress}, cfg)["s"]["overshoot_below_ref49"]      # judged before the push
    assert T.acceptance({"p": {**ok, "max_weight_norm": None}}, cfg)["p"]["weights_bounded"] is None
    cfg["funnel"]["near"] = "sideways"
    with pytest.raises(ValueError, match="near must be 'initial' or 'opposite'"):
        T.funnel_from(cfg)


def test_missing_recording_is_an_error_not_a_fallback():
    cfg = short_config()
    cfg["reference"]["kind"] = "teleop"
    cfg["reference"]["recording"] = "data/recordings/does_not_exist.json"
    with pytest.raises(FileNotFoundError, match=r"reference.recording: no such file .*does_not_exist.json"):
        T.make_reference(cfg)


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
