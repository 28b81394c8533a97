"""Tests of admit_course.teleop.conditioning: gaps, constant-acceleration Kalman filter, C² resampling."""
import numpy as np
import pytest

from admit_course.teleop.conditioning import (
    ConditioningError, KalmanTuning, condition, fill_gaps, kalman_ca, quintic_resample,
)
from admit_course.teleop.geometry import ANGLE_NAMES, arm_angles
from admit_course.teleop.operator import KinectNoise, elbow_reciprocation, synthesize


def test_fill_gaps_policies():
    t = np.arange(6.0)
    q = np.array([[0.0], [1.0], [np.nan], [3.0], [np.nan], [np.nan]])
    _, qi, info = fill_gaps(t, q, None, "interpolate", ["a"])
    np.testing.assert_allclose(qi[:, 0], [0, 1, 2, 3, 3, 3])
    assert info["filled"] == {"a": 3}
    _, qh, _ = fill_gaps(t, q, None, "hold")
    np.testing.assert_allclose(qh[:, 0], [0, 1, 1, 3, 3, 3])
    td, qd, info = fill_gaps(t, q, None, "drop")
    np.testing.assert_allclose(td, [0, 1, 3])
    np.testing.assert_allclose(qd[:, 0], [0, 1, 3])
    assert info["dropped_frames"] == 3
    # a gap at the start is held from the first valid sample
    _, qs, _ = fill_gaps(t, np.array([[np.nan], [np.nan], [2.0], [3], [4], [5]]), None, "hold")
    np.testing.assert_allclose(qs[:, 0], [2, 2, 2, 3, 4, 5])
    # the valid mask is honoured even where values are finite
    v = np.ones((6, 1), bool)
    v[1] = False
    _, qm, _ = fill_gaps(t, 0.1 * np.arange(6.0)[:, None] ** 2, v, "interpolate")
    assert qm[1, 0] == pytest.approx(0.2)


def test_fill_gaps_across_the_wrap():
    """An angle crossing +-pi with a gap: interpolated the short way round (unwrapped)."""
    t = np.arange(3.0)
    q = np.array([[3.1], [np.nan], [-3.1]])
    _, out, _ = fill_gaps(t, q)
    assert out[1, 0] == pytest.approx(np.pi, abs=1e-9)


def test_gap_errors():
    t = np.arange(4.0)
    with pytest.raises(ConditioningError, match="elbow_roll: no valid sample"):
        fill_gaps(t, np.full((4, 1), np.nan), None, names=["elbow_roll"])
    with pytest.raises(ConditioningError, match="missing must be one of"):
        fill_gaps(t, np.zeros((4, 1)), None, "guess")
    with pytest.raises(ConditioningError, match="leaves 1 frame"):
        fill_gaps(t, np.array([[0.0], [np.nan], [np.nan], [np.nan]]), None, "drop")
    with pytest.raises(ConditioningError, match="at least 2 frames"):
        fill_gaps(t[:1], np.zeros((1, 1)))
    with pytest.raises(ConditioningError, match="strictly increasing"):
        fill_gaps(np.array([0.0, 0.0, 1.0]), np.zeros((3, 1)))
    with pytest.raises(ConditioningError, match=r"expected t \(T,\) and q \(T, n\)"):
        fill_gaps(t, np.zeros(4))
    with pytest.raises(ConditioningError, match=r"valid must have the shape of q \(4, 2\), got \(4, 3\)"):
        fill_gaps(t, np.zeros((4, 2)), np.ones((4, 3), bool))  # was numpy's broadcast error
    with pytest.raises(ConditioningError, match="rate must be a finite number > 0, got 0.0"):
        condition(t, np.zeros((4, 1)), rate=0)
    with pytest.raises(ConditioningError, match=r"KalmanTuning.meas_std must be finite and >= 1e-09 rad \(MIN_MEAS_STD\), got 0.0"):
        condition(t, np.zeros((4, 1)), tuning=KalmanTuning(meas_std=0.0))
    with pytest.raises(ConditioningError, match="KalmanTuning.q_c must be finite and > 0, got nan"):
        condition(t, np.zeros((4, 1)), tuning=KalmanTuning(q_c=np.nan))
    with pytest.raises(ConditioningError, match=r"KalmanTuning.meas_std must be one value or 7 \(one per angle\), got 2"):
        condition(t, np.zeros((4, 7)), tuning=KalmanTuning(meas_std=(0.1, 0.2)))
    # the steps on their own: a NaN is never filtered silently
    with pytest.raises(ConditioningError, match="measurement 2 is not finite"):
        kalman_ca(t, np.array([0.0, 1.0, np.nan, 3.0]), 0.1, 1.0)
    with pytest.raises(ConditioningError, match="strictly increasing"):
        kalman_ca(t[::-1], np.zeros(4), 0.1, 1.0)
    with pytest.raises(ConditioningError, match=r"expected t \(T >= 2,\) and x \(T, 3\[, n\]\)"):
        quintic_resample(t, np.zeros((4, 2)), t)


def test_kalman_recovers_derivatives_of_a_parabola():
    """Noise-free constant acceleration a on irregular frames: the smoother returns q, a t, a."""
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.025, 0.045, 200))
    a = 0.8
    z = 0.3 + 0.5 * a * t**2
    x = kalman_ca(t, z, meas_std=1e-4, q_c=1e-3, smoother=True)
    k = slice(20, -1)
    np.testing.assert_allclose(x[k, 0], z[k], atol=1e-4)
    np.testing.assert_allclose(x[k, 1], a * t[k], atol=2e-3)
    np.testing.assert_allclose(x[k, 2], a, atol=2e-2)
    xc = kalman_ca(t, z, meas_std=1e-4, q_c=1e-3, smoother=False)  # causal: converges too
    np.testing.assert_allclose(xc[-50:, 1], a * t[-50:], atol=5e-3)


def test_quintic_matches_knots_and_is_c2():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.02, 0.05, 10))
    x = rng.normal(size=(10, 3, 2))
    q, qd, qdd = quintic_resample(t, x, t)
    np.testing.assert_allclose(q, x[:, 0], atol=1e-12)
    np.testing.assert_allclose(qd, x[:, 1], atol=1e-9)
    np.testing.assert_allclose(qdd, x[:, 2], atol=1e-7)
    # continuity across an inner knot: left and right limits agree (C²)
    eps = 1e-12
    L = quintic_resample(t, x, t[4:5] - eps)
    R = quintic_resample(t, x, t[4:5] + eps)
    for lv, rv, kv in zip(L, R, (x[4, 0], x[4, 1], x[4, 2])):
        np.testing.assert_allclose(lv[0], kv, atol=1e-4)
        np.testing.assert_allclose(rv[0], kv, atol=1e-4)
    # q̇, q̈ are the derivatives of q (finite differences, independent of the formula)
    tt = np.linspace(t[0], t[-1], 20001)
    q, qd, qdd = quintic_resample(t, x, tt)
    h = tt[1] - tt[0]
    np.testing.assert_allclose(np.gradient(q[:, 0], h)[1:-1], qd[1:-1, 0], atol=2e-3 * np.abs(qd).max())
    np.testing.assert_allclose(np.gradient(qd[:, 0], h)[1:-1], qdd[1:-1, 0], atol=2e-3 * np.abs(qdd).max())


def _noisy_elbow(seed=5, **kw):
    t, q = elbow_reciprocation(duration=10.0)
    noise = KinectNoise(pos_std=0.004, p_inferred=0.02, p_untracked=0.01, p_drop=0.03, t_std=0.002, seed=seed, **kw)
    rec = synthesize(t, q, noise=noise)
    keep = rec.meta["kept_frames"]
    return rec, t[keep], q[keep]


def test_condition_reduces_kinect_noise_and_is_continuous():
    rec, t_true, q_true = _noisy_elbow()
    a = arm_angles(rec)
    assert (~a.valid).any()  # the recording has gaps (untracked hand joints)
    from admit_course.teleop.pipeline import ANGLE_MEAS_STD

    c = condition(rec.t, a.q, a.valid, rate=1000.0, tuning=KalmanTuning(ANGLE_MEAS_STD, 1.0), names=ANGLE_NAMES)
    assert np.all(np.isfinite(c.q)) and np.all(np.isfinite(c.qd)) and np.all(np.isfinite(c.qdd))
    assert np.allclose(np.diff(c.t), 1e-3)
    raw = np.sqrt(np.nanmean((a.q - q_true) ** 2, axis=0))
    filt = np.sqrt(np.mean((np.stack([np.interp(t_true, c.t, c.q[:, i]) for i in range(7)], 1) - q_true) ** 2, axis=0))
    assert np.all(filt < 0.5 * raw), (raw.round(4), filt.round(4))
    assert filt[3] < 0.015  # elbow pitch, rad
    # continuous at the control rate: one tick moves at most max|q̇| dt (+ rounding)
    steps = np.abs(np.diff(c.q, axis=0)).max(axis=0)
    assert np.all(steps <= np.abs(c.qd).max(axis=0) * 1e-3 * 1.01 + 1e-12)
    assert np.abs(c.qdd).max() < 20.0  # bounded, rad/s²
    assert c.info["filled"]["elbow_roll"] > 0 and c.info["names"] == list(ANGLE_NAMES)


@pytest.mark.parametrize("missing", ["interpolate", "hold", "drop"])
def test_condition_policies_all_finite(missing):
    rec, _, _ = _noisy_elbow(seed=6)
    a = arm_angles(rec)
    c = condition(rec.t, a.q, a.valid, rate=200.0, missing=missing, smoother=False)
    assert np.all(np.isfinite(c.q)) and c.info["policy"] == missing
    assert c.q.shape == (c.t.size, 7) and c.knots.shape == (c.t_frames.size, 3, 7)


# ----------------------------------------------------------------------------- gaps
from admit_course.teleop.conditioning import MAX_GAP, GapError, find_gaps  # noqa: E402


def _steady(T=120, rate=30.0, seed=3):
    """A slow smooth motion sampled at 30 Hz with a little noise: (t, q (T, 2))."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) / rate
    q = np.column_stack([0.5 + 0.3 * np.sin(t), 1.0 + 0.2 * np.cos(0.7 * t)]) + rng.normal(0, 0.005, (T, 2))
    return t, q


def test_find_gaps():
    t, q = _steady()
    valid = np.ones(q.shape, bool)
    assert find_gaps(t, valid) == []
    t2 = t.copy()
    t2[60:] += 10.0
    (g,) = find_gaps(t2, valid, names=["a", "b"])
    assert (g["before"], g["after"], g["no_frames"], g["angles"]) == (59, 60, True, ["a", "b"])
    assert g["duration_s"] == pytest.approx(10.0 + 1 / 30)
    v = valid.copy()
    v[30:45, 1] = False   # b invalid for 0.5 s: a gap of b only
    (g,) = find_gaps(t, v, names=["a", "b"])
    assert (g["before"], g["after"], g["no_frames"], g["angles"]) == (29, 45, False, ["b"])
    v[30:34, 1] = True    # 0.37 s without b is still too long
    assert [x["before"] for x in find_gaps(t, v)] == [33]
    assert find_gaps(t, v, max_gap=0.5) == []
    with pytest.raises(ConditioningError, match="max_gap must be a finite number > 0, got 0.0"):
        find_gaps(t, v, max_gap=0)


@pytest.mark.parametrize("gap", [2.0, 10.0, 60.0])
def test_a_gap_in_the_timestamps_is_refused_with_frame_and_time(gap):
    t, q = _steady()
    t[60:] += gap
    with pytest.raises(GapError, match=rf"frame 60 \(t = {t[60]:.3f} s\) comes {gap + 1 / 30:.3f} s after frame 59 "
                                       r".*longer than max_gap = 0.2 s .*never interpolated across$"):
        condition(t, q, rate=100.0)
    assert issubclass(GapError, ConditioningError)


@pytest.mark.parametrize("gap", [2.0, 60.0, 3600.0])
def test_hold_splits_and_never_interpolates_across(gap):
    """Before: a 60 s gap gave angles of 1579 rad. Now each side is filtered on its own and the
    target holds in between: it stays inside the data's range, at rest, and the report says so."""
    t, q = _steady()
    t[60:] += gap
    rate = 1000.0 if gap < 100 else 1.0
    c = condition(t, q, rate=rate, gaps="hold", names=["a", "b"])
    assert np.all(c.q.min(axis=0) >= q.min(axis=0) - 0.02) and np.all(c.q.max(axis=0) <= q.max(axis=0) + 0.02)
    g = c.info["gaps"]
    assert c.info["continuous"] is False and c.info["n_gaps_held"] == 1 and g["policy"] == "hold"
    (h,) = g["held"]
    assert (h["before"], h["after"], h["t_start"], h["t_end"]) == (59, 60, t[59], t[60])
    assert set(h["resume_step"]) == {"a", "b"} and max(abs(v) for v in h["resume_step"].values()) < 0.05
    assert g["segments"] == [[0.0, t[59]], [t[60], t[-1]]]
    inside = (c.t > t[59]) & (c.t < t[60])
    assert inside.sum() > 0
    np.testing.assert_array_equal(c.q[inside], np.broadcast_to(c.knots[59, 0], (inside.sum(), 2)))
    assert np.all(c.qd[inside] == 0) and np.all(c.qdd[inside] == 0)
    # each side is what conditioning that side alone gives
    first = condition(t[:60], q[:60], rate=rate)
    n1 = first.t.size
    np.testing.assert_allclose(c.q[:n1], first.q, atol=1e-12)


def test_a_long_invalid_run_is_a_gap_too():
    t, q = _steady()
    q[40:70, 1] = np.nan   # b lost for 1 s: linear interpolation would invent that second
    with pytest.raises(GapError, match=r"^b: no valid sample from frame 39 \(t = 1.300 s\) to frame 70 "):
        condition(t, q, names=["a", "b"])
    c = condition(t, q, names=["a", "b"], gaps="hold", rate=100.0)
    (h,) = c.info["gaps"]["held"]
    assert (h["before"], h["after"], h["angles"]) == (39, 70, ["b"])
    short = _steady()[1]
    short[50:53, 1] = np.nan   # 0.13 s: bridged as before
    assert condition(t, short, names=["a", "b"]).info["filled"]["b"] == 3


def test_drop_policy_gaps_and_options():
    t, q = _steady()
    q[40:50, 0] = np.nan
    q[50:60, 1] = np.nan   # every angle valid nowhere in frames 40..59 (0.67 s)
    with pytest.raises(GapError, match="every angle: no valid sample from frame 39"):
        condition(t, q, missing="drop")
    assert condition(t, q, missing="interpolate", max_gap=0.5).info["continuous"]
    with pytest.raises(ConditioningError, match="gaps must be one of"):
        condition(t, q, gaps="bridge")


def test_a_rate_too_low_for_two_samples_is_refused_and_the_grid_end_is_reported():
    t = np.arange(156) / 30.0                      # 5.167 s
    q = np.sin(t)[:, None]
    with pytest.raises(ConditioningError, match=r"rate = 0.1 Hz gives 1 output sample over the recording's 5.16667 s "
                                                r"\(first to last frame\); at least 2 are needed: rate >= 0.193548 Hz"):
        condition(t, q, rate=0.1)
    with pytest.raises(ConditioningError, match="rate = 1e-09 Hz gives 1 output sample"):
        condition(t, q, rate=1e-9)
    c = condition(t, q, rate=1.0)                  # the grid is uniform: it ends at the last step before 5.167 s
    np.testing.assert_allclose(c.t, np.arange(6.0))
    assert c.info["tail_s"] == pytest.approx(t[-1] - 5.0)
    assert condition(t, q, rate=1 / t[-1]).t.size == 2   # exactly two samples: first and last frame


def test_bad_arguments_name_the_argument():
    t = np.arange(10) / 30.0
    q = np.zeros((10, 1))
    for kw, match in (({"rate": "100"}, r"rate must be a finite number > 0, got '100' \(str\)"),
                      ({"max_gap": float("nan")}, "max_gap must be a finite number > 0, got nan"),
                      ({"tuning": {"meas_std": 0.1}}, r"tuning must be a KalmanTuning\(meas_std=..., q_c=...\), got dict"),
                      ({"smoother": "no"}, "smoother must be True")):
        with pytest.raises(ConditioningError, match=match):
            condition(t, q, **kw)
    z = np.sin(t)
    for args, match in (((0.03, np.nan), "kalman_ca: q_c must be a finite number > 0, got nan"),
                        ((-1, 50.0), r"kalman_ca: meas_std must be a finite number >= 1e-09, got -1"),
                        ((0, 50.0), r"kalman_ca: meas_std must be a finite number >= 1e-09, got 0"),
                        ((1e-300, 50.0), r"kalman_ca: meas_std must be a finite number >= 1e-09, got 1e-300")):
        with pytest.raises(ConditioningError, match=match):
            kalman_ca(t, z, *args)
    assert np.all(np.isfinite(kalman_ca(t, z, 1e-9, 50.0)))   # the smallest accepted noise still filters


def test_quintic_resample_refuses_non_finite_times():
    t = np.arange(3.0)
    x = np.zeros((3, 3))
    with pytest.raises(ConditioningError, match=r"t_out contains non-finite times \(index 1: nan\)"):
        quintic_resample(t, x, [0.5, np.nan])
    with pytest.raises(ConditioningError, match="the states x at the knots contain non-finite values"):
        quintic_resample(t, np.full((3, 3), np.nan), [0.5])


def test_find_gaps_checks_its_arguments():
    from admit_course.teleop.conditioning import find_gaps

    with pytest.raises(ConditioningError, match=r"find_gaps: expected t \(T,\) and valid \(T, n\) .* got \(3,\) and \(3,\)"):
        find_gaps([0.0, 1.0, 2.0], [True, True, True])
    with pytest.raises(ConditioningError, match="find_gaps: names must give one name per column of valid"):
        find_gaps([0.0, 1.0], np.ones((2, 2), bool), names=["a"])
    with pytest.raises(ConditioningError, match="max_gap must be a finite number > 0"):
        find_gaps([0.0, 1.0], np.ones((2, 1), bool), max_gap="0.2")


def test_kalman_tuning_is_checked_when_made():
    for kw, match in (({"meas_std": 1e-300}, r"KalmanTuning.meas_std must be finite and >= 1e-09 rad"),
                      ({"meas_std": -1.0}, r"KalmanTuning.meas_std must be finite and >= 1e-09 rad"),
                      ({"q_c": 0.0}, "KalmanTuning.q_c must be finite and > 0, got 0.0"),
                      ({"meas_std": ()}, "KalmanTuning.meas_std must be one value or one per angle, got 0"),
                      ({"q_c": [[1.0]]}, r"KalmanTuning.q_c must be one value or a flat sequence .* got shape \(1, 1\)"),
                      ({"meas_std": "0.03"}, "KalmanTuning.meas_std must be a number or one number per angle")):
        with pytest.raises(ConditioningError, match=match):
            KalmanTuning(**kw)
    assert KalmanTuning(meas_std=(0.1, 0.2)).arrays(2)[0].tolist() == [0.1, 0.2]


def test_untracked_ends_are_refused_like_gaps_or_trimmed():
    """Before: an angle without a valid sample over the first (or last) 3 s was held there and the
    smoother invented motion into it, reported as continuous; the same span mid-recording was a gap."""
    from admit_course.teleop.conditioning import GapError

    t = np.arange(300) / 30.0          # 10 s at 30 Hz
    q = np.c_[np.sin(t), np.cos(t)]
    for span, where in ((slice(0, 90), "first"), (slice(210, 300), "last")):
        v = np.ones_like(q, bool)
        v[span, 1] = False              # angle 1 untracked over 3 s at one end
        with pytest.raises(GapError, match=rf"angle 1: no valid sample over the recording's {where} 3.0\d\d s .*"
                                           rf"untracked (start|end) longer than max_gap = 0.2 s"):
            condition(t, q, v, rate=100.0)
        c = condition(t, q, v, rate=100.0, ends="trim")
        cut = c.info["trimmed"]
        assert cut["angles"] == ["angle 1"]
        if where == "first":
            assert cut["frames"] == [90, 299] and cut["t_start"] == pytest.approx(3.0) and c.t[0] == pytest.approx(3.0)
            assert cut["cut_start_s"] == pytest.approx(3.0) and cut["cut_end_s"] == 0.0
        else:
            assert cut["frames"] == [0, 209] and c.t[-1] <= 209 / 30 + 1e-9 and cut["cut_end_s"] == pytest.approx(3.0)
        np.testing.assert_allclose(c.q[:, 1], np.cos(c.t), atol=0.02)     # no invented motion
    v = np.ones_like(q, bool)
    v[:5, 1] = False                    # 0.17 s: within max_gap, bridged as before
    c = condition(t, q, v, rate=100.0)
    assert c.info["trimmed"] is None and c.t[0] == 0.0
    with pytest.raises(ValueError, match="ends must be one of"):
        condition(t, q, v, ends="cut")
