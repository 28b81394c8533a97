"""experiment fullarm: the capstone's loop on all seven joints from a real recording (short runs),
its targets, the payload remedy, the push's Jacobian and acceptance lines that can fail."""
import copy
import importlib.util
import json
import re

import numpy as np
import pytest

from admit_course.cli import main
from admit_course.experiments import config_path, load_config
from admit_course.experiments import fullarm as FA
from admit_course.robot._fast_rigid_body import FastRigidBodyModel
from admit_course.robot.baxter import Baxter
from admit_course.robot.urdf import ARM_JOINTS

#: a 1.6 s run: the tare, a push and the return inside it
SHORT = {"duration": "1.6", "t_start": "0.6", "t_end": "1.0", "tare": "[0.1, 0.5]", "identification_start": "0.1",
         "steady_window": "[0.75, 1.0]", "return_delay": "0.4", "rise_window": "0.3"}


def _short_toml(tmp_path, **extra) -> str:
    text = config_path("fullarm").read_text()
    for key, value in {**SHORT, **extra}.items():
        text, n = re.subn(rf"^{key} = [^#\n]*", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    path = tmp_path / "fullarm.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def cfg():
    return load_config("fullarm")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The command on the short configuration: its metrics.json and output folder."""
    tmp = tmp_path_factory.mktemp("fullarm")
    out = tmp / "out"
    assert main(["experiment", "fullarm", "--config", _short_toml(tmp), "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "metrics.json").read_text()), out


def test_the_shipped_configuration_validates(cfg):
    # the schema is checked by load_config where the package has its schema module
    assert (FA.SCHEMA is not None) == (importlib.util.find_spec("admit_course.experiments.schema") is not None)
    assert cfg["active"] == list(ARM_JOINTS) and cfg["arm"] == "left"
    assert cfg["controller"]["funnel"]["rho0"] == 0.2 and cfg["controller"]["funnel"]["rho_inf"] == 0.03   # paper


def test_seven_targets_inside_the_limits_and_the_shoulder_offset(cfg):
    op = FA.load_operator(cfg)
    with Baxter(arm="left", active=ARM_JOINTS) as b:
        lo, hi = b.lower + cfg["guard"]["margin"], b.upper - cfg["guard"]["margin"]
    assert np.all(op.ref.q >= lo) and np.all(op.ref.q <= hi)
    assert op.info["front_end_clipped_samples"]["s1"] == len(op.traj.t)   # the front end clips s1 throughout
    assert all(v == 0 for j, v in op.info["front_end_clipped_samples"].items() if j != "s1")
    assert op.info["q_d_peak_to_peak_rad"]["s1"] > 0.1                      # the operator's motion kept
    assert op.info["qdd_from_derivative"] == ["s1"] and op.info["qdd_derivative_vs_front_end_max_abs"] < 0.05
    np.testing.assert_allclose(op.ref.q[:, 3], op.traj.q[:, 3], atol=1e-12)  # an unclipped joint is the front end's
    without = copy.deepcopy(cfg)
    without["recording"]["offset"] = [0.0] * 7
    with pytest.raises(ValueError, match=r"s1 in \[1\.05"):
        FA.load_operator(without)


@pytest.mark.parametrize("change, match", [
    ({"duration": 6.0}, "longer than the recording"),
    ({"force": {"t_start": 4.0, "t_end": 5.5}}, "force window"),
    ({"active": ["e1", "w0"]}, "all seven joints"),
])
def test_bad_runs_are_named(cfg, change, match):
    bad = copy.deepcopy(cfg)
    for k, v in change.items():
        bad[k] = {**bad[k], **v} if isinstance(v, dict) else v
    with pytest.raises(ValueError, match=match):
        FA.load_operator(bad)


def test_with_payload_is_the_urdf_payload_model_and_the_fit_recovers_it(cfg):
    u = cfg["uncertainty"]
    op = FA.load_operator(cfg)
    with Baxter(arm="left", active=ARM_JOINTS, payload=FA.expC.make_payload(cfg)) as b:
        model = FA.with_payload(b.model, u["payload_link"], u["payload_mass"], u["payload_offset"], u["payload_inertia"])
        rng = np.random.default_rng(0)
        for _ in range(5):
            q, qd = rng.uniform(b.lower, b.upper), rng.uniform(-2, 2, 7)
            for x, y in zip(model.terms(q, qd), b.true_model.terms(q, qd)):
                assert np.abs(x - y).max() <= 1e-12
        # what a nominal observer reads of the payload along the operator's motion: the fit finds it
        true, nominal = FastRigidBodyModel(b.true_model), FastRigidBodyModel(b.model)
        k = slice(300, 4300, 4)
        t, q, qd, qdd = op.ref.t[k], op.ref.q[k], op.ref.qd[k], op.ref.qdd[k]
        res = np.array([true.inverse_dynamics(*s) - nominal.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
        fit = FA.identify_payload(b.model, u["payload_link"], t, q, qd, res, stride=1)
    assert abs(fit.mass - u["payload_mass"]) < 1e-3
    assert np.abs(np.array(fit.offset) - u["payload_offset"]).max() < 1e-3
    assert abs(fit.inertia - u["payload_inertia"]) < 2e-4
    assert max(fit.rms_residual) < 1e-3 < max(fit.rms_raw)
    with pytest.raises(ValueError, match="not moved"):
        FA.with_payload(b.model, "torso", 1.0, (0, 0, 0))
    with pytest.raises(ValueError, match="8 samples"):
        FA.identify_payload(b.model, u["payload_link"], t[:4], q[:4], qd[:4], res[:4], stride=1)


def test_the_short_run_writes_runs_figure_and_metrics(short_run):
    m, out = short_run
    for name, *_ in FA.RUNS:
        assert (out / f"{name}.npz").is_file() and (out / f"{name}.json").is_file()
    assert (out / "fullarm.png").is_file()
    assert m["joints"] == list(ARM_JOINTS)
    assert m["payload"]["observer_model"] == "nominal + identified payload" and m["payload_tare"]["observer_model"] == "nominal"
    fit = m["payload_identification"]["identified"]
    assert abs(fit["mass"] - 1.0) < 0.05
    f = m["payload"]["features"]
    assert (f["l_M"], f["l_C"], f["W_M"], f["W_C"], f["W_G"]) == (12, 24, [84, 7], [168, 7], [12, 7])
    assert set(m["acceptance"]) == set(m["payload"]["acceptance"])
    for line in m["acceptance"].values():
        assert set(line) == {"value", "ok"} and isinstance(line["ok"], bool)


def test_which_joints_the_push_moves_comes_from_the_jacobian(short_run):
    m, _ = short_run
    push = m["push"]
    assert push["link"] == "left_upper_forearm" and push["link_moved_by"] == ["s0", "s1", "e0", "e1", "w0"]
    assert push["structurally_zero"] == ["w1", "w2"] and push["JtF_max_abs_nm"]["w1"] == 0.0
    assert push["pushed"] == ["s0", "s1", "e0", "e1", "w0"] and push["not_pushed"] == ["w1", "w2"]
    assert push["pybullet_jacobian_agreement_max_abs_nm"] < 1e-9


def test_every_acceptance_line_can_fail(short_run, cfg):
    m, _ = short_run
    base = m["payload"]
    push = m["push"]
    i = ARM_JOINTS.index
    breaks = {
        "funnel_violations_0_all_joints": lambda x: x.__setitem__("funnel_violations", [0, 0, 0, 0, 0, 1, 0]),
        "clip_steps_0": lambda x: x.__setitem__("clip_steps", 1),
        "joint_stop_contacts_0": lambda x: x["joint_stop_contacts"].__setitem__("steps", 2),
        "weights_growth_last_quarter_lt_0.1": lambda x: x["weights"].__setitem__("growth_last_quarter", 0.2),
        "weights_below_sigma_modification_bound": lambda x: x["weights"].__setitem__("max_over_bound", 1.5),
        "pushed_joints_estimate_steady_le_5pct": lambda x: x["steady_error_pct"].__setitem__(i("e1"), 6.0),
        "pushed_joints_bent_ge_0.01rad": lambda x: x["modification_push_max_rad"].__setitem__(i("w0"), 0.005),
        "unpushed_joints_not_bent_le_0.001rad": lambda x: x["modification_max_rad"].__setitem__(i("w2"), 0.002),
    }
    assert set(breaks) == set(FA.acceptance(base, cfg, push))
    for name, brk in breaks.items():
        x = copy.deepcopy(base)
        brk(x)
        lines = FA.acceptance(x, cfg, push)
        assert not lines[name]["ok"], name
    # a steady error that is not defined (a joint below min_torque) fails, it does not pass
    x = copy.deepcopy(base)
    x["steady_error_pct"][i("w0")] = None
    assert not FA.acceptance(x, cfg, push)["pushed_joints_estimate_steady_le_5pct"]["ok"]


def test_the_short_runs_numbers(short_run):
    """The loop on seven joints, 1.6 s: the lines that a short run can meet (not the unpushed
    joints' 1e-3 rad: the payload fitted on 1.5 s in which the operator barely moves is not good
    enough for the wrist; the shipped 5.1 s run is, notebook 10)."""
    m, _ = short_run
    a = m["acceptance"]
    for name in ("funnel_violations_0_all_joints", "clip_steps_0", "joint_stop_contacts_0",
                 "pushed_joints_bent_ge_0.01rad", "weights_below_sigma_modification_bound"):
        assert a[name]["ok"], (name, a[name]["value"])
    w = m["payload"]["weights"]
    assert 0 < w["norm_max"] and w["max_over_bound"] < 1.0
    assert m["payload"]["features"]["activation_min_M"] > 0.5
