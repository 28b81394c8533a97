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
from admit_course.robot.baxter import Baxter
from admit_course.robot.urdf import ARM_JOINTS

#: a 1.6 s run: the tare, a push and the return inside it; every study shortened
SHORT = {"duration": "1.6", "t_start": "0.6", "t_end": "1.0", "tare": "[0.1, 0.5]", "steady_window": "[0.75, 1.0]",
         "return_delay": "0.4", "rise_window": "0.3", "mismatch": "[0.1]",
         "width": "320", "height": "180", "gif_width": "160"}
SECTION_KEYS = {("excitation", "duration"): "1.2", ("sensitivity", "duration"): "1.05", ("ablation", "duration"): "1.6",
                ("ablation", "rho_inf"): "[0.03]"}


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
    assert len(a["sustained_contact"]["ratio_without_over_with"]) == 7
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


def test_the_replay_is_one_self_contained_page(short_run):
    rc, m, out = short_run
    html = (out / "teleop_replay.html").read_text()
    assert m["replay"]["bytes"] == len(html.encode()) and m["replay"]["frames"] == m["animation"]["frames"]
    assert "new MeshCat.Viewer(" in html
    assert html.count("viewer.handle_command_bytearray(new Uint8Array(b))") == m["replay"]["commands"]
    assert "<script src" not in html and "<link" not in html        # nothing fetched from elsewhere
