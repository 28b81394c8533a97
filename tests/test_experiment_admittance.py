"""Experiment C (admit_course.experiments.admittance): the whole scheme, on short runs.

Observer -> admittance -> PrescribedPerformanceNN with the estimate in eq. (35); its metrics,
acceptance lines (each must be able to fail), the control-estimate low-pass and the shipped
configuration. Runs last 1.5 s with the push over [0.3, 0.8) s.
"""
import copy
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from admit_course import experiments
from admit_course.robot.baxter import LIMIT_CONTACT_TOL, ExternalForce
from admit_course.estimation.corrections import CorrectedObserver, FrictionFit
from admit_course.experiments import admittance as expC
from admit_course.admittance.guard import GuardedAdmittance
from admit_course.loop.simulate import FINGERPRINT, SimResult, _limit_contact_report

T_ON, T_OFF, DURATION = 0.3, 0.8, 1.5
#: how the runner may name the guarded mass-damper-spring admittance (class name, or its ``name``)
GUARDED_NAMES = {"GuardedAdmittance", "MassDamperSpringAdmittance + ReferenceGuard"}


@pytest.fixture(scope="module")
def short_config():
    cfg = copy.deepcopy(experiments.load_config("admittance"))
    cfg["duration"] = DURATION
    cfg["force"]["t_start"], cfg["force"]["t_end"] = T_ON, T_OFF
    cfg["metrics"]["steady_window"] = [0.5, T_OFF]
    cfg["metrics"]["rise_window"] = 0.2
    cfg["metrics"]["return_delay"] = 0.5
    cfg["remedies"]["tare"] = [0.05, 0.25]
    cfg["remedies"]["identification_duration"] = DURATION
    return cfg


def _sideways_push(cfg):
    """A horizontal push that drives e1 towards its lower stop (−0.05 rad)."""
    f = cfg["force"]
    return ExternalForce(force=(0.0, -10.0, 0.0), t_start=f["t_start"], t_end=f["t_end"], link=f["link"])


@pytest.fixture(scope="module")
def runs(short_config, tmp_path_factory):
    cfg = short_config
    out = tmp_path_factory.mktemp("expC")
    res = {
        "clean_riccati": expC.run_case(cfg, expC.CASES["clean_riccati"]),
        "no_tau_hat": expC.run_case(cfg, expC.Case(tau_hat_in_control=False)),
        "computed_torque": expC.run_case(cfg, expC.CASES["computed_torque"]),
        "printed_sideways": expC.run_case(cfg, expC.CASES["printed"], forces=[_sideways_push(cfg)]),
        "payload_tare": expC.run_case(cfg, expC.CASES["payload_tare"]),
    }
    for name, r in res.items():
        r.save(out / name)
    return res, out


def test_registered():
    assert "admittance" in experiments.available()
    assert experiments.config_path("admittance").is_file()
    assert set(expC.CASES) >= {"printed", "static_guarded", "clean_riccati", "clean_baseline", "noisy_riccati",
                               "noisy_baseline", "computed_torque", "payload_raw", "payload_tare",
                               "payload_deadband", "friction_tare"}


# ---------------------------------------------------------------------------- runs and metadata
def test_saved_metadata(runs):
    res, out = runs
    expected = {   # controller class, admittance class, tau_hat_in_control
        "clean_riccati": ("PrescribedPerformanceNN", "GuardedAdmittance", True),
        "no_tau_hat": ("PrescribedPerformanceNN", "GuardedAdmittance", False),
        "computed_torque": ("ComputedTorque", "GuardedAdmittance", False),
        "printed_sideways": ("PrescribedPerformanceNN", "StaticAdmittance", True),
        "payload_tare": ("PrescribedPerformanceNN", "GuardedAdmittance", True),
    }
    for name, (ctl, adm, hat) in expected.items():
        meta = json.loads((out / f"{name}.json").read_text())
        assert {"controller", "admittance", "tau_hat_in_control"} <= set(meta), name
        assert (meta["controller"], meta["tau_hat_in_control"]) == (ctl, hat), name
        assert meta["admittance"] in GUARDED_NAMES if adm == "GuardedAdmittance" else meta["admittance"] == adm, name
        assert (out / f"{name}.npz").is_file()
        assert SimResult.load(out / name).meta == {k: v for k, v in meta.items() if k != FINGERPRINT}
    cr = json.loads((out / "clean_riccati.json").read_text())
    assert cr["observer"] == "MomentumObserver" and cr["admittance_model"] == "mdk"
    assert cr["tau_hat_control_cutoff"] == 2.0 and cr["guard"] == "default"
    pr = json.loads((out / "printed_sideways.json").read_text())
    assert pr["tau_hat_control_cutoff"] == "inf" and pr["guard"] is None and pr["admittance_model"] == "static"
    assert json.loads((out / "computed_torque.json").read_text())["tau_hat_control_cutoff"] is None
    pt = json.loads((out / "payload_tare.json").read_text())
    assert pt["observer"] == "CorrectedObserver" and pt["payload_kg"] == 1.0
    assert "payload_weight_torque_nm" in pt


def test_proposed_estimate_enters_eq35(runs):
    res, _ = runs
    a, b = res["clean_riccati"], res["no_tau_hat"]
    assert np.all(np.isfinite(a["tau"])) and "eta" in a
    dtau = np.abs(a["tau"] - b["tau"]).max(axis=1)
    before, push = a.t < T_ON, (a.t >= T_ON) & (a.t < T_OFF)
    assert dtau[before].max() < 1e-6          # no push: the estimate is ~0 and so is its effect
    assert dtau[push].max() > 1e-2            # the push: τ̂ (low-passed) changes the torque of eq. (35)
    np.testing.assert_allclose(a["tau_ext_hat"][before], b["tau_ext_hat"][before], atol=1e-9)


def test_clean_run_metrics(runs, short_config):
    m = expC.run_metrics(runs[0]["clean_riccati"], short_config)
    assert m["rise_time_90_s"][0] is None                 # a vertical force: no torque on e1
    assert m["steady_error_pct"][0] is None
    assert m["rise_time_90_s"][1] <= 0.05
    assert m["steady_error_pct"][1] <= 2.0
    assert m["modification_max_rad"][0] <= 1e-3
    assert m["modification_push_max_rad"][1] > 0.1
    assert max(m["no_force_max_abs_nm"]) < 1e-6
    assert m["funnel_violations"] == [0, 0] and m["clip_steps"] == 0
    assert m["joint_stop_contacts"]["steps"] == 0
    acc = expC.scheme_lines(m, short_config["active"], noisy=False)
    # q_r settles in ~2 s after the push: a 1.5 s run is too short for the return line only
    assert {k for k, v in acc.items() if not v["ok"]} <= {"w0_back_within_0.001"}
    assert expC.run_metrics(runs[0]["computed_torque"], short_config)["funnel_violations"] is None


def test_uncertain_plant_tare(runs, short_config):
    r = runs[0]["payload_tare"]
    t0, t1 = short_config["remedies"]["tare"]
    assert "tau_ext_hat_raw" in r
    assert np.all(r["tau_ext_hat"][r.t < t1 - 1e-9] == 0.0)           # nothing passes while the tare is open
    assert np.abs(r["tau_ext_hat_raw"][(r.t > t0) & (r.t < T_ON)]).max() > 0.1   # the payload's weight, raw
    # after the window: raw − a constant bias, the mean of the raw estimate over [t0, t1)
    after = r.t >= t1 + 1e-9
    bias = r["tau_ext_hat_raw"][after] - r["tau_ext_hat"][after]
    np.testing.assert_allclose(bias, bias[0] + 0 * bias, rtol=0, atol=1e-12)
    window = (r.t >= t0 - 1e-9) & (r.t < t1 - 1e-9)
    np.testing.assert_allclose(bias[0], r["tau_ext_hat_raw"][window].mean(axis=0), rtol=1e-12, atol=1e-12)


def test_identify_plant_friction_runs(short_config):
    # the short run moves w0 one way only: its Coulomb term cannot be identified, and is said so
    with pytest.warns(RuntimeWarning, match=r"joint 1 moved in one direction only"):
        res, fit = expC.identify_plant_friction(short_config)
    assert list(fit.coulomb_fitted) == [True, False]
    assert isinstance(fit, FrictionFit) and fit.samples > 0
    assert res.meta["tau_hat_in_control"] is False and res.meta["forces"] == []
    assert "tau_friction" in res and len(fit.friction.viscous) == 2


# ---------------------------------------------------------------------------- joint-stop contacts
def test_joint_stop_contacts_counted(runs, short_config):
    r = runs[0]["printed_sideways"]
    lower = -0.05
    at = r["at_limit"]
    np.testing.assert_array_equal(at[:, 0], r["q"][:, 0] <= lower + LIMIT_CONTACT_TOL)
    rep = r.meta["joint_stop_contacts"]
    hits = np.flatnonzero(at[:, 0])
    assert hits.size > 0, "the printed scheme with a sideways push should drive e1 into its stop"
    assert rep["per_joint"]["e1"] == {"steps": int(hits.size), "first_time_s": pytest.approx(r.t[hits[0]])}
    assert T_ON <= rep["per_joint"]["e1"]["first_time_s"] < T_OFF
    assert rep["per_joint"]["w0"] == {"steps": 0, "first_time_s": None}
    assert rep["steps"] == int(at.any(axis=1).sum())
    m = expC.run_metrics(r, short_config)
    assert m["joint_stop_contacts"] == rep
    acc = expC.scheme_lines(m, short_config["active"], noisy=False)
    assert acc["joint_stop_contacts_0"] == {"value": rep["steps"], "ok": False}


def test_limit_contact_report_synthetic():
    at = np.zeros((10, 2), bool)
    at[[3, 4, 7], 0] = True
    at[[4, 9], 1] = True
    rep = _limit_contact_report(at, ["e1", "w0"], 0.01)
    assert rep == {"steps": 4, "per_joint": {"e1": {"steps": 3, "first_time_s": pytest.approx(0.03)},
                                             "w0": {"steps": 2, "first_time_s": pytest.approx(0.04)}}}
    assert _limit_contact_report(np.zeros((5, 2), bool), ["e1", "w0"], 0.01)["per_joint"]["e1"] == \
        {"steps": 0, "first_time_s": None}
    assert _limit_contact_report(None, ["e1"], 0.01) is None


# ---------------------------------------------------------------------------- acceptance lines
def _per_joint(joints, **values):
    return [values[j] for j in joints]


def _good_scheme(joints):
    return {
        "joint_stop_contacts": {"steps": 0, "per_joint": {j: {"steps": 0, "first_time_s": None} for j in joints}},
        "clip_steps": 0,
        "funnel_violations": [0] * len(joints),
        "modification_max_rad": _per_joint(joints, e1=5e-4, w0=0.3),
        "modification_push_max_rad": _per_joint(joints, e1=5e-4, w0=0.3),
        "return_max_rad": _per_joint(joints, e1=1e-4, w0=5e-4),
        "rise_time_90_s": _per_joint(joints, e1=None, w0=0.02),
        "steady_error_pct": _per_joint(joints, e1=None, w0=1.0),
    }


def _set(m, key, joints, joint, value):
    m = copy.deepcopy(m)
    if key == "joint_stop_contacts":
        m[key]["steps"] = value
    elif joint is None:
        m[key] = value
    else:
        m[key][joints.index(joint)] = value
    return m


# (line, key, joint, bad value); {tol}: 0.001 clean, 0.005 noisy
SCHEME_FAILS = [
    ("joint_stop_contacts_0", "joint_stop_contacts", None, 3),
    ("clip_steps_0", "clip_steps", None, 1),
    ("funnel_violations_0", "funnel_violations", None, [0, 2]),
    ("funnel_violations_0", "funnel_violations", None, None),
    ("w0_modification_ge_0.01", "modification_push_max_rad", "w0", 0.0099),
    ("rise_time_90_le_50ms", "rise_time_90_s", "w0", 0.051),
    ("rise_time_90_le_50ms", "rise_time_90_s", "w0", None),
    ("steady_error_le_2pct", "steady_error_pct", "w0", 2.01),
    ("steady_error_le_2pct", "steady_error_pct", "w0", None),
    ("e1_modification_le_{tol}", "modification_max_rad", "e1", "over"),
    ("w0_back_within_{tol}", "return_max_rad", "w0", "over"),
]


def _bad(value, noisy):
    return (5e-3 if noisy else 1e-3) * 1.01 if value == "over" else value


@pytest.mark.parametrize("joints", [["e1", "w0"], ["w0", "e1"]])
@pytest.mark.parametrize("noisy", [False, True])
def test_scheme_lines_each_line_can_fail(joints, noisy):
    tol = "0.005" if noisy else "0.001"
    good = _good_scheme(joints)
    base = expC.scheme_lines(good, joints, noisy=noisy)
    assert all(v["ok"] for v in base.values()), base
    assert {ln.format(tol=tol) for ln, *_ in SCHEME_FAILS} == set(base)      # every line is tested below
    for line, key, joint, value in SCHEME_FAILS:
        line = line.format(tol=tol)
        acc = expC.scheme_lines(_set(good, key, joints, joint, _bad(value, noisy)), joints, noisy=noisy)
        failed = {k for k, v in acc.items() if not v["ok"]}
        assert failed == {line}, (line, key, value, failed)


def test_scheme_lines_thresholds_inclusive_and_values():
    joints = ["e1", "w0"]
    m = _good_scheme(joints)
    m["rise_time_90_s"][1], m["steady_error_pct"][1] = 0.05, 2.0
    m["modification_push_max_rad"][1], m["modification_max_rad"][0], m["return_max_rad"][1] = 0.01, 1e-3, 1e-3
    acc = expC.scheme_lines(m, joints, noisy=False)
    assert all(v["ok"] for v in acc.values()), acc
    assert acc["rise_time_90_le_50ms"]["value"] == 0.05 and acc["funnel_violations_0"]["value"] == [0, 0]
    # 2e-3 on e1: too much noise-free, within the noisy tolerance
    m["modification_max_rad"][0] = m["return_max_rad"][1] = 2e-3
    assert not expC.scheme_lines(m, joints, noisy=False)["e1_modification_le_0.001"]["ok"]
    assert expC.scheme_lines(m, joints, noisy=True)["e1_modification_le_0.005"]["ok"]
    assert expC.scheme_lines(m, joints, noisy=True)["w0_back_within_0.005"]["ok"]
    with pytest.raises(ValueError, match="need joints e1 and w0"):
        expC.scheme_lines(m, ["s0", "s1"], noisy=False)


def _good_all(joints):
    return {
        "clean_riccati": _good_scheme(joints),
        "noisy_riccati": _good_scheme(joints),
        "static_guarded": {"joint_stop_contacts": {"steps": 0, "per_joint": {}}},
        "payload_tare": {"steady_error_pct": _per_joint(joints, e1=None, w0=3.0),
                         "modification_max_rad": _per_joint(joints, e1=5e-4, w0=0.3)},
        "friction_tare": {"modification_max_rad": _per_joint(joints, e1=1e-2, w0=0.3)},
        "friction_model": {"modification_max_rad": _per_joint(joints, e1=1e-3, w0=0.3)},
    }


def _acceptance_fails():
    """(block, line, mutate(metrics, joints)) for every line of experiment_lines()."""
    out = []
    for block, run, noisy in (("proposed_clean", "clean_riccati", False), ("proposed_noisy", "noisy_riccati", True)):
        tol = "0.005" if noisy else "0.001"
        for line, key, joint, value in SCHEME_FAILS:
            def mutate(m, joints, run=run, key=key, joint=joint, value=_bad(value, noisy)):
                m[run] = _set(m[run], key, joints, joint, value)
            out.append((block, line.format(tol=tol), mutate))

    def contacts(m, joints):
        m["static_guarded"]["joint_stop_contacts"]["steps"] = 1

    def payload_steady(m, joints):
        m["payload_tare"]["steady_error_pct"][joints.index("w0")] = 5.01

    def payload_steady_none(m, joints):
        m["payload_tare"]["steady_error_pct"][joints.index("w0")] = None

    def payload_e1(m, joints):
        m["payload_tare"]["modification_max_rad"][joints.index("e1")] = 1.01e-3

    def friction_ratio(m, joints):
        m["friction_model"]["modification_max_rad"][joints.index("e1")] = 2.5e-3     # ratio 4

    out += [("static_guarded", "joint_stop_contacts_0", contacts),
            ("payload_tare", "w0_push_estimate_steady_le_5pct", payload_steady),
            ("payload_tare", "w0_push_estimate_steady_le_5pct", payload_steady_none),
            ("payload_tare", "e1_modification_le_1e-3", payload_e1),
            ("friction", "e1_modification_ratio_ge_5", friction_ratio)]
    return out


@pytest.mark.parametrize("joints", [["e1", "w0"], ["w0", "e1"]])
def test_acceptance_each_line_can_fail(joints):
    good = _good_all(joints)
    base = expC.experiment_lines(good, joints)
    assert base["all_ok"] is True
    lines = {(b, ln) for b, block in base.items() if b != "all_ok" for ln in block}
    fails = _acceptance_fails()
    assert {(b, ln) for b, ln, _ in fails} == lines                 # every line is tested
    for block, line, mutate in fails:
        m = copy.deepcopy(good)
        mutate(m, joints)
        acc = expC.experiment_lines(m, joints)
        failed = {(b, ln) for b, blk in acc.items() if b != "all_ok" for ln, v in blk.items() if not v["ok"]}
        assert failed == {(block, line)}, (block, line, failed)
        assert acc["all_ok"] is False


def test_friction_identification_reads_only_its_own_settings(short_config, monkeypatch):
    """The fit's smooth-sign scale is the remedy's own ([remedies] v_s), never the plant's: the
    plant's friction changed to values no setting of the identification shares reaches the fit
    only through the plant's torques."""
    cfg = copy.deepcopy(short_config)
    cfg["duration"] = cfg["remedies"]["identification_duration"] = 0.3
    cfg["remedies"]["tare"] = [0.05, 0.1]
    cfg["uncertainty"]["v_s"] = 0.0137
    seen = {}

    def fit(qd, tau, v_s, **kw):
        seen["v_s"] = v_s

    monkeypatch.setattr(expC, "identify_friction", fit)
    expC.identify_plant_friction(cfg)
    assert seen["v_s"] == cfg["remedies"]["v_s"] != cfg["uncertainty"]["v_s"]


def test_acceptance_friction_ratio_value():
    joints = ["e1", "w0"]
    m = _good_all(joints)
    line = expC.experiment_lines(m, joints)["friction"]["e1_modification_ratio_ge_5"]
    assert line["value"] == {"without_model": 1e-2, "with_model": 1e-3, "ratio": pytest.approx(10.0)}
    m["friction_model"]["modification_max_rad"][0] = 0.0          # the model removes it all
    line = expC.experiment_lines(m, joints)["friction"]["e1_modification_ratio_ge_5"]
    assert line["ok"] and math.isinf(line["value"]["ratio"])
    m["friction_model"]["modification_max_rad"][0] = 2e-3        # exactly 5: passes
    assert expC.experiment_lines(m, joints)["friction"]["e1_modification_ratio_ge_5"]["ok"]


def test_acceptance_by_joint_name():
    a = expC.experiment_lines(_good_all(["e1", "w0"]), ["e1", "w0"])
    b = expC.experiment_lines(_good_all(["w0", "e1"]), ["w0", "e1"])
    assert a == b


# ---------------------------------------------------------------------------- metric definitions / errors
def _synthetic_run(delay_steps=0, duration=1.0):
    """A SimResult with a 2 N m step on joint 2 over [0.3, 0.8) s, estimated ``delay_steps`` late."""
    t = np.arange(0, duration, 1e-3)
    tau = np.zeros((t.size, 2))
    tau[(t >= 0.3) & (t < 0.8), 1] = 2.0
    hat = np.roll(tau, delay_steps, axis=0)
    z = np.zeros((t.size, 2))
    sig = {"tau_ext": tau, "tau_ext_hat": hat, "q": z, "q_r": z, "q_d": z}
    meta = {"clip_steps": 0, "joint_stop_contacts": None, "controller_kind": "computed_torque",
            "forces": [{"force": [0, 0, -10], "t_start": 0.3, "t_end": 0.8}]}
    cfg = {"force": {"t_start": 0.3, "t_end": 0.8},
           "metrics": {"steady_window": [0.4, 0.8], "rise_window": 0.2, "min_torque": 0.05, "return_delay": 0.1}}
    return SimResult(t=t, signals=sig, meta=meta), cfg


def test_metrics_none_for_unloaded_joint():
    res, cfg = _synthetic_run()
    m = expC.estimate_metrics(res, cfg)
    assert m["rise_time_90_s"] == [None, 0.0]
    assert m["steady_error_pct"] == [None, 0.0]
    assert m["true_torque_mean_nm"] == [0.0, 2.0]


def test_metrics_of_a_delayed_estimate():
    # an estimate 20 samples late: rise 20 ms, steady error 0 (the window starts 100 ms after the step),
    # rms error sqrt(2 * 20 / 1000) * 2 N m (two 20-sample gaps of 2 N m: on and off)
    res, cfg = _synthetic_run(delay_steps=20)
    m = expC.estimate_metrics(res, cfg)
    assert m["rise_time_90_s"][1] == pytest.approx(0.020, abs=1e-9)
    assert m["steady_error_pct"][1] == 0.0
    assert m["tau_ext_rms_error"] == pytest.approx([0.0, 2.0 * np.sqrt(40 / 1000)], rel=1e-12)
    assert m["no_force_max_abs_nm"] == [0.0, 0.0]


def test_run_metrics_modification_windows():
    res, cfg = _synthetic_run()
    q_d = np.zeros((res.t.size, 2))
    q_r = q_d.copy()
    q_r[:, 1] = np.where((res.t >= 0.3) & (res.t < 0.8), 0.2, 0.0) + np.where(res.t >= 0.9, 1e-3, 0.0)
    q_r[res.t < 0.1, 1] = 0.5                                       # before the push: only in the run's max
    res.signals.update(q_r=q_r, q_d=q_d, q=q_r.copy())
    m = expC.run_metrics(res, cfg)
    assert m["modification_max_rad"] == [0.0, 0.5]
    assert m["modification_push_max_rad"] == [0.0, 0.2]
    assert m["return_max_rad"] == [0.0, pytest.approx(1e-3)]
    assert m["funnel_violations"] is None and m["tracking_rms_rad"] == [0.0, 0.0]


def test_metrics_push_from_the_first_sample_rejected():
    res, cfg = _synthetic_run()
    cfg["force"]["t_start"] = 0.0
    with pytest.raises(ValueError, match="must be after the first sample"):
        expC.estimate_metrics(res, cfg)
    with pytest.raises(ValueError, match="must be after the first sample"):
        expC.run_metrics(res, cfg)


def test_metrics_push_after_the_run_rejected():
    res, cfg = _synthetic_run()
    cfg["force"]["t_start"], cfg["force"]["t_end"] = 1.2, 1.5
    with pytest.raises(ValueError, match=r"force.t_start = 1.2 s is after the end of the run \(0.999 s\)"):
        expC.estimate_metrics(res, cfg)
    with pytest.raises(ValueError, match="before the return check starts"):
        expC.run_metrics(res, cfg)


def test_run_metrics_run_ends_before_the_return_window():
    res, cfg = _synthetic_run()
    cfg["metrics"]["return_delay"] = 0.25       # return check from 1.05 s; the run ends at 0.999 s
    with pytest.raises(ValueError, match=r"the run ends at 0.999 s, before the return check starts \(0.8 s \+ return_delay 0.25 s\)"):
        expC.run_metrics(res, cfg)
    cfg["metrics"]["return_delay"] = 0.1
    assert "return_max_rad" in expC.run_metrics(res, cfg)


def test_run_metrics_without_a_push():
    res, cfg = _synthetic_run()
    res.meta["forces"] = []
    m = expC.run_metrics(res, cfg)
    assert "return_max_rad" not in m and "rise_time_90_s" not in m


# ---------------------------------------------------------------------------- LowPassEstimate
def test_low_pass_inf_passes_the_estimate():
    seq = iter(np.random.default_rng(0).standard_normal((20, 2)))
    vals = []

    def source():
        vals.append(next(seq))
        return vals[-1]

    lp = expC.LowPassEstimate(source, math.inf, 1e-3, 2)
    for _ in range(20):
        np.testing.assert_allclose(lp(), vals[-1], rtol=1e-15, atol=1e-15)   # y + 1 (τ̂ − y): τ̂ up to rounding


@pytest.mark.parametrize("cutoff", [2.0, 50.0])
def test_low_pass_step_response(cutoff):
    dt = 1e-3
    lp = expC.LowPassEstimate(lambda: np.array([1.0, -3.0]), cutoff, dt, 2)
    y = np.array([lp() for _ in range(2000)])
    t = np.arange(1, 2001) * dt                                   # k calls: y_k = 1 - e^{-ω_c k dt}
    np.testing.assert_allclose(y, np.outer(1 - np.exp(-cutoff * t), [1.0, -3.0]), rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("cutoff", [0.0, -1.0, float("nan"), -math.inf])
def test_low_pass_bad_cutoff(cutoff):
    with pytest.raises(ValueError, match="LowPassEstimate cutoff must be > 0"):
        expC.LowPassEstimate(lambda: np.zeros(2), cutoff, 1e-3, 2)


# ---------------------------------------------------------------------------- configuration
REQUIRED = {
    None: ["duration", "arm", "active", "q0", "qd0"],
    "reference": ["offset", "amplitude", "period", "phase"],
    "force": ["force", "t_start", "t_end", "link", "point"],
    "observer": ["omega", "R", "A_tau", "discretization"],
    "baseline": ["K_O", "discretization"],
    "admittance": ["K_d", "M_d", "D_d"],
    "guard": ["margin", "max_speed", "static_max_speed"],
    "control_estimate": ["cutoff"],
    "controller": ["gains", "funnel", "network"],
    "computed_torque": ["kp", "kd"],
    "noise": ["q_std", "qd_std", "seed"],
    "uncertainty": ["payload_mass", "payload_link", "payload_offset", "payload_inertia", "viscous", "coulomb", "v_s"],
    "remedies": ["tare", "dead_band", "identification_duration", "min_speed", "v_s"],
    "metrics": ["steady_window", "rise_window", "min_torque", "return_delay"],
}


def test_shipped_config_has_every_section():
    cfg = experiments.load_config("admittance")
    for section, keys in REQUIRED.items():
        block = cfg if section is None else cfg.get(section)
        assert isinstance(block, dict), f"missing section [{section}]"
        missing = [k for k in keys if k not in block]
        assert not missing, f"[{section}] lacks {missing}"
    n = len(cfg["active"])
    assert set(cfg["active"]) >= {"e1", "w0"}
    for section, key in (("admittance", "K_d"), ("admittance", "M_d"), ("admittance", "D_d"),
                         ("uncertainty", "viscous"), ("uncertainty", "coulomb"), ("remedies", "dead_band"),
                         ("computed_torque", "kp"), ("computed_torque", "kd"), ("reference", "offset")):
        assert len(cfg[section][key]) == n, (section, key)
    assert 0 < cfg["force"]["t_start"] < cfg["force"]["t_end"] < cfg["duration"]
    assert cfg["remedies"]["tare"][1] <= cfg["force"]["t_start"]
    assert cfg["force"]["t_end"] + cfg["metrics"]["return_delay"] < cfg["duration"]
    assert {"k1", "k2"} <= set(cfg["controller"]["gains"])
    assert {"rho0", "rho_inf", "sigma", "p"} <= set(cfg["controller"]["funnel"])


def test_shipped_config_builds_every_piece():
    """Every builder reads what it needs from the shipped configuration (a missing key is a KeyError)."""
    cfg = experiments.load_config("admittance")
    plant = expC.make_plant(cfg, payload=True, friction=True)
    try:
        assert plant.payload.mass == cfg["uncertainty"]["payload_mass"]
        assert plant.friction.viscous == tuple(cfg["uncertainty"]["viscous"])
        q_d, _, _ = expC.make_reference(cfg)(0.0)
        np.testing.assert_allclose(q_d, cfg["q0"], atol=1e-12)      # the trajectory starts on the posture
        assert expC.make_force(cfg).t_start == cfg["force"]["t_start"]
        for kind in expC.OBSERVERS:
            expC.make_observer(kind, cfg, plant.fast_model, plant.dt)
        for model in ("static", "mdk"):
            assert not isinstance(expC.make_admittance(model, cfg, plant, None), GuardedAdmittance)
        g = expC.make_admittance("mdk", cfg, plant, "default")
        assert g.guard.max_speed == tuple(np.broadcast_to(cfg["guard"]["max_speed"], (2,)).tolist()) and g.guard.margin == cfg["guard"]["margin"]
        assert expC.make_admittance("static", cfg, plant, "static").guard.max_speed == (cfg["guard"]["static_max_speed"],) * 2
        obs = expC.make_observer("riccati", cfg, plant.fast_model, plant.dt)
        assert type(expC.make_controller(expC.Case(), cfg, plant, obs)).__name__ == "PrescribedPerformanceNN"
        assert type(expC.make_controller(expC.CASES["computed_torque"], cfg, plant, obs)).__name__ == "ComputedTorque"
        expC.controller_funnel(cfg)
        CorrectedObserver(obs, plant.dt, tare=expC.Tare(*cfg["remedies"]["tare"]), dead_band=cfg["remedies"]["dead_band"])
    finally:
        plant.close()
    res, _ = _synthetic_run()
    expC.estimate_metrics(res, dict(cfg, force={"t_start": 0.3, "t_end": 0.8}))


def test_bad_builder_arguments(short_config):
    cfg = copy.deepcopy(short_config)
    fake = SimpleNamespace(n=2, dt=1e-3, lower=np.array([-0.05, -3.0]), upper=np.array([2.6, 3.0]))
    with pytest.raises(ValueError, match="unknown observer 'kalman'"):
        expC.make_observer("kalman", cfg, None, 1e-3)
    with pytest.raises(ValueError, match="unknown admittance model 'spring'"):
        expC.make_admittance("spring", cfg, fake, None)
    cfg["admittance"]["K_d"] = [10.0, -1.0]
    with pytest.raises(ValueError, match="K_d must be positive definite"):
        expC.make_admittance("static", cfg, fake, None)
    with pytest.raises(ValueError, match="unknown controller 'bang_bang'"):
        expC.make_controller(expC.Case(controller="bang_bang"), cfg, fake, None)
