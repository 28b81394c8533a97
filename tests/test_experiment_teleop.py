"""The capstone (admit_course.experiments.teleop): seven joints from the operator's moving arm, the
mapping's scale and offset, bad input, the out-of-sample remedy, acceptance lines that can fail,
and the animation (one short run of the command shared by the tests)."""
import copy
import json
import re

import imageio.v3 as iio
import numpy as np
import pytest

from admit_course.cli import main
from admit_course.experiments import config_path, load_config
from admit_course.experiments import teleop as TP
from admit_course.loop.simulate import SimResult
from admit_course.robot.baxter import Baxter
from admit_course.robot.urdf import ARM_JOINTS

#: a 1.6 s run: the tare, a push and the return inside it; every study shortened
SHORT = {"duration": "1.6", "t_start": "0.6", "t_end": "1.0", "tare": "[0.1, 0.5]", "steady_window": "[0.75, 1.0]",
         "return_delay": "0.4", "rise_window": "0.3", "mismatch": "[0.1]",
         "width": "320", "height": "180", "gif_width": "160"}
SECTION_KEYS = {("excitation", "duration"): "1.2", ("sensitivity", "duration"): "1.05", ("ablation", "duration"): "1.6",
                ("ablation", "rho_inf"): "[0.03]", ("ablation", "contact_k1_scale"): "[1.0]",
                ("ablation", "contact_still"): "false", ("bandwidth", "omega"): "[150.0]",
                ("bandwidth", "duration"): "1.05"}


def _short_toml(tmp_path) -> str:
    text = config_path("teleop").read_text()
    for key, value in SHORT.items():
        text, n = re.subn(rf"^{key} = [^#\n]*", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    for (section, key), value in SECTION_KEYS.items():
        head = text.index(f"[{section}]" if section != "excitation" else "[remedies.excitation]")
        tail, n = re.subn(rf"^{key} = [^#\n]*", f"{key} = {value}", text[head:], count=1, flags=re.M)
        assert n == 1, (section, key)
        text = text[:head] + tail
    path = tmp_path / "teleop.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def cfg():
    return load_config("teleop")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The command on the short configuration, with --check: its exit status, metrics.json and folder."""
    tmp = tmp_path_factory.mktemp("teleop")
    out = tmp / "out"
    rc = main(["experiment", "teleop", "--config", _short_toml(tmp), "--out", str(out), "--quiet", "--check"])
    return rc, json.loads((out / "metrics.json").read_text()), out


# ----------------------------------------------------------------------------- the mapping
def test_the_waving_arm_drives_the_same_arm_not_mirrored(cfg):
    assert cfg["arm"] == cfg["operator_arm"] == "right" and cfg["active"] == list(ARM_JOINTS)
    assert cfg["controller"]["funnel"]["rho0"] == 0.2 and cfg["controller"]["funnel"]["rho_inf"] == 0.03   # paper
    assert cfg["controller"]["funnel"]["sigma"] == 5.0


def test_targets_are_the_stated_scale_and_offset_of_the_mapped_angles(cfg):
    from admit_course.teleop.arm_mapping import to_baxter, to_baxter_rates

    op = TP.load_operator(cfg)
    mp = cfg["mapping"]["Ges01_wavehand"]
    turns = np.array([op.traj.report["turns"][j] for j in ARM_JOINTS])
    mapped = to_baxter(op.traj.human, "right") + 2 * np.pi * turns
    np.testing.assert_allclose(op.ref.q, np.asarray(mp["scale"]) * mapped + np.asarray(mp["offset"]), atol=1e-12)
    np.testing.assert_allclose(op.ref.qd, np.asarray(mp["scale"]) * to_baxter_rates(op.traj.human_d, "right"), atol=1e-12)
    with Baxter(arm="right", active=ARM_JOINTS) as b:
        lo, hi = b.lower + cfg["guard"]["margin"], b.upper - cfg["guard"]["margin"]
        assert np.all(op.ref.q >= lo) and np.all(op.ref.q <= hi)       # inside the limits, never clipped
        lines = TP.travel(op, b.model, cfg)
    g = lines["gripper_travel_ge_0.3m"]
    j = lines["joints_moving_ge_0.3rad_at_least_3"]
    assert g["ok"] and g["value"] >= 0.3 and j["ok"] and j["value"]["count"] >= 3
    assert op.info["operator_wrist_travel_m"] > 1.0 and op.info["warning"] is None   # the waving arm


def test_an_offset_leaving_the_limits_names_the_joint_and_the_time(cfg):
    c = copy.deepcopy(cfg)
    c["mapping"]["Ges01_wavehand"]["offset"][1] = 0.95      # s1 lowered too far: past its stop at 1.047 rad
    with pytest.raises(ValueError, match=r"recording Ges01_wavehand: target s1 = 1\.\d{3} rad at t = \d+\.\d{3} s lies "
                                         r"outside its limits .* change mapping.<recording>.scale or offset"):
        TP.load_operator(c)


def test_the_idle_arm_is_run_with_a_warning_giving_its_travel(cfg):
    c = copy.deepcopy(cfg)
    c["operator_arm"] = "left"                               # the operator's idle arm in Ges01
    with pytest.warns(UserWarning, match=r"the operator's left wrist travels 0\.0\d\d m peak to peak"):
        op = TP.load_operator(c)
    assert op.info["mirrored"] is True and op.info["warning"]
    with Baxter(arm="right", active=ARM_JOINTS) as b:
        lines = TP.travel(op, b.model, c)                     # the mapping's two lines fail on the idle arm
    assert not lines["gripper_travel_ge_0.3m"]["ok"] and lines["gripper_travel_ge_0.3m"]["value"] < 0.3
    assert not lines["joints_moving_ge_0.3rad_at_least_3"]["ok"]


def test_an_unknown_recording_is_refused_with_the_valid_ones(cfg, tmp_path, capsys):
    with pytest.raises(ValueError, match=r"unknown recording 'Ges99'; valid recordings: Ges01_wavehand, Ges06_chickenwing"):
        TP.with_recording(cfg, "Ges99")
    assert main(["experiment", "teleop", "--recording", "Ges99", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "valid recordings: Ges01_wavehand, Ges06_chickenwing" in capsys.readouterr().err


def test_the_other_recording_maps_inside_the_limits(cfg):
    op = TP.load_operator(TP.with_recording(cfg, "Ges06_chickenwing"))
    assert op.info["name"] == "Ges06_chickenwing" and max(op.info["q_d_peak_to_peak_rad"].values()) > 0.3


def test_an_excitation_on_the_evaluated_recording_is_refused(cfg):
    op = TP.load_operator(cfg)
    assert TP.excitation_names(cfg, op) == ["sinusoid", "Ges06_chickenwing"]     # "others": never the evaluated one
    c = copy.deepcopy(cfg)
    c["remedies"]["excitation"]["recordings"] = ["Ges01_wavehand"]
    with pytest.raises(ValueError, match=r"names 'Ges01_wavehand', the evaluated recording: an identification on it is "
                                         r"not out of sample"):
        TP.excitation_names(c, op)
    with pytest.raises(ValueError, match=r"is the evaluated recording"):
        TP.excitation_reference(c, op, "Ges01_wavehand")
    c["remedies"]["excitation"].update(sinusoid=False, recordings=[])
    with pytest.raises(ValueError, match=r"no excitation run"):
        TP.excitation_names(c, op)


# ----------------------------------------------------------------------------- the command
def test_the_command_writes_every_run_and_its_lines(short_run):
    rc, m, out = short_run
    for name in ("excitation_sinusoid", "excitation_Ges06_chickenwing", *TP.RUNS, "evaluation_no_contact"):
        assert (out / f"{name}.npz").is_file() and (out / f"{name}.json").is_file(), name
    acc = m["acceptance"]
    for run in ("nominal", "nominal_noisy", "payload", "payload_noisy"):
        assert {f"{run}.joint_stop_contacts_0", f"{run}.clip_steps_0", f"{run}.funnel_violations_0"} <= set(acc)
    assert "gripper_travel_ge_0.3m" in acc and "joints_moving_ge_0.3rad_at_least_3" in acc
    # --check: status 1 exactly when a line is false
    assert rc == (0 if m["acceptance_all_ok"] else 1)
    assert m["acceptance_failed"] == [k for k, v in acc.items() if not v["ok"]]


def test_no_inverse_crime_the_observer_and_the_fit_never_read_the_plant(short_run):
    rc, m, out = short_run
    assert m["catalogue"]["mismatch_vs_urdf"]["body_mass_rel_max"] > 0.02          # the model is not the plant's
    meta = json.loads((out / "payload.json").read_text())
    assert meta["observer"] == "CorrectedObserver"
    ident = m["identification"]
    assert ident["v_s"] == load_config("teleop")["remedies"]["v_s"] != load_config("teleop")["uncertainty"]["v_s"]
    assert ident["excitation"] == ["sinusoid", "Ges06_chickenwing"]
    te = ident["torque_error"]
    # out of sample (the evaluated trajectory), the identified model explains the torque better than the catalogue
    assert te["identified"]["out_of_sample_evaluated"]["rms_total_nm"] < te["catalogue"]["out_of_sample_evaluated"]["rms_total_nm"]


def test_the_estimate_line_fails_without_the_remedy(short_run):
    rc, m, out = short_run
    key = next(k for k in m["acceptance"] if k.startswith("no_remedy."))
    assert m["acceptance"][key]["ok"] and any(v is not None and v > 5.0 for v in m["acceptance"][key]["value"].values())


def test_ablation_sweep_contact_and_sensitivity_are_reported(short_run):
    rc, m, out = short_run
    a = m["ablation"]
    assert set(a["rows"]) == set(TP.ABLATION)
    assert set(a["rho_inf_sweep"]) >= {"proposed", "no_transformation", "proposed_smallest_rho_inf_held"}
    c = a["sustained_contact"]
    assert list(c["conditions"]) == ["moving_k1x1"] and c["window_s"] == [0.6, 1.6 - 0.4 - 0.1]
    row = c["conditions"]["moving_k1x1"]
    pushed = m["push"]["pushed"]
    for label in ("with", "without"):
        assert len(row[label]["max_abs_e_rad"]) == len(pushed)
        for touch in ("contact", "free"):
            assert (out / f"contact_moving_k1x1_{label}_tau_hat_{touch}.npz").is_file()
    ratio = np.asarray(row["ratio_max_abs_e_without_over_with"])
    assert row["tau_hat_changes_e_measurably"] == bool(np.abs(ratio - 1).max() >= c["measurable_change"])
    assert c["measurable_on"] == [k for k, r in c["conditions"].items() if r["tau_hat_changes_e_measurably"]]
    b = m["bandwidth"]
    assert [r["omega_rad_s"] for r in b["table"]] == [150.0] and b["best"]["omega_rad_s"] == 150.0
    assert (out / "bandwidth_150_nominal_noisy.npz").is_file()
    assert b["best"]["worse_of_clean_and_noisy_max_pct"] == max(b["table"][0]["nominal_max_pct"],
                                                                b["table"][0]["nominal_noisy_max_pct"])
    s = m["sensitivity"]["table"]
    assert [r["mismatch"] for r in s] == [0.1]
    assert all("with_identification_max_pct" in r and "without_identification_max_pct" in r for r in s)


def test_the_animation_moves(short_run):
    """≥ 15 fps; consecutive frames differ; between the first frame and the frame at the largest
    gripper displacement at least 1 % of the robot panel's pixels change (the arm moved)."""
    rc, m, out = short_run
    info = m["animation"]
    assert info["fps"] >= 15 and info["size"] == [320, 180]
    frames = iio.imread(out / "teleop.mp4", index=None)
    assert len(frames) == info["frames"] >= 20
    diffs = [np.abs(frames[k + 1].astype(int) - frames[k].astype(int)).sum() for k in range(len(frames) - 1)]
    assert min(diffs) > 0
    x0, y0, x1, y1 = info["robot_box"]
    robot = frames[:, y0:y1, x0:x1].astype(int)
    changed = [(np.abs(f - robot[0]).max(axis=-1) > 40).mean() for f in robot]
    assert max(changed) >= 0.01, max(changed)
    gif = out / "teleop.gif"
    assert gif.stat().st_size <= 5_000_000 and info["gif"]["frames"] >= 8


def test_the_film_drawn_on_a_cluster_is_the_film_drawn_here(short_run, tmp_path):
    """The capstone's figure, film and replay as a task on a cluster (as in the main job) are the
    files drawn in this process: the same records, PNG and GIF, the same MP4 frames, a replay of
    the same size."""
    import shutil

    rc, m, out = short_run
    cfg = load_config(out.parent / "teleop.toml")
    for name in ("payload.npz", "payload.json"):
        shutil.copy(out / name, tmp_path / name)
    with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as viewer:
        model = viewer.model
    got = TP.outputs(TP.OutputsTask(cfg, TP.load_operator(cfg), str(tmp_path), model), workers=1)
    assert json.loads(json.dumps(got).replace(str(tmp_path), str(out))) == {k: m[k] for k in ("animation", "replay")}
    for name in ("teleop.png", "teleop.gif"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name
    # the replay's scene objects carry random identifiers (meshcat's uuid4): the same page but for them
    assert (tmp_path / "teleop_replay.html").stat().st_size == (out / "teleop_replay.html").stat().st_size
    assert np.array_equal(iio.imread(tmp_path / "teleop.mp4", index=None), iio.imread(out / "teleop.mp4", index=None))


def test_the_replay_is_one_self_contained_page(short_run):
    rc, m, out = short_run
    html = (out / "teleop_replay.html").read_text()
    assert m["replay"]["bytes"] == len(html.encode()) and m["replay"]["frames"] == m["animation"]["frames"]
    assert "new MeshCat.Viewer(" in html
    assert html.count("viewer.handle_command_bytearray(new Uint8Array(b))") == m["replay"]["commands"]
    assert "<script src" not in html and "<link" not in html        # nothing fetched from elsewhere


# ----------------------------------------------------------------------------- what the capstone checks
def test_the_contact_studys_conditions(cfg):
    op = TP.load_operator(cfg)
    conds = TP.contact_conditions(cfg, op)
    assert list(conds) == TP.contact_names(cfg) == ["moving_k1x1", "moving_k1x0.0625", "still"]
    c, ref = conds["moving_k1x0.0625"]
    assert c["controller"]["gains"]["k1"] == 12.0 * 0.0625 and ref is op.ref and cfg["controller"]["gains"]["k1"] == 12.0
    c, held = conds["still"]
    assert c is cfg and np.ptp(held.q, axis=0).max() == 0.0 and not held.qd.any() and not held.qdd.any()
    np.testing.assert_array_equal(held.q[0], op.ref(cfg["force"]["t_start"])[0])    # where the contact starts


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
        TP.load_operator(bad)


def test_which_joints_the_push_moves_comes_from_the_jacobian(short_run):
    rc, m, out = short_run
    push = m["push"]
    assert push["link"] == "right_upper_forearm" and push["link_moved_by"] == ["s0", "s1", "e0", "e1", "w0"]
    assert push["structurally_zero"] == ["w1", "w2"] and push["JtF_max_abs_nm"]["w1"] == 0.0
    assert set(push["pushed"]) <= set(push["link_moved_by"]) and {"w1", "w2"} <= set(push["not_pushed"])
    assert push["pybullet_jacobian_agreement_max_abs_nm"] < 1e-9


def test_every_acceptance_line_can_fail(short_run, cfg):
    rc, m, out = short_run
    base, push = m["runs"]["payload"], m["push"]
    i = ARM_JOINTS.index
    p0, rest = push["pushed"][0], push["not_pushed"][-1]
    breaks = {
        "joint_stop_contacts_0": lambda x: x["joint_stop_contacts"].__setitem__("steps", 2),
        "clip_steps_0": lambda x: x.__setitem__("clip_steps", 1),
        "funnel_violations_0": lambda x: x.__setitem__("funnel_violations", [0, 0, 0, 0, 0, 1, 0]),
        "pushed_joints_bent_ge_0.01rad": lambda x: x["modification_push_max_rad"].__setitem__(i(p0), 0.005),
        "pushed_joints_estimate_steady_le_5pct": lambda x: x["steady_error_pct"].__setitem__(i(p0), 6.0),
        "unpushed_joints_bent_le_0.001rad": lambda x: x["modification_max_rad"].__setitem__(i(rest), 0.002),
        "every_joint_back_within_0.001rad": lambda x: x["return_max_rad"].__setitem__(i("s0"), 0.002),
        "weights_growth_last_quarter_lt_0.1": lambda x: x["weights"].__setitem__("growth_last_quarter", 0.2),
        "weights_below_sigma_modification_bound": lambda x: x["weights"].__setitem__("max_over_bound", 1.5),
    }
    assert set(breaks) == set(TP.run_lines(base, cfg, push, False))
    assert set(TP.run_lines({k: v for k, v in base.items() if k != "weights"}, cfg, push, False)) == set(breaks) - {
        "weights_growth_last_quarter_lt_0.1", "weights_below_sigma_modification_bound"}   # metrics without the bases
    for name, brk in breaks.items():
        x = copy.deepcopy(base)
        for j in range(7):                        # a run that meets every line, then one thing broken
            x["modification_max_rad"][j] = x["return_max_rad"][j] = 0.0
            x["modification_push_max_rad"][j] = 0.05
            x["steady_error_pct"][j] = 1.0
        x["funnel_violations"], x["clip_steps"] = [0] * 7, 0
        x["joint_stop_contacts"]["steps"] = 0
        x["weights"].update(growth_last_quarter=0.0, max_over_bound=0.5)
        assert all(v["ok"] for v in TP.run_lines(x, cfg, push, False).values())
        brk(x)
        assert not TP.run_lines(x, cfg, push, False)[name]["ok"], name
    # a steady error that is not defined (a joint below min_torque) fails, it does not pass
    x = copy.deepcopy(base)
    x["steady_error_pct"][i(p0)] = None
    assert not TP.run_lines(x, cfg, push, False)["pushed_joints_estimate_steady_le_5pct"]["ok"]


def test_the_weights_stay_bounded_and_the_features_active(short_run):
    rc, m, out = short_run
    for name in ("nominal", "payload"):
        w, f = m["runs"][name]["weights"], m["runs"][name]["features"]
        assert 0 < w["norm_max"] and w["max_over_bound"] < 1.0, (name, w)
        assert (f["l_M"], f["l_C"]) == (12, 24) and f["activation_min_M"] > 0.3, (name, f)


def _tiny_tasks(cfg, out):
    """Two 0.4 s runs of the capstone (one with the observer and a push, one noisy without either)."""
    c = copy.deepcopy(cfg)
    c["force"].update(t_start=0.2, t_end=0.3)
    c["remedies"]["tare"] = [0.05, 0.15]
    c["metrics"].update(steady_window=[0.22, 0.3], return_delay=0.05, rise_window=0.05)
    op = TP.load_operator(c)
    bases = TP.make_bases(c, op.ref)
    with Baxter(arm="right", active=ARM_JOINTS) as b:
        model = b.model
    return [TP.Task("pushed", c, TP.Run(plant="nominal", model="urdf"), op.ref, bases, 0.4, str(out), "Ges01_wavehand",
                    model=model),
            TP.Task("noisy", c, TP.Run(push=False, noise=True), op.ref, bases, 0.4, str(out), "Ges01_wavehand",
                    metrics=False)]


def test_runs_on_a_cluster_equal_the_serial_runs_bit_for_bit(cfg, tmp_path):
    serial = TP.simulate_runs(_tiny_tasks(cfg, tmp_path / "serial"))
    spread = TP.simulate_runs(_tiny_tasks(cfg, tmp_path / "cluster"), workers=1)
    assert json.dumps(serial, sort_keys=True) == json.dumps(spread, sort_keys=True) and serial[1] is None
    for name in ("pushed", "noisy"):
        a, b = (SimResult.load(tmp_path / where / name) for where in ("serial", "cluster"))
        assert a.meta == b.meta and sorted(a.signals) == sorted(b.signals) and np.array_equal(a.t, b.t)
        for key in a.signals:
            assert np.array_equal(a[key], b[key]), key          # bit for bit (NaN nowhere: a saved run is finite)
