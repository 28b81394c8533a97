"""Tests of admit_course.experiments.schema and load_config: every configuration checked before a run."""
import copy
import re
import tomllib

import pytest

from admit_course import experiments
from admit_course.cli import main
from admit_course.experiments import ConfigError, load_config
from admit_course.experiments.schema import SCHEMAS, defaults, describe, guess_experiment, validate

NAMES = ("tracking", "admittance", "teleop")


def _raw(name):
    with open(experiments.config_path(name), "rb") as fh:
        return tomllib.load(fh)


def _write(tmp_path, name, text, file="cfg.toml"):
    p = tmp_path / file
    p.write_text(text)
    return p


def _src(name):
    return experiments.config_path(name).read_text()


def test_the_paper_experiments_have_a_schema():
    assert set(NAMES) <= set(experiments.available()) and set(NAMES) <= set(SCHEMAS)
    for name in experiments.available():
        if name not in SCHEMAS:   # a new experiment without a schema yet: loaded, unchecked, with a warning
            from admit_course.experiments.schema import schema_of

            assert schema_of(name) is getattr(experiments.get(name), "SCHEMA", None)


@pytest.mark.parametrize("name", NAMES)
def test_shipped_configurations_validate_unchanged(name):
    """The shipped file loads as written; only absent optional keys are added, with their defaults."""
    raw, cfg = _raw(name), load_config(name)

    def same(a, b):
        for k, v in a.items():
            if isinstance(v, dict):
                same(v, b[k])
            else:
                assert b[k] == v, k
    same(raw, cfg)
    assert cfg["backend"] == "numba"
    assert describe(name).count("\n") > 20 and isinstance(defaults(name), dict)


def test_a_typo_in_an_optional_key_is_an_error_naming_the_closest(tmp_path):
    """Before: 'naer' was ignored and the funnel silently used near = 'initial'."""
    p = _write(tmp_path, "tracking", _src("tracking").replace('near = "opposite"', 'naer = "opposite"'), "tracking.toml")
    with pytest.raises(ConfigError, match=r"tracking.toml: unknown key 'funnel.naer' \(did you mean 'funnel.near'\?\)"):
        load_config(p)


def test_a_typo_in_a_required_key_is_found_before_any_run(tmp_path, capsys, monkeypatch):
    """Before: a KeyError traceback, for t_steady after every simulation had run."""
    mod = experiments.get("tracking")
    monkeypatch.setattr(mod, "run", lambda *a, **k: pytest.fail("the experiment ran"))
    p = _write(tmp_path, "tracking", _src("tracking").replace("t_steady = 10.0", "t_stedy = 10.0"))
    assert main(["experiment", "tracking", "--config", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(p) in err
    assert "unknown key 't_stedy' (did you mean 't_steady'?)" in err and "missing key 't_steady'" in err


@pytest.mark.parametrize("name, old, new, match", [
    ("tracking", "rho0 = 0.2 ", 'rho0 = "0.2" ', r"funnel.rho0 must be a number, got '0.2'"),
    ("tracking", "period = [8.0, 8.0]", "period = [1e-9, 8.0]", r"reference.period values must be > 0.002"),
    ("admittance", "period = [10.0, 8.0]", "period = [0.001, 8.0]", r"reference.period values must be > 0.002"),
    ("tracking", "nodes_q = 5 ", "nodes_q = 5.0 ", r"network.nodes_q must be an integer, got 5.0"),
    ("tracking", "k2 = [15.0, 1.0]", "k2 = [15.0, 0.4]", r"gains.k2 values must be > 0.5"),
    ("tracking", "rho_inf = 0.03 ", "rho_inf = 0.3 ", r"funnel.rho_inf = 0.3 must be < funnel.rho0 = 0.2"),
    ("tracking", 'active = ["e1", "w0"]', 'active = ["w0", "e1"]', r"active must list the joints base to tip"),
    ("tracking", "q0 = [0.0, 0.1] ", "q0 = [0.0, 0.1, 0.2] ", r"q0 must have 2 values \(one per active joint\), not 3"),
    ("tracking", 'near = "opposite"', 'near = "oposite"', r"must be one of 'initial', 'opposite' \(did you mean 'opposite'\?\)"),
    ("tracking", "start = [0.1, 0.2]", "start = [1.2, 0.2]",
     r"q0\[0\] - q_d\(0\)\[0\] = -1.2 rad lies outside the funnel: with funnel.near = 'opposite' \|e\(0\)\| must be < 1 rad"),
    ("tracking", "stop_at_end = true", "stop_at_end = 1", r"reference.stop_at_end must be true or false"),
    ("admittance", "t_end = 16.0 ", "t_end = 19.0 ", r"force.t_end \+ metrics.return_delay = 21 s must be before the end"),
    ("admittance", "t_start = 6.0 ", "t_start = 17.0 ", r"force.t_end = 16 s must be after force.t_start = 17 s"),
    ("admittance", "tare = [0.5, 5.5]", "tare = [0.5, 6.5]", r"remedies.tare \[0.5, 6.5\] must be a window .* before the push"),
    ("admittance", 'link = "right_gripper"', 'link = "left_gripper"', r"force.link = 'left_gripper' is on the left arm, but arm = 'right'"),
    ("admittance", 'link = "right_gripper"', 'link = "head"',
     r"force.link = 'head' is moved by no joint of the right arm \(moved only by \['head_pan'\]\): a push there changes "
     r"nothing the simulated joints feel; use a link the active joints move, e.g. 'right_gripper'"),
    ("admittance", 'link = "right_gripper"', 'link = "right_upper_shoulder"',
     r"force.link = 'right_upper_shoulder' is moved by none of the active joints \['e1', 'w0'\] \(only by \['s0'\], frozen\)"),
    ("admittance", 'payload_link = "right_gripper"', 'payload_link = "torso"',
     r"uncertainty.payload_link = 'torso' is moved by no joint of the right arm \(fixed to the base\): a payload there"),
    ("teleop", 'link = "right_upper_forearm"', 'link = "left_upper_forearm"',
     r"force.link = 'left_upper_forearm' is on the left arm, but arm = 'right'"),
    ("tracking", '\nlink = "right_gripper"', '\nlink = "left_gripper"', r"stress.link = 'left_gripper' is on the left arm, but arm = 'right'"),
    ("tracking", '\nlink = "right_gripper"', '\nlink = "head"', r"stress.link = 'head' is moved by no joint of the right arm"),
    ("tracking", '\nlink = "right_gripper"', '\nlink = "right_griper"', r"stress.link: no link 'right_griper' in Baxter's URDF"),
    ("tracking", 'payload_link = "right_gripper"', 'payload_link = "right_upper_shoulder"',
     r"uncertainty.payload_link = 'right_upper_shoulder' is moved by none of the active joints"),
    ("admittance", 'link = "right_gripper"', 'link = "right_griper"', r"no link 'right_griper' in Baxter's URDF \(did you mean 'right_gripper'\?\)"),
    ("admittance", 'model = "mdk"', 'model = "static"', r"admittance.model must be one of 'mdk'"),
    ("admittance", "omega = 150.0 ", "omega = -150.0 ", r"observer.omega must be > 0, got -150.0"),
    ("admittance", 'cutoff = 2.0 ', 'cutoff = "two" ', r"control_estimate.cutoff must be a number \(or 'inf'\)"),
    ("teleop", 'name = "Ges01_wavehand"', 'name = "nope"',
     r"recording.name = 'nope' has no \[mapping.nope\] section; recordings with a mapping: Ges01_wavehand, Ges06_chickenwing"),
    ("teleop", "rate = 1000.0 ", "rate = 0.0 ", r"recording.rate must be > 0, got 0.0"),
    ("teleop", "fps = 15.0", "fps = 0.0", r"animation.fps must be > 0"),
    ("teleop", "K_d = [50.0, 50.0, 50.0, 50.0, 5.0, 5.0, 5.0]", "K_d = [50.0]",
     r"admittance.K_d must have 7 values \(one per active joint\), not 1"),
])
def test_types_ranges_and_consistency(tmp_path, name, old, new, match):
    text = _src(name)
    assert old in text, old
    p = _write(tmp_path, name, text.replace(old, new, 1), f"{name}.toml")
    with pytest.raises(ConfigError, match=rf"^{tmp_path}/{name}.toml: .*{match}"):
        load_config(p)


def test_the_stress_push_defaults_to_the_configured_arms_gripper():
    """Without ``stress.link`` the push is at the gripper of the configured arm (a left-arm run is
    not pushed on the right arm's gripper)."""
    for arm in ("right", "left"):
        raw = _raw("tracking")
        raw["arm"] = arm
        raw["uncertainty"]["payload_link"] = f"{arm}_gripper"
        del raw["stress"]["link"]
        assert validate(raw, "tracking")["stress"]["link"] == f"{arm}_gripper"
    raw = _raw("tracking")
    raw["stress"]["link"] = "right_lower_forearm"
    assert validate(raw, "tracking")["stress"]["link"] == "right_lower_forearm"


def test_tracking_recording_missing_or_rate_zero_is_refused_not_a_sinusoid(tmp_path):
    """Before: make_reference silently fell back to the sinusoid (tracking.py's fallback)."""
    for old, new, match in (("fig9_elbow.csv", "nope.csv", r"reference.recording: no such recording"),
                            ("rate = 1000.0 ", "rate = 0 ", r"reference.rate must be > 0, got 0"),
                            ("rate = 1000.0 ", "rate = -5.0 ", r"reference.rate must be > 0")):
        p = _write(tmp_path, "tracking", _src("tracking").replace(old, new), "tracking.toml")
        with pytest.raises(ConfigError, match=match):
            load_config(p)
    p = _write(tmp_path, "tracking", _src("tracking").replace('kind = "teleop"', 'kind = "sinusoid"')
               .replace("fig9_elbow.csv", "nope.csv"), "tracking.toml")
    assert load_config(p)["reference"]["kind"] == "sinusoid"   # the recording is not read then


def test_dt_is_rejected_wherever_it_is(tmp_path):
    text = _src("tracking")
    p = _write(tmp_path, "tracking", "dt = 0.002\n" + text, "tracking.toml")
    with pytest.raises(ConfigError, match=r"'dt': dt is not a configuration key: the plant steps at a fixed dt = 1 ms"):
        load_config(p)
    p = _write(tmp_path, "tracking", text.replace("[funnel]", "[funnel]\ndt = 0.001"), "tracking.toml")
    with pytest.raises(ConfigError, match=r"'funnel.dt': dt is not a configuration key"):
        load_config(p)


def test_toml_syntax_errors_name_the_file(tmp_path):
    p = _write(tmp_path, "tracking", _src("tracking").replace("duration = 20.0", "duration = 20.0 s"), "tracking.toml")
    with pytest.raises(ConfigError, match=rf"^{p}: TOML syntax error: .*\(at line \d+, column \d+\)"):
        load_config(p)
    q = tmp_path / "bin.toml"
    q.write_bytes(b"\xff\xfe")
    with pytest.raises(ConfigError, match=rf"^{q}: not UTF-8 text"):
        load_config(q)


def test_not_a_toml_file_is_said_so(tmp_path, capsys):
    """Before: --config x.cfg said 'unknown experiment'."""
    p = tmp_path / "x.cfg"
    p.write_text(_src("tracking"))
    assert main(["experiment", "tracking", "--config", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "x.cfg: a configuration must be a TOML file named *.toml (got .cfg)" in err and "unknown" not in err
    with pytest.raises(ConfigError, match="no suffix"):
        load_config(tmp_path / "config")


def test_all_problems_in_one_line(tmp_path):
    text = _src("teleop").replace("fps = 15.0", "fps = 0.0").replace("seed = 1", "seed = -1").replace("[noise]", "[noize]")
    p = _write(tmp_path, "teleop", text, "teleop.toml")
    with pytest.raises(ConfigError) as info:
        load_config(p)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{p}: 3 problems: ")
    assert "animation.fps must be > 0" in msg and "unknown key 'noize' (did you mean 'noise'?)" in msg
    assert "missing section [noise]" in msg


def test_the_experiment_of_a_file_and_the_schema_of_the_command(tmp_path):
    raw = _raw("admittance")
    assert [guess_experiment(_raw(n)) for n in NAMES] == list(NAMES)
    p = _write(tmp_path, "admittance", _src("admittance"), "mine.toml")
    assert load_config(p) == load_config("admittance")         # guessed from its sections
    with pytest.raises(ConfigError, match="unknown key 'observer'"):
        load_config(p, experiment="tracking")                  # checked against the named experiment
    bad = copy.deepcopy(raw)
    bad["reference"]["offset"] = "0.3"
    with pytest.raises(ConfigError, match=r"^<config>: reference.offset must be a list of numbers"):
        validate(bad, "admittance")


def test_the_validated_dict_runs_what_it_says():
    cfg = load_config("admittance")
    assert cfg["observer"]["discretization"] == "euler" and cfg["force"]["point"] == [0.0, 0.0, 0.0]
    raw = _raw("admittance")
    del raw["observer"]["R"], raw["force"]["point"]
    cfg = validate(raw, "admittance")
    assert cfg["observer"]["R"] == 1.0 and cfg["force"]["point"] == [0.0, 0.0, 0.0]   # the code's defaults, explicit
    raw["duration"] = 20                                          # a TOML integer where a float belongs: accepted
    assert validate(raw, "admittance")["duration"] == 20.0 and isinstance(validate(raw, "admittance")["duration"], float)


def test_an_experiment_without_a_schema_is_loaded_unchecked_with_a_warning(capsys):
    raw = {"runs": 3, "anything": {"goes": 1}}
    assert validate(raw, "not_yet_described", "x.toml") is raw
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "x.toml: experiment 'not_yet_described' has no configuration schema" in err


# ----------------------------------------------------------------------------- checked before anything is touched
@pytest.mark.parametrize("name, old, new, match", [
    ("admittance", "duration = 20.0 ", "duration = 1e5 ", r"duration must be <= 3600, got 100000.0"),
    ("admittance", "duration = 20.0 ", "duration = 1e300 ", r"duration must be <= 3600, got 1e\+300"),
    ("tracking", "duration = 20.0 ", "duration = 1e5 ", r"duration must be <= 3600"),
    ("teleop", "duration = 5.1 ", "duration = 500.0 ", r"duration = 500 s is longer than the recording "
                                                       r"Ges01_wavehand.csv \(5.166 s at recording.rate = 1000 Hz\)"),
    ("robustness", 'base = "tracking"', 'base = "admittance"',
     r"base = 'admittance': a robustness configuration can be based on 'tracking'"),
    ("ablation", 'base = "tracking"', 'base = "teleop"',
     r"base = 'teleop': an ablation configuration can be based on 'tracking'"),
    ("tracking", "qd_max = 1.0 ", "qd_max = 1e-14 ", r"network: s_C's nodes on the qd axis of joint 0 are 1e-14 apart "
                                                     r"for its width 0.325 \(spacing/width < 1e-08\)"),
    ("admittance", "q_high = [1.3, 0.55]", "q_high = [1.3, -0.25]",
     r"controller.network: q_high must be > q_low on every joint for 5 nodes per axis"),
    ("ablation", 'base = "tracking"', 'base = "data/experiments/admittance.toml"',
     r"base = 'data/experiments/admittance.toml' is not a valid configuration of 'tracking'"),
])
def test_values_the_runs_would_fail_on_are_refused_first(tmp_path, name, old, new, match, monkeypatch):
    """Before: duration = 1e5 was accepted (an 8 h ETA, a 27 GB log), 1e300 gave 'Maximum allowed
    size exceeded' naming no key, a teleop duration longer than its recording failed after the
    previous metrics.json was removed, base = 'admittance' / 'teleop' ended in KeyError: 'funnel' /
    'stress'."""
    from admit_course.experiments import REPO_ROOT

    monkeypatch.chdir(REPO_ROOT)
    text = _src(name)
    assert old in text, old
    p = _write(tmp_path, name, text.replace(old, new, 1), f"{name}.toml")
    with pytest.raises(ConfigError, match=rf"^{tmp_path}/{name}.toml: .*{match}"):
        load_config(p)


@pytest.mark.parametrize("name, old, new, match", [
    ("admittance", "force = [0.0, 0.0, -10.0]", "force = [0.0, 0.0, -1e308]",
     r"force.force values must be 0 or of magnitude 1e-15 to 1e\+12 \(the loop's products of such a value would "
     r"overflow or underflow float64\), got \[0.0, 0.0, -1e\+308\]"),
    ("admittance", "K_d = [10.0, 10.0]", "K_d = [1e308, 10.0]", r"admittance.K_d values must be .*of magnitude 1e-15 to 1e\+12"),
    ("admittance", "M_d = [0.4, 0.4]", "M_d = [1e-308, 0.4]", r"admittance.M_d values must be of magnitude 1e-15 to 1e\+12"),
    ("admittance", "max_speed = [1.5, 4.0]", "max_speed = [1e300, 4.0]", r"guard.max_speed values must be of magnitude"),
    ("admittance", "payload_mass = 1.0 ", "payload_mass = 1e200 ", r"uncertainty.payload_mass must be of magnitude"),
    ("admittance", "coulomb = [0.3, 0.1]", "coulomb = [1e308, 0.1]", r"uncertainty.coulomb values must be .*of magnitude"),
    ("tracking", "k1 = [12.0, 1.0]", "k1 = [1e308, 1.0]", r"k1 values must be of magnitude"),
])
def test_a_number_beyond_float64s_reach_is_refused_naming_the_key(tmp_path, name, old, new, match, monkeypatch):
    """Before: a push of 1e308 N, K_d = 1e308 or M_d = 1e-308 were accepted, and the run ended in an
    overflow or a message blaming something else (M_d = 1e-100: "unstable admittance ... D_d must be > 0")."""
    from admit_course.experiments import REPO_ROOT

    monkeypatch.chdir(REPO_ROOT)
    text = _src(name)
    assert old in text, old
    p = _write(tmp_path, name, text.replace(old, new, 1), f"{name}.toml")
    with pytest.raises(ConfigError, match=rf"^{tmp_path}/{name}.toml: .*{match}"):
        load_config(p)


def test_a_node_grid_beyond_the_memory_budget_is_refused(tmp_path):
    """Before: 4 active joints with nodes_q = nodes_qd = 20 (each within the schema) ended in a
    191 GiB allocation error."""
    raw = _raw("tracking")
    raw["active"] = ["e0", "e1", "w0", "w1"]
    for k in ("q0", "qd0"):
        raw[k] = [0.0, 0.8, 0.1, 0.0]
    raw["reference"].update(offset=[0.0, 0.8, 0.1, 0.0], amplitude=[0.1] * 4, period=[8.0] * 4, phase=[0.0] * 4,
                            start=[0.0, 0.8, 0.1, 0.0])
    for k in ("k1", "k2"):
        raw["gains"][k] = 5.0
    for k in ("kp", "ki", "kd"):
        raw["pid"][k] = 10.0
    nw = raw["network"]
    nw.update(q_low=[-1.0] * 4, q_high=[1.0] * 4, qd_max=1.0, theta_M=1.0, theta_C=1.0, theta_G=1.0,
              nodes_q=20, nodes_qd=20)
    with pytest.raises(ConfigError, match=r"network.nodes_q = 20, network.nodes_qd = 20 with 4 active joints give "
                                          r"the C network 20\^4 x 20\^4 = 2.56e\+10 centres"):
        validate(raw, "tracking", "t.toml")
    nw.update(nodes_q=3, nodes_qd=3)   # 3^8 = 6561 centres: within the budget
    try:
        validate(raw, "tracking", "t.toml")
    except ConfigError as exc:
        assert "network.nodes_q" not in str(exc)


def test_a_run_beyond_the_machines_memory_is_refused_naming_the_key(tmp_path, capsys, monkeypatch):
    """The memory the runs would log is estimated against the machine before anything is touched."""
    from admit_course import checks

    mod = experiments.get("admittance")
    monkeypatch.setattr(mod, "run", lambda *a, **k: pytest.fail("the experiment ran"))
    monkeypatch.setattr(checks, "available_memory", lambda: 2 << 30)   # a 2 GiB machine
    out = tmp_path / "o"
    out.mkdir()
    (out / "metrics.json").write_text("previous")
    p = _write(tmp_path, "admittance", _src("admittance").replace("duration = 20.0 ", "duration = 3600.0 ", 1),
               "admittance.toml")
    assert main(["experiment", "admittance", "--config", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"{p}: duration = 3600 s" in err and "GiB" in err and "shorten" in err and "2 GiB available" in err
    assert (out / "metrics.json").read_text() == "previous"
    assert checks.run_budget(20.0, "duration", runs=8)["steps"] == 160_000   # the shipped run fits


def test_the_memory_estimate_is_the_measured_log_of_each_experiment(monkeypatch):
    """The log's bytes a step, per active joint, as measured from each experiment's saved runs: a
    7-joint teleop run of 5.1 s logs 182 x 7 B a step, not the 2 kB a step of a rough guess, and a
    machine whose half-memory is just below the estimate refuses it while one just above runs."""
    from admit_course import checks
    from admit_course.commands.experiment import RUNS_MADE

    names = set(experiments.available())
    assert names <= set(checks.LOG_BYTES_PER_JOINT_STEP), names - set(checks.LOG_BYTES_PER_JOINT_STEP)
    assert names - {"robustness"} <= set(RUNS_MADE), names - set(RUNS_MADE)
    est = checks.run_budget(5.1, "duration", runs=30, joints=7, experiment="teleop")
    assert est["bytes"] == pytest.approx(30 * 5100 * 182 * 7)
    monkeypatch.setattr(checks, "available_memory", lambda: int(2 * est["bytes"] * 0.99))
    with pytest.raises(checks.ArgumentError, match=r"duration = 5.1 s: 30 run\(s\) of 5.1e\+03 steps of 1 ms would log "
                                                   r"about 0.\d+ GiB \(1274 B a step\)"):
        checks.run_budget(5.1, "duration", runs=30, joints=7, experiment="teleop")
    monkeypatch.setattr(checks, "available_memory", lambda: int(2 * est["bytes"] * 1.01))
    checks.run_budget(5.1, "duration", runs=30, joints=7, experiment="teleop")


def test_the_table_holds_a_real_runs_log():
    """A short closed-loop run's SimResult (computed torque on e1, w0: the demo's) holds no more
    bytes a step per joint than the table's demo entry, and not less than 80 % of it."""
    from admit_course import checks
    from admit_course.commands.demo import DEMO_REFERENCE
    from admit_course.control.classic import ComputedTorque
    from admit_course.loop.simulate import simulate
    from admit_course.robot.baxter import Baxter

    with Baxter() as plant:
        res = simulate(plant, ComputedTorque(plant.fast_model), DEMO_REFERENCE, 0.05, progress=False)
    per_joint = (res.t.nbytes + sum(v.nbytes for v in res.signals.values())) / res.t.size / len(res.meta["active"])
    assert 0.8 * checks.LOG_BYTES_PER_JOINT_STEP["demo"] <= per_joint <= checks.LOG_BYTES_PER_JOINT_STEP["demo"], per_joint


@pytest.mark.parametrize("argv, match", [
    (["experiment", "robustness", "--runs", "100000"],
     r"duration = 4 s: 100000 run\(s\) of 4e\+03 steps over 2 processes would take about 222 h at 4 ms a step, "
     r"more than the 24 h a command may run: shorten .*duration or lower runs \(--runs\)"),
    (["experiment", "tracking", "--config", "{long}"],
     r"tracking.toml: duration = 3600 s: 9 run\(s\) of 3.6e\+06 steps would take about 36.1 h at 4.02 ms a step, .* shorten "
     r"\S+tracking.toml: duration$"),
    (["experiment", "tracking", "--config", "{grid}"],      # 12 h with the shipped 250 centres, 41 h with 160,400
     r"grid.toml: duration = 1200 s: 9 run\(s\) of 1.2e\+06 steps would take about 40.9 h at 13.6 ms a step"),
])
def test_a_run_beyond_the_time_bound_is_refused_naming_the_key(tmp_path, capsys, monkeypatch, argv, match):
    """Before: --runs 100000 (allowed) or a 3600 s tracking configuration started, for days."""
    from admit_course import checks

    monkeypatch.setattr(checks, "available_memory", lambda: 1 << 50)   # memory is not what stops these
    def ran(config, out, progress=True, runs=None, scheduler=None):
        pytest.fail("the experiment ran")

    monkeypatch.setattr(experiments.get("robustness"), "run", ran)
    monkeypatch.setattr(experiments.get("tracking"), "run", lambda *a, **k: pytest.fail("the experiment ran"))
    long = _write(tmp_path, "tracking", _src("tracking").replace("duration = 20.0 ", "duration = 3600.0 ", 1),
                  "tracking.toml")
    out = tmp_path / "o"
    out.mkdir()
    (out / "metrics.json").write_text("previous")
    grid = _write(tmp_path, "tracking", _src("tracking").replace("duration = 20.0 ", "duration = 1200.0 ", 1)
                  .replace("nodes_q = 5 ", "nodes_q = 20 ", 1).replace("nodes_qd = 3 ", "nodes_qd = 20 ", 1), "grid.toml")
    argv = [a.format(long=long, grid=grid) for a in argv] + ["--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err
    assert (out / "metrics.json").read_text() == "previous"
    # a cluster's size is not known here: with --scheduler only the memory is checked
    est = checks.run_budget(4.0, "duration", runs=2, total_runs=100_000, parallel=2, max_wall_s=float("inf"))
    assert est["wall_s"] == pytest.approx(100_000 * 4000 * 4e-3 / 2)
