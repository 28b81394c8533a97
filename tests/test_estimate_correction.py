"""admit_course.estimation.corrections (tare, dead band, friction model, identification) and
the plant's JointFriction (admit_course.robot.baxter)."""
import numpy as np
import pytest

from admit_course.robot.baxter import Baxter, JointFriction
from admit_course.estimation.corrections import CorrectedObserver, FrictionFit, Tare, identify_friction

DT = 0.01


class ScriptedObserver:
    """reset/update/tau_hat returning a scripted sequence (row k at the k-th update)."""

    def __init__(self, seq):
        self.seq = np.asarray(seq, float)
        self.k = 0

    def reset(self, q, qd):
        self.k = 0
        self._hat = np.zeros(self.seq.shape[1])

    def update(self, q, qd, tau):
        self.k += 1
        self._hat = self.seq[self.k]
        return self._hat

    def tau_hat(self):
        return self._hat

    def signals(self):
        return {"scripted_k": np.array([float(self.k)])}


def _sequence(N=80, n=2, seed=0):
    rng = np.random.default_rng(seed)
    return np.array([1.5, -0.7])[:n] + 0.3 * rng.standard_normal((N + 1, n))


def _run(obs, N, qd=None):
    n = obs.observer.seq.shape[1]
    qd = np.zeros((N + 1, n)) if qd is None else qd
    obs.reset(np.zeros(n), qd[0])
    out = [obs.update(np.zeros(n), qd[k], np.zeros(n)).copy() for k in range(1, N + 1)]
    return np.array(out)      # row k - 1: the k-th update, t = k dt


def _dead_band(x, d):
    """Independent dead band: zero inside [-d, d], shifted by d towards 0 outside."""
    return np.where(x > d, x - d, np.where(x < -d, x + d, 0.0))


# ---------------------------------------------------------------------------- tare
def test_tare_bias_is_the_window_mean():
    seq = _sequence()
    t0, t1 = 0.1, 0.3                                   # updates k = 10 .. 29 (t = k dt)
    obs = CorrectedObserver(ScriptedObserver(seq), DT, tare=Tare(t0, t1))
    out = _run(obs, 80)
    k = np.arange(1, 81)
    bias = seq[10:30].mean(axis=0)
    np.testing.assert_allclose(obs.bias, bias, rtol=0, atol=1e-14)
    open_ = k < 30
    np.testing.assert_array_equal(out[open_], 0.0)         # nothing passes while the window is open
    np.testing.assert_allclose(out[~open_], seq[k[~open_]] - bias, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(obs.tau_hat(), out[-1])
    np.testing.assert_array_equal(obs.signals()["tau_ext_hat_raw"], seq[80])
    assert obs.signals()["scripted_k"][0] == 80.0


def test_tare_from_the_first_update_and_reset_restarts():
    seq = _sequence()
    obs = CorrectedObserver(ScriptedObserver(seq), DT, tare=Tare(0.0, 0.05))
    out = _run(obs, 20)
    np.testing.assert_allclose(obs.bias, seq[1:5].mean(axis=0), atol=1e-14)   # t = 0.01 .. 0.04
    np.testing.assert_allclose(out[4:], seq[5:21] - obs.bias, atol=1e-14)
    obs.reset(np.zeros(2), np.zeros(2))
    assert obs.bias is None
    np.testing.assert_array_equal(obs.tau_hat(), 0.0)


def test_no_correction_passes_the_estimate():
    seq = _sequence()
    out = _run(CorrectedObserver(ScriptedObserver(seq), DT), 30)
    np.testing.assert_array_equal(out, seq[1:31])


# ---------------------------------------------------------------------------- dead band
@pytest.mark.parametrize("band", [0.25, [0.2, 0.5], [0.0, 1.0]])
def test_dead_band_shape(band):
    x = np.column_stack([np.linspace(-2, 2, 401), np.linspace(1.5, -1.5, 401)])
    seq = np.vstack([np.zeros((1, 2)), x])
    out = _run(CorrectedObserver(ScriptedObserver(seq), DT, dead_band=band), 401)
    d = np.broadcast_to(np.asarray(band, float), (2,))
    np.testing.assert_allclose(out, _dead_band(x, d), rtol=0, atol=1e-15)
    inside = np.abs(x) <= d
    assert np.all(out[inside] == 0.0) and np.all(np.sign(out[~inside]) == np.sign(x[~inside]))


def test_friction_then_tare_then_dead_band():
    seq = _sequence(N=60)
    qd = 0.4 * np.sin(np.linspace(0, 6, 61))[:, None] * np.array([1.0, -2.0])
    fr = JointFriction((0.7, 0.3), (0.3, 0.1), 0.01)
    obs = CorrectedObserver(ScriptedObserver(seq), DT, tare=Tare(0.1, 0.2), dead_band=0.1, friction=fr)
    out = _run(obs, 60, qd=qd)
    x = seq - (np.array([0.7, 0.3]) * qd + np.array([0.3, 0.1]) * np.tanh(qd / 0.01))
    bias = x[10:20].mean(axis=0)
    np.testing.assert_allclose(obs.bias, bias, atol=1e-14)
    np.testing.assert_array_equal(out[:19], 0.0)
    np.testing.assert_allclose(out[19:], _dead_band(x[20:] - bias, 0.1), atol=1e-14)


def test_friction_model_subtracted_at_the_measured_velocity():
    seq = _sequence(N=50)
    qd = np.random.default_rng(3).uniform(-0.5, 0.5, (51, 2))
    fr = JointFriction((0.5, 0.2), (0.4, 0.05), 0.02)
    out = _run(CorrectedObserver(ScriptedObserver(seq), DT, friction=fr), 50, qd=qd)
    expected = seq[1:] - (np.array([0.5, 0.2]) * qd[1:] + np.array([0.4, 0.05]) * np.tanh(qd[1:] / 0.02))
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("window", [(0.5, 0.5), (0.6, 0.5)])
def test_bad_tare_window(window):
    with pytest.raises(ValueError, match="Tare window must satisfy 0 <= t_start < t_end"):
        Tare(*window)


@pytest.mark.parametrize("window, match", [
    ((-0.1, 0.5), "Tare.t_start must be a finite number >= 0, got -0.1"),
    ((float("nan"), 1.0), "Tare.t_start must be a finite number >= 0, got nan"),
    ((0.0, float("inf")), "Tare.t_end must be a finite number >= 0, got inf"),
    (("0", 1.0), r"Tare.t_start must be a finite number >= 0, got '0' \(str\)"),
    ((None, 1.0), r"Tare.t_start must be a finite number >= 0, got None \(NoneType\)"),
    ((0.0, "1"), r"Tare.t_end must be a finite number >= 0, got '1' \(str\)"),
])
def test_tare_arguments_are_named(window, match):
    with pytest.raises(ValueError, match=match):
        Tare(*window)


def test_tare_window_still_open_is_signalled():
    """A window that has not closed holds the estimate at 0 (documented); ``tare_open`` and the
    logged signal ``tare_open`` say so, while the raw estimate is logged beside it."""
    seq = np.tile([5.0, 2.4], (201, 1))
    obs = CorrectedObserver(ScriptedObserver(seq), 1e-3, tare=Tare(5.0, 10.0))
    assert obs.tare_open
    out = _run(obs, 200)
    np.testing.assert_array_equal(out, 0.0)
    assert obs.bias is None and obs.tare_open
    sig = obs.signals()
    assert sig["tare_open"] == 1.0
    np.testing.assert_array_equal(sig["tau_ext_hat_raw"], [5.0, 2.4])
    # once the window closes the flag drops
    obs = CorrectedObserver(ScriptedObserver(_sequence()), DT, tare=Tare(0.1, 0.3))
    obs.reset(np.zeros(2), np.zeros(2))
    flags = []
    for _ in range(40):
        obs.update(np.zeros(2), np.zeros(2), np.zeros(2))
        flags.append(obs.signals()["tare_open"])
    assert flags[:29] == [1.0] * 29 and flags[29:] == [0.0] * 11
    assert not obs.tare_open
    # without a tare: never open, and no signal
    plain = CorrectedObserver(ScriptedObserver(_sequence()), DT)
    plain.reset(np.zeros(2), np.zeros(2))
    assert not plain.tare_open and "tare_open" not in plain.signals()


def test_wrapped_observer_must_have_the_wrappers_dt():
    """The runner checks the wrapper's ``dt``; the wrapper checks the observer's, naming both."""
    from admit_course.estimation.observer import MomentumObserver

    with Baxter() as b:
        with pytest.raises(ValueError, match=r"the observer \(MomentumObserver\) was built for dt = 0.01 s but the "
                                             r"CorrectedObserver steps dt = 0.001 s"):
            CorrectedObserver(MomentumObserver.from_bandwidth(b.model, 0.01, omega=50.0), 1e-3)
        ok = CorrectedObserver(MomentumObserver.from_bandwidth(b.model, 1e-3, omega=50.0), 1e-3)
        assert ok.dt == ok.observer.dt


def test_tare_window_without_a_sample():
    obs = CorrectedObserver(ScriptedObserver(_sequence()), DT, tare=Tare(0.1, 0.104))
    with pytest.raises(ValueError, match="holds no sample at dt"):
        _run(obs, 20)


def test_bad_corrected_observer():
    sc = ScriptedObserver(_sequence())
    for band in (-0.1, [0.2, -0.2], float("nan")):
        with pytest.raises(ValueError, match="dead_band must be >= 0"):
            CorrectedObserver(sc, DT, dead_band=band)
    for dt in (0.0, -DT, float("inf"), "0.001", None):
        with pytest.raises(ValueError, match="CorrectedObserver dt must be a finite number > 0"):
            CorrectedObserver(sc, dt)
    for band in ("a", ["0.1", 0.1]):
        with pytest.raises(ValueError, match="dead_band must be a number or a list of numbers"):
            CorrectedObserver(sc, DT, dead_band=band)
    with pytest.raises(TypeError, match=r"observer must be an observer \(reset, update\), got NoneType"):
        CorrectedObserver(None, DT)
    with pytest.raises(TypeError, match="tare must be a Tare"):
        CorrectedObserver(sc, DT, tare=(0.1, 0.2))
    with pytest.raises(TypeError, match="friction must be a JointFriction"):
        CorrectedObserver(sc, DT, friction={"viscous": [0.1, 0.1]})
    with pytest.raises(ValueError, match="friction model has 3 joints, the observer 2"):
        CorrectedObserver(sc, DT, friction=JointFriction((0.1,) * 3, (0.1,) * 3)).reset(np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="dead_band must be one number or one per joint"):
        CorrectedObserver(sc, DT, dead_band=[0.1, 0.1, 0.1]).reset(np.zeros(2), np.zeros(2))
    with pytest.raises(RuntimeError, match="before reset"):
        CorrectedObserver(sc, DT).tau_hat()


# ---------------------------------------------------------------------------- identification
def _friction_data(fv, fc, b, v_s=0.01, N=6000, noise=0.01, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(N) * 1e-3
    qd = np.column_stack([0.5 * np.sin(2 * np.pi * t / 2.0) + 0.1 * np.sin(2 * np.pi * t / 0.7),
                          0.3 * np.sin(2 * np.pi * t / 1.3 + 0.4)])
    res = np.asarray(fv) * qd + np.asarray(fc) * np.tanh(qd / v_s) + np.asarray(b) + noise * rng.standard_normal(qd.shape)
    return qd, res


def test_identify_friction_recovers_the_model():
    fv, fc, b = (0.7, 0.3), (0.3, 0.1), (-1.2, 0.4)
    qd, res = _friction_data(fv, fc, b)
    min_speed = 0.02
    fit = identify_friction(qd, res, v_s=0.01, min_speed=min_speed)
    assert isinstance(fit, FrictionFit) and isinstance(fit.friction, JointFriction)
    np.testing.assert_allclose(fit.friction.viscous, fv, rtol=1e-2)
    np.testing.assert_allclose(fit.friction.coulomb, fc, rtol=1e-2)
    np.testing.assert_allclose(fit.bias, b, rtol=1e-2)
    assert fit.friction.v_s == 0.01
    np.testing.assert_allclose(fit.rms_residual, 0.01, rtol=0.1)        # what is left is the noise
    keep = np.abs(qd) >= min_speed
    assert fit.samples == keep.sum(axis=0).min() < len(qd)
    # the bounds F_v, F_c >= 0 do not act: the fit is ordinary least squares on the same regressor
    for j in range(2):
        v = qd[keep[:, j], j]
        X = np.column_stack([v, np.tanh(v / 0.01), np.ones_like(v)])
        ls = np.linalg.lstsq(X, res[keep[:, j], j], rcond=None)[0]
        np.testing.assert_allclose([fit.friction.viscous[j], fit.friction.coulomb[j], fit.bias[j]], ls,
                                   rtol=1e-6, atol=1e-9)


def test_identify_friction_bounds_act():
    # a "negative viscous friction" in the data: the fit keeps F_v >= 0 (at the bound 0)
    qd, res = _friction_data((0.0, 0.0), (0.2, 0.2), (0.0, 0.0), noise=0.0)
    res = res - 0.5 * qd
    fit = identify_friction(qd, res)
    np.testing.assert_allclose(fit.friction.viscous, 0.0, atol=1e-9)
    assert min(fit.friction.coulomb) >= 0
    ls = np.linalg.lstsq(np.column_stack([qd[:, 0], np.tanh(qd[:, 0] / 0.01), np.ones(len(qd))]), res[:, 0],
                         rcond=None)[0]
    assert ls[0] == pytest.approx(-0.5, abs=1e-6)      # unbounded least squares goes negative


def test_identify_friction_bad_inputs():
    qd, res = _friction_data((0.7, 0.3), (0.3, 0.1), (0.0, 0.0), N=200)
    with pytest.raises(ValueError, match=r"must be \(N, n\) of one shape"):
        identify_friction(qd, res[:, :1])
    with pytest.raises(ValueError, match=r"must be \(N, n\) of one shape"):
        identify_friction(qd[:, 0], res[:, 0])
    bad = qd.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        identify_friction(bad, res)
    bad = res.copy()
    bad[3, 0] = np.inf
    with pytest.raises(ValueError, match="must be finite"):
        identify_friction(qd, bad)
    for v_s in (0.0, -0.01, float("nan"), "0.01", None):
        with pytest.raises(ValueError, match="v_s must be a finite number > 0"):
            identify_friction(qd, res, v_s=v_s)
    with pytest.raises(ValueError, match="min_speed must be a finite number >= 0, got '0'"):
        identify_friction(qd, res, min_speed="0")
    with pytest.raises(ValueError, match="qd must be a number or a list of numbers"):
        identify_friction("abc", res)
    with pytest.raises(ValueError, match="joint 0: 0 samples faster than min_speed"):
        identify_friction(qd, res, min_speed=10.0)
    with pytest.raises(ValueError, match="joint 0: 2 samples .* need >= 3"):
        identify_friction(qd[:2], res[:2])


def test_identify_friction_refuses_a_rank_deficient_regressor():
    """A joint whose regressor [qd, tanh(qd/v_s), 1] is rank-deficient is named with the reason,
    never fitted (a constant velocity would give a viscous gain of 1e13)."""
    rng = np.random.default_rng(0)
    r = rng.random((100, 2)) + 3.0
    with pytest.raises(ValueError, match=r"joint 0: the regressor \[qd, tanh\(qd/v_s\), 1\] is rank-deficient: "
                                         r"constant velocity \(qd = 1 rad/s in every sample\)"):
        identify_friction(np.ones((100, 2)), r)
    with pytest.raises(ValueError, match=r"joint 0: no motion \(qd = 0 in every sample\)"):
        identify_friction(np.zeros((100, 2)), r)
    moving = 0.3 * np.sin(np.linspace(0.0, 12.0, 100))
    with pytest.raises(ValueError, match=r"joint 1: no motion"):
        identify_friction(np.column_stack([moving, np.zeros(100)]), r)
    with pytest.raises(ValueError, match=r"joint 0: .* too few distinct velocities"):
        identify_friction(np.column_stack([np.tile([-1.0, 1.0], 50), moving]), r)


def test_identify_friction_one_direction_fits_no_coulomb_term_and_says_so():
    """A joint that moves one way only (faster than v_s) has tanh(qd/v_s) = 1: its Coulomb term
    is the bias. The documented choice: F_c = 0, the constant in ``bias``, ``coulomb_fitted``
    False and a warning naming the joint; the other joint is fitted in full."""
    qd, _ = _friction_data((0.7, 0.3), (0.3, 0.1), (0.0, 0.0), noise=0.0)
    qd[:, 1] = 0.2 + 0.1 * np.abs(qd[:, 1])          # joint 1: always forward
    res = np.array([0.7, 0.3]) * qd + np.array([0.3, 0.1]) * np.tanh(qd / 0.01) + np.array([0.0, 0.5])
    with pytest.warns(RuntimeWarning, match=r"joint 1 moved in one direction only .* F_c = 0 is fitted "
                                            r"\(coulomb_fitted\[1\] = False\)"):
        fit = identify_friction(qd, res)
    assert fit.coulomb_fitted == (True, False)
    assert fit.friction.coulomb[1] == 0.0
    assert fit.friction.viscous[1] == pytest.approx(0.3, abs=1e-9)
    assert fit.bias[1] == pytest.approx(0.5 + 0.1, abs=1e-9)        # the Coulomb term is in the bias
    assert fit.friction.coulomb[0] == pytest.approx(0.3, abs=1e-6) and fit.friction.viscous[0] == pytest.approx(0.7, abs=1e-6)
    assert identify_friction(*_friction_data((0.7, 0.3), (0.3, 0.1), (0.0, 0.0))).coulomb_fitted == (True, True)


def test_identify_friction_one_direction_near_v_s_is_still_one_direction():
    """A joint moving one way at 7-15 v_s: tanh(qd/v_s) differs from 1 in its sixth digit, enough
    for the rank test to call the regressor full rank, not for a Coulomb term to be told from the
    bias; it is fitted as moving one way (a fit that separated them would split the constant
    between F_c and b at random)."""
    qd, _ = _friction_data((0.7, 0.3), (0.3, 0.1), (0.0, 0.0), noise=0.0)
    qd[:, 1] = 0.147 + 0.155 * np.abs(np.sin(np.linspace(0.0, 9.0, len(qd))))    # 0.147-0.302 rad/s
    v_s = 0.02
    res = np.array([0.7, 0.3]) * qd + np.array([0.3, 0.1]) * np.tanh(qd / v_s) + np.array([0.0, 0.5])
    with pytest.warns(RuntimeWarning, match=r"joint 1 moved in one direction only"):
        fit = identify_friction(qd, res, v_s)
    assert fit.coulomb_fitted == (True, False)
    assert fit.bias[1] == pytest.approx(0.5 + 0.1, abs=1e-5)
    assert fit.friction.viscous[1] == pytest.approx(0.3, abs=1e-5)


# ---------------------------------------------------------------------------- JointFriction
@pytest.mark.parametrize("kwargs, match", [
    ({"viscous": (0.1, -0.1), "coulomb": (0.1, 0.1)}, "JointFriction.viscous must be >= 0"),
    ({"viscous": (0.1, 0.1), "coulomb": (-0.3, 0.1)}, "JointFriction.coulomb must be >= 0"),
    ({"viscous": (0.1, 0.1), "coulomb": (0.1,)}, "must have the same length, got 2 and 1"),
    ({"viscous": (0.1, float("nan")), "coulomb": (0.1, 0.1)}, "list of finite numbers"),
    ({"viscous": (0.1,), "coulomb": (0.1,), "v_s": 0.0}, "JointFriction.v_s must be a finite number > 0"),
    ({"viscous": (0.1,), "coulomb": (0.1,), "v_s": -1.0}, "JointFriction.v_s must be a finite number > 0"),
    ({"viscous": (0.1,), "coulomb": (0.1,), "v_s": float("nan")}, "JointFriction.v_s must be a finite number > 0"),
    ({"viscous": (0.1,), "coulomb": (0.1,), "v_s": "1"}, r"JointFriction.v_s must be a finite number > 0, got '1' \(str\)"),
    ({"viscous": "a", "coulomb": (0.1,)}, "JointFriction.viscous must be a list of finite numbers, got 'a'"),
    ({"viscous": (0.1,), "coulomb": [None]}, r"JointFriction.coulomb must be a list of finite numbers, got \[None\]"),
])
def test_bad_joint_friction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        JointFriction(**kwargs)


def test_joint_friction_torque_formula():
    fr = JointFriction([0.7, 0.2], [0.3, 0.1], 0.05)
    qd = np.array([0.04, -1.3])
    np.testing.assert_allclose(fr.torque(qd), [0.7 * 0.04 + 0.3 * np.tanh(0.8), -0.2 * 1.3 - 0.1 * np.tanh(26.0)],
                               rtol=1e-15)
    assert fr.viscous == (0.7, 0.2) and isinstance(fr.viscous, tuple)


def test_plant_friction_wrong_length():
    with pytest.raises(ValueError, match="friction has 1 values per term, expected one per active joint"):
        Baxter(active=("e1", "w0"), friction=JointFriction((0.1,), (0.1,)))


def test_plant_friction_torque_and_coasting():
    fr = JointFriction((0.7, 0.7), (0.3, 0.1), 0.01)
    q0, qd0 = np.array([0.5, 0.1]), np.array([0.6, -0.8])
    qd_end, qd_first = {}, {}
    for name, friction in (("free", None), ("friction", fr)):
        plant = Baxter(active=("e1", "w0"), friction=friction)
        try:
            plant.reset(q0, qd0)
            if friction is None:
                np.testing.assert_array_equal(plant.friction_torque(), 0.0)
            else:
                qd = np.array([0.3, -0.02])
                f = np.array([0.7 * 0.3 + 0.3 * np.tanh(30.0), -0.7 * 0.02 - 0.1 * np.tanh(2.0)])
                np.testing.assert_allclose(plant.friction_torque(qd), f, rtol=1e-14)
                np.testing.assert_allclose(plant.friction_torque(), fr.torque(qd0), rtol=1e-14)
                M0 = plant.model.M(q0)
            model = plant.model
            for k in range(200):   # coast: the motors cancel gravity and Coriolis, nothing else
                M, C, G = model.terms(plant.q, plant.qd)
                plant.step(C @ plant.qd + G)
                if k == 0:
                    qd_first[name] = plant.qd.copy()
            qd_end[name] = plant.qd.copy()
        finally:
            plant.close()
    # without friction the velocity is kept; with it both joints slow down
    np.testing.assert_allclose(qd_end["free"], qd0, atol=2e-3)
    assert np.all(np.abs(qd_end["friction"]) < np.abs(qd_end["free"]) - 0.05)
    # the first step's difference is the friction's deceleration, M⁻¹ τ_f(q̇0) dt
    dqd = (qd_first["free"] - qd_first["friction"]) / 1e-3
    np.testing.assert_allclose(dqd, np.linalg.solve(M0, fr.torque(qd0)), rtol=1e-2)
