"""Tests of admit_course.teleop.pipeline: the front end end to end, on shipped and real recordings."""
import json
from pathlib import Path

import numpy as np
import pytest

from admit_course.teleop.reference import SampledReference
from admit_course.teleop.pipeline import teleop_reference, teleop_trajectory
from admit_course.robot.urdf import ARM_JOINTS, joint_limits

REPO = Path(__file__).resolve().parents[1]
KINECT = Path(__file__).resolve().parents[2] / "shared" / "kinect"
FIG9 = REPO / "data" / "recordings" / "fig9_elbow.csv"


def test_teleop_reference_contract():
    ref, report = teleop_reference(FIG9)
    assert isinstance(ref, SampledReference) and report["active"] == ["e1", "w0"]
    q, qd, qdd = ref(1.0)
    assert q.shape == qd.shape == qdd.shape == (2,)
    assert ref.t[0] == 0 and np.allclose(np.diff(ref.t), 1e-3)
    assert 19.5 < report["duration"] < 20.1
    json.dumps(report)  # JSON-serialisable
    # e1 follows the elbow flexion 0.4 -> 1.5 rad of the recording (truth), filtered
    truth = np.loadtxt(FIG9.with_name("fig9_elbow_truth.csv"), delimiter=",", skiprows=1)
    e1_true = np.pi - truth[:, 4]
    e1 = np.interp(truth[:, 0], ref.t, ref.q[:, 0])
    assert np.sqrt(np.mean((e1 - e1_true) ** 2)) < 0.02
    assert ref.q[:, 0].max() == pytest.approx(1.5, abs=0.05) and ref.q[:, 0].min() == pytest.approx(0.4, abs=0.05)


def test_teleop_other_arm_and_joints():
    ref, rep = teleop_reference(FIG9, arm="left", active=("s0", "e1"), rate=250.0)
    assert ref.q.shape[1] == 2 and np.allclose(np.diff(ref.t), 4e-3)
    assert rep["human_arm"] == "left"  # the left arm is tracked; the recording moves the right one
    ref_m, rep_m = teleop_reference(FIG9, arm="left", active=("e1",), human_arm="right")
    ref_r, _ = teleop_reference(FIG9, arm="right", active=("e1",))
    np.testing.assert_allclose(ref_m.q, ref_r.q, atol=1e-12)  # mirror: same elbow
    with pytest.raises(ValueError, match="unknown Baxter joint 'elbow'"):
        teleop_reference(FIG9, active=("elbow",))
    with pytest.raises(ValueError, match="inferred must be"):
        teleop_reference(FIG9, inferred="maybe")


def test_inferred_joints_as_gaps():
    """inferred="missing" bridges the angles that use an inferred joint (the hand joints of the
    shipped recording) instead of measuring them."""
    use = teleop_trajectory(FIG9, rate=100.0).report
    gap = teleop_trajectory(FIG9, rate=100.0, inferred="missing").report
    assert gap["inferred"]["wrist_pitch"] > 0 and gap["inferred_policy"] == "missing"
    for name in ("elbow_roll", "wrist_yaw", "wrist_pitch"):  # they use the wrist, thumb, hand tip
        assert gap["conditioning"]["filled"][name] == use["conditioning"]["filled"][name] + gap["inferred"][name]
    assert gap["conditioning"]["filled"]["shoulder_pitch"] == use["conditioning"]["filled"]["shoulder_pitch"]


def _check_targets(traj, arm):
    lim = joint_limits(arm)
    for a in (traj.q, traj.qd, traj.qdd, traj.human, traj.human_d):
        assert np.all(np.isfinite(a))
    for k, j in enumerate(ARM_JOINTS):
        assert np.all(traj.q[:, k] >= lim[j][0]) and np.all(traj.q[:, k] <= lim[j][1]), j
    # q_d continuous: at 1 kHz no joint moves more than 0.02 rad per tick (20 rad/s)
    assert np.abs(np.diff(traj.q, axis=0)).max() < 0.02


@pytest.mark.parametrize("name", ["Ges01_wavehand.csv", "Ges06_chickenwing.csv"])
@pytest.mark.parametrize("arm", ["right", "left"])
def test_real_recordings_acceptance(name, arm):
    if not (KINECT / name).is_file():
        pytest.skip("../shared/kinect is absent")
    traj = teleop_trajectory(KINECT / name, arm=arm, rate=1000.0)
    _check_targets(traj, arm)
    rep = traj.report
    assert rep["frames"] > 150 and set(rep["clipped"]) == set(ARM_JOINTS)
    assert np.all(traj.qd[traj.clipped] == 0)  # clipped samples hold still


def test_shipped_recordings_acceptance():
    for name in ("fig8_static", "fig9_elbow"):
        traj = teleop_trajectory(REPO / "data" / "recordings" / f"{name}.csv")
        _check_targets(traj, "right")
        assert traj.report["clipped"] == {j: 0 for j in ARM_JOINTS}


def test_rest_fluctuation_and_oscillation():
    from admit_course.teleop.pipeline import oscillation, rest_fluctuation

    rng = np.random.default_rng(0)
    t = np.arange(600) / 30
    x = 1.0 + 0.55 * np.cos(2 * np.pi * t / 8 + 0.3)
    P, A = oscillation(t, x)
    assert P == pytest.approx(8.0, abs=1e-4) and A == pytest.approx(0.55, abs=1e-6)
    P, A = oscillation(t, x + rng.normal(0, 0.03, t.size))
    assert P == pytest.approx(8.0, abs=0.05) and A == pytest.approx(0.55, abs=0.01)
    with pytest.raises(ValueError, match="not oscillating"):
        oscillation(t, np.ones_like(t))
    q = rng.normal(0, 0.01, (500, 2))
    q[3, 1] = np.nan
    fl = rest_fluctuation(q)
    np.testing.assert_allclose(fl["std"], 0.01, rtol=0.1)
    assert np.all(fl["ptp"] > fl["std"])
    with pytest.raises(ValueError, match=r"shape \(T >= 2, n\)"):
        rest_fluctuation(np.zeros(3))
    # NaN entries are left out, not replaced by the mean (which shrank the std)
    x = np.array([[0.0], [np.nan], [2.0]])
    assert rest_fluctuation(x)["std"][0] == pytest.approx(1.0) and rest_fluctuation(x)["ptp"][0] == 2.0
    with pytest.raises(ValueError, match="column 1 has 0 finite sample"):
        rest_fluctuation(np.column_stack([np.zeros(4), np.full(4, np.nan)]))


def test_plots_return_figures():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from admit_course.teleop import plots as tp
    from admit_course.teleop.geometry import arm_angles
    from admit_course.teleop.skeleton import load_recording

    rec = load_recording(REPO / "data" / "recordings" / "fig8_static.csv")
    a = arm_angles(rec)
    traj = teleop_trajectory(rec, rate=100.0)
    figs = [
        tp.plot_skeleton(rec.positions[0]),
        tp.plot_angles(a.t, a.q, truth=a.q, filtered=traj.human, t_filtered=traj.t),
        tp.plot_elbow(a.t, a.q[:, 3], a.t, a.q[:, 3], traj.t, traj.human[:, 3]),
        tp.plot_filter(a.t, a.q[:, 3], traj.t, traj.human[:, 3], traj.human_d[:, 3], traj.human_d[:, 3]),
        tp.plot_tuning([1, 10], [[0.1, 0.2]], ["x"], [[1, 2]]),
        tp.plot_baxter_targets(traj.t, traj.q, joint_limits("right")),
    ]
    assert all(isinstance(f, Figure) for f in figs)


def test_whole_turn_shift_before_clipping():
    """A joint series a full turn away from its range is shifted back (same physical angle),
    not clipped; one already inside stays."""
    from admit_course.teleop.pipeline import _best_turns

    qb = np.tile([0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0], (5, 1))
    qb[:, 4] = 2 * np.pi + np.linspace(-0.3, 0.3, 5)  # w0, limits about +-3.06 rad
    qb[:, 0] = -2 * np.pi + 0.2  # s0, limits about +-1.70 rad
    out, turns = _best_turns(qb, "right", 0.02)
    assert dict(zip(ARM_JOINTS, turns)) == {"s0": 1, "s1": 0, "e0": 0, "e1": 0, "w0": -1, "w1": 0, "w2": 0}
    np.testing.assert_allclose(out[:, 4], np.linspace(-0.3, 0.3, 5), atol=1e-12)
    np.testing.assert_allclose(out[:, 0], 0.2, atol=1e-12)
    np.testing.assert_array_equal(out[:, 3], qb[:, 3])


def test_drop_keeps_the_recording_clock():
    """missing="drop" with the arm untracked for the first 0.5 s: the trajectory starts at the
    first kept frame, on the recording's clock (it was shifted back to 0, 0.5 s early)."""
    from dataclasses import replace

    from admit_course.teleop.operator import elbow_reciprocation, synthesize
    from admit_course.teleop.skeleton import JOINT_INDEX, NOT_TRACKED

    t, q = elbow_reciprocation(duration=6.0)
    rec = synthesize(t, q)
    pos, st = rec.positions.copy(), rec.states.copy()
    j = JOINT_INDEX["ElbowRight"]
    pos[:15, j], st[:15, j] = np.nan, NOT_TRACKED
    rec = replace(rec, positions=pos, states=st)
    truth = np.pi - q[30:, 3]  # e1 after 1 s
    from admit_course.teleop.conditioning import GapError

    with pytest.raises(GapError, match="no valid sample over the recording's first 0.500 s"):
        teleop_trajectory(rec, missing="interpolate", rate=100.0)    # an untracked start is not bridged
    for missing, ends in (("interpolate", "trim"), ("drop", "refuse")):
        tr = teleop_trajectory(rec, missing=missing, rate=100.0, ends=ends)
        assert tr.t[0] == pytest.approx(t[15])
        assert np.abs(np.interp(t[30:], tr.t, tr.q[:, 3]) - truth).max() < 0.01, missing


# ----------------------------------------------------------------------------- gaps and outliers
SHIPPED_KINECT = REPO / "data" / "kinect" / "Ges01_wavehand.csv"


def _shipped(shift_after=None, gap=0.0):
    """The shipped real recording (left arm moves), optionally with ``gap`` s more between frames
    ``shift_after - 1`` and ``shift_after`` (a pause of the recorder)."""
    from admit_course.teleop.skeleton import Recording, load_recording

    rec = load_recording(SHIPPED_KINECT)
    t = rec.t.copy()
    if shift_after is not None:
        t[shift_after:] += gap
    return Recording(t, rec.positions, rec.states, rec.meta)


@pytest.mark.parametrize("gap", [2.0, 10.0, 60.0])
def test_a_gap_is_refused_or_held_never_interpolated(gap):
    """Before: across a gap of seconds the resampled human angles swung to -46 rad (10 s), 1579 rad
    (60 s) and e1 jumped between its limits, with n_issues = 0."""
    from admit_course.teleop.conditioning import GapError

    base = teleop_trajectory(_shipped(), arm="left", rate=100.0)
    rec = _shipped(77, gap)
    with pytest.raises(GapError, match=rf"frame 77 \(t = {rec.t[77] - rec.t[0]:.3f} s\) comes {rec.t[77] - rec.t[76]:.3f} s "
                                       r"after frame 76"):
        teleop_trajectory(rec, arm="left", rate=100.0)
    tr = teleop_trajectory(rec, arm="left", rate=100.0, gaps="hold")
    rep = tr.report
    assert rep["continuous"] is False and rep["n_gaps_held"] == 1 and len(rep["gaps"]["held"]) == 1
    json.dumps(rep)
    # no swing: inside the no-gap range (each side filtered alone: the noisy elbow roll's ends move a little)
    lo, hi = base.human.min(axis=0) - 0.2, base.human.max(axis=0) + 0.2
    assert np.all(tr.human >= lo) and np.all(tr.human <= hi)
    assert np.abs(np.diff(tr.q, axis=0)).max() < 0.6   # one resume step (w0 follows the noisy elbow roll), no swing
    held = (tr.t > rec.t[76] - rec.t[0]) & (tr.t < rec.t[77] - rec.t[0])
    assert np.all(tr.qd[held] == 0) and np.ptp(tr.q[held], axis=0).max() == 0


def test_one_frame_outlier_is_removed_before_the_angles():
    """Before: a one-frame coordinate outlier passed as a 0.24 rad spike with 4 rad/s velocities."""
    from admit_course.teleop.skeleton import JOINT_INDEX, Recording

    rec = _shipped()
    base = teleop_trajectory(rec, arm="left", rate=100.0)
    pos = rec.positions.copy()
    pos[77, JOINT_INDEX["ElbowLeft"], 0] += 0.5
    pos[100, JOINT_INDEX["WristLeft"]] = [0.0, 0.0, 0.0]
    tr = teleop_trajectory(Recording(rec.t, pos, rec.states, rec.meta), arm="left", rate=100.0)
    assert tr.report["jumps"]["n_rejected"] == 2
    assert tr.report["jumps"]["rejected"] == {"ElbowLeft": 1, "WristLeft": 1}
    assert np.abs(tr.human - base.human).max() < 0.06     # the noisy elbow roll bridged over a frame
    assert np.abs(tr.qd - base.qd).max() < 0.3
    off = teleop_trajectory(Recording(rec.t, pos, rec.states, rec.meta), arm="left", rate=100.0, max_joint_speed=None)
    assert off.report["jumps"]["n_rejected"] == 0 and np.abs(off.human - base.human).max() > 0.2


def test_shipped_recordings_have_no_gap_and_no_jump():
    for p, arm in ((SHIPPED_KINECT, "left"), (FIG9, "right")):
        rep = teleop_trajectory(p, arm=arm, rate=100.0).report
        assert rep["continuous"] and rep["n_gaps_held"] == 0 and rep["jumps"]["n_rejected"] == 0


SHIPPED_KINECT = REPO / "data" / "kinect" / "Ges01_wavehand.csv"


def test_a_rate_too_low_for_two_samples_names_the_file_rate_and_duration():
    from admit_course.teleop.conditioning import ConditioningError

    with pytest.raises(ConditioningError, match=rf"^{SHIPPED_KINECT}: rate = 0.1 Hz gives 1 output sample over the "
                                                r"recording's 5.16693 s .*at least 2 are needed: rate >= 0.193538 Hz"):
        teleop_trajectory(SHIPPED_KINECT, rate=0.1)
    traj = teleop_trajectory(FIG9, rate=1.0)   # the grid ends at its last step before the last frame
    t_last = traj.report["gaps"]["segments"][-1][1]
    assert traj.t[-1] == 19.0 and t_last == pytest.approx(19.963, abs=1e-3)
    assert traj.report["conditioning"]["tail_s"] == pytest.approx(t_last - 19.0)


def test_errors_of_the_recording_name_the_file(tmp_path):
    from admit_course.teleop.conditioning import ConditioningError, GapError
    from admit_course.teleop.skeleton import Recording, load_recording

    one = tmp_path / "one.csv"
    one.write_text(SHIPPED_KINECT.read_text().splitlines()[0] + "\n")
    with pytest.raises(ConditioningError, match=rf"^{one}: need at least 2 frames to condition, got 1"):
        teleop_trajectory(one)
    rec = load_recording(SHIPPED_KINECT)
    zero = Recording(rec.t, np.zeros_like(rec.positions), rec.states, rec.meta)
    with pytest.raises(ConditioningError, match=rf"^{SHIPPED_KINECT}: shoulder_yaw, .* no valid sample in the whole "
                                                r"recording \(154 frames\): HipRight, ShoulderRight, .* marked tracked "
                                                r"but at \(0, 0, 0\) in every frame"):
        teleop_trajectory(zero)
    st = rec.states.copy()
    st[:, 9] = 0      # ElbowRight
    with pytest.raises(ConditioningError, match=r"no valid sample .*: ElbowRight never tracked \(the right arm is not"):
        teleop_trajectory(Recording(rec.t, rec.positions, st, rec.meta))
    t = rec.t.copy()
    t[80:] += 10.0
    with pytest.raises(GapError, match=rf"^{SHIPPED_KINECT}: frame 80 \(t = 12.667 s\) comes 10.033 s after frame 79"):
        teleop_trajectory(Recording(t, rec.positions, rec.states, rec.meta))
    with pytest.raises(GapError, match=r"^frame 80 "):       # a Recording made in memory: no file to name
        teleop_trajectory(Recording(t, rec.positions, rec.states))


def test_arguments_are_checked_by_name():
    from admit_course.teleop.conditioning import KalmanTuning

    for kw, match in (({"rate": "100"}, r"rate \(Hz\) must be a finite number > 0, got '100' \(str\)"),
                      ({"margin": "0.02"}, r"margin \(rad\) must be a finite number >= 0, got '0.02' \(str\)"),
                      ({"margin": float("nan")}, r"margin \(rad\) must be a finite number >= 0, got nan"),
                      ({"tuning": {"meas_std": 0.1}}, r"tuning must be a KalmanTuning\(meas_std=..., q_c=...\) or None "
                                                      r".*\(KalmanTuning\(\*\*tuning\) makes one from a dict\)"),
                      ({"max_gap": float("nan")}, r"max_gap \(s\) must be a finite number > 0, got nan"),
                      ({"max_joint_speed": "10"}, r"max_joint_speed \(m/s\) must be a finite number > 0"),
                      ({"arm": "middle"}, "arm must be 'right' or 'left', got 'middle'"),
                      ({"human_arm": "middle"}, "human_arm must be 'right' or 'left', got 'middle'"),
                      ({"gaps": "skip"}, "gaps must be one of"), ({"missing": "guess"}, "missing must be one of"),
                      ({"smoother": "yes"}, "smoother must be True"), ({"min_sin": 1.0}, "min_sin must be below 1")):
        with pytest.raises(ValueError, match=match):
            teleop_trajectory("no-such-file.csv", **kw)     # checked before the file is read
    assert teleop_trajectory(FIG9, rate=50.0, tuning=KalmanTuning(**{"meas_std": 0.05})).q.shape[1] == 7


def test_active_joints_distinct_and_base_to_tip():
    with pytest.raises(ValueError, match=r"repeated joint names in active: \('e1', 'e1'\)"):
        teleop_reference(FIG9, active=("e1", "e1"))
    with pytest.raises(ValueError, match=r"active joints must be listed base to tip \(s0, s1, e0, e1, w0, w1, w2\).*"
                                         r"got \('w0', 'e1'\)"):
        teleop_reference(FIG9, active=("w0", "e1"))
    with pytest.raises(ValueError, match="active must be a sequence of Baxter joint names, got the string 'e1'"):
        teleop_reference(FIG9, active="e1")


def test_a_joint_at_the_sensor_origin_is_no_measurement():
    from admit_course.teleop.geometry import arm_angles
    from admit_course.teleop.skeleton import JOINT_INDEX, Recording, load_recording

    rec = load_recording(SHIPPED_KINECT)
    pos = rec.positions.copy()
    pos[5, JOINT_INDEX["HandTipRight"]] = 0.0     # tracked, but at (0, 0, 0): what a Kinect writes for a lost joint
    a = arm_angles(Recording(rec.t, pos, rec.states, rec.meta))
    assert a.valid[5].tolist() == [True] * 5 + [False] * 2 and a.valid[[4, 6]].all()
    assert (5, "wrist_yaw", "joint HandTipRight at (0, 0, 0) (no coordinates)") in a.issues
