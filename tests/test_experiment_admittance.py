"""Experiment C (admit_course.experiments.admittance) on a short configuration."""
import copy
import json

import numpy as np
import pytest

from admit_course import experiments
from admit_course.experiments import admittance as expC


@pytest.fixture(scope="module")
def short_config():
    cfg = copy.deepcopy(experiments.load_config("admittance"))
    cfg["duration"] = 2.0
    cfg["force"]["t_start"], cfg["force"]["t_end"] = 0.6, 1.6
    cfg["metrics"]["steady_window"] = [0.9, 1.6]
    return cfg


@pytest.fixture(scope="module")
def metrics(short_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("expC")
    m = expC.run(short_config, out, progress=False)
    return m, out


def test_registered():
    assert "admittance" in experiments.available()
    assert experiments.config_path("admittance").is_file()


def test_outputs_written(metrics):
    m, out = metrics
    for name in ("fig14_modified.png", "fig15_tracking.png", "fig16_tracking_error.png", "fig17_estimate.png",
                 "fig17_zoom.png", "fig17_noisy.png", "metrics.json", "clean_riccati.npz", "noisy_baseline.json"):
        assert (out / name).is_file(), name
    assert json.loads((out / "metrics.json").read_text()) == json.loads(json.dumps(m))


def test_metric_keys(metrics):
    m, _ = metrics
    keys = {"tau_ext_rms_error", "rise_time_90_s", "steady_error_pct", "modification_max_rad", "tracking_rms_rad"}
    for block in (m["riccati"], m["baseline"], m["noisy"]["riccati"], m["noisy"]["baseline"]):
        assert keys <= set(block)
        assert all(len(block[k]) == 2 for k in keys)


def test_acceptance_noise_free(metrics):
    m, _ = metrics
    r = m["riccati"]
    assert r["rise_time_90_s"][0] is None  # vertical force: no torque on e1
    assert r["rise_time_90_s"][1] <= 0.05
    assert r["steady_error_pct"][1] <= 2.0
    assert r["modification_max_rad"][0] <= 1e-3
    assert r["modification_max_rad"][1] > 0.1
    assert max(r["no_force_max_abs_nm"]) < 1e-6
    assert all(v["ok"] for v in m["acceptance"].values()), m["acceptance"]


def test_noise_reported_and_riccati_filters_better(metrics):
    m, _ = metrics
    ric, base = m["noisy"]["riccati"], m["noisy"]["baseline"]
    assert ric["tau_ext_rms_error"][0] > m["riccati"]["tau_ext_rms_error"][0]
    # second-order roll-off: less noise on the estimate than the first-order residual
    assert ric["no_force_max_abs_nm"][0] < base["no_force_max_abs_nm"][0]


def test_bad_config(short_config):
    cfg = copy.deepcopy(short_config)
    with pytest.raises(ValueError, match="unknown observer 'kalman'"):
        expC.make_observer("kalman", cfg, None, 1e-3)
    cfg["admittance"]["model"] = "spring"
    with pytest.raises(ValueError, match="unknown admittance model 'spring'"):
        expC.make_admittance(cfg, 2, 1e-3)
    cfg["admittance"] = {"model": "static", "K_d": [10.0, -1.0]}
    with pytest.raises(ValueError, match="K_d must be positive definite"):
        expC.make_admittance(cfg, 2, 1e-3)
    cfg["controller"] = "bang_bang"
    with pytest.raises(ValueError, match="unknown controller 'bang_bang'"):
        expC.make_controller(cfg, None)


def _synthetic_run(delay_steps=0):
    """A SimResult with a 2 N m step on joint 2 over [0.3, 0.8) s, estimated ``delay_steps`` late."""
    from admit_course.simulate import SimResult

    t = np.arange(0, 1.0, 1e-3)
    tau = np.zeros((t.size, 2))
    tau[(t >= 0.3) & (t < 0.8), 1] = 2.0
    hat = np.roll(tau, delay_steps, axis=0)
    sig = {"tau_ext": tau, "tau_ext_hat": hat, "q": np.zeros((t.size, 2)), "q_r": np.zeros((t.size, 2)),
           "q_d": np.zeros((t.size, 2))}
    res = SimResult(t=t, signals=sig, meta={"clip_steps": 0})
    cfg = {"force": {"t_start": 0.3, "t_end": 0.8},
           "metrics": {"steady_window": [0.4, 0.8], "rise_window": 0.2, "min_torque": 0.05}}
    return res, cfg


def test_metrics_none_for_unloaded_joint():
    res, cfg = _synthetic_run()
    m = expC.estimate_metrics(res, cfg)
    assert m["rise_time_90_s"] == [None, 0.0]
    assert m["steady_error_pct"] == [None, 0.0]


def test_metrics_of_a_delayed_estimate():
    # an estimate 20 samples late: rise 20 ms, steady error 0 (the window starts 100 ms after the step),
    # rms error sqrt(2 * 20 / 1000) * 2 N m (two 20-sample gaps of 2 N m: on and off)
    res, cfg = _synthetic_run(delay_steps=20)
    m = expC.estimate_metrics(res, cfg)
    assert m["rise_time_90_s"][1] == pytest.approx(0.020, abs=1e-9)
    assert m["steady_error_pct"][1] == 0.0
    assert m["tau_ext_rms_error"] == pytest.approx([0.0, 2.0 * np.sqrt(40 / 1000)], rel=1e-12)
    assert m["no_force_max_abs_nm"] == [0.0, 0.0]


def test_metrics_force_from_first_sample_rejected():
    res, cfg = _synthetic_run()
    cfg["force"]["t_start"] = 0.0
    with pytest.raises(ValueError, match="must be after the first sample"):
        expC.estimate_metrics(res, cfg)


def test_acceptance_by_joint_name(metrics):
    m, _ = metrics
    # the same lines with the joints listed in the other order pick the other columns
    swapped = {"riccati": {k: v[::-1] if isinstance(v, list) else v for k, v in m["riccati"].items()}}
    assert expC.acceptance(swapped, ["w0", "e1"]) == m["acceptance"]
    with pytest.raises(ValueError, match="need joints e1 and w0"):
        expC.acceptance(m, ["s0", "s1"])


def test_proposed_controller_configurable(short_config):
    cfg = copy.deepcopy(short_config)
    cfg["controller"], cfg["admittance"]["model"] = "proposed", "mdk"
    res = expC.run_case(cfg, "riccati", noise=False, duration=0.8)
    assert res.meta["controller"] == "PrescribedPerformanceNN"
    assert "eta" in res and np.all(np.isfinite(res["tau"]))
