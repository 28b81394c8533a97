import numpy as np
import pytest

from admit_course.loop.metrics import (funnel_violations, overshoot_pct, overshoot_strict_pct, overshoot_time, rms,
                                       settling_time, steady_max_abs, tracking_metrics, violated_bound, weight_growth)
from admit_course.control.performance import Funnel

T = np.linspace(0, 10, 10001)


def test_overshoot_of_second_order_step_matches_formula():
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    # error of a unit step response: e = -exp(-ζωt)(cos ωd t + ζ/√(1-ζ²) sin ωd t), e(0) = -1
    e = -np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * T))
    expect = 100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert overshoot_pct(T, e)[0] == pytest.approx(expect, rel=1e-3)


def test_monotone_error_has_no_overshoot_and_settles_analytically():
    e = np.c_[0.1 * np.exp(-T), -0.2 * np.exp(-2 * T)]
    np.testing.assert_allclose(overshoot_pct(T, e), [0, 0])
    np.testing.assert_allclose(settling_time(T, e), [np.log(20), np.log(20) / 2], atol=2e-3)
    np.testing.assert_allclose(rms(T, np.ones((T.size, 1)) * 0.5), [0.5])
    np.testing.assert_allclose(steady_max_abs(T, e, 5.0), [0.1 * np.exp(-5), 0.2 * np.exp(-10)])


def test_never_settling_and_zero_initial_error_are_nan():
    e = np.c_[0.1 * np.cos(T), np.sin(T)]
    st = settling_time(T, e)
    assert np.isnan(st[0]) and np.isnan(st[1])
    assert np.isnan(overshoot_pct(T, e)[1])


def test_funnel_violations_counted():
    f = Funnel(0.2, 0.03, 1.0, 5.0)
    e = np.c_[0.1 * np.exp(-T), np.full(T.size, 0.05)]
    v = funnel_violations(T, e, f)
    rho = f.rho(T)
    assert v[0] == 0 and v[1] == np.sum(0.05 >= rho)


def test_tracking_metrics_json_ready_and_bad_input():
    f = Funnel(0.2, 0.03, 1.0, 5.0)
    e = np.c_[0.1 * np.exp(-T), np.sin(T)]
    m = tracking_metrics(T, e, f, tau=np.ones((T.size, 2)), weight_norm=np.ones((T.size, 2)))
    assert m["settling_time_s"][1] is None and m["max_abs_torque_nm"] == [1.0, 1.0]
    with pytest.raises(ValueError, match="same N"):
        rms(T, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        rms(T, np.full(T.size, np.nan))
    with pytest.raises(ValueError, match="no samples with t >= t_steady"):
        steady_max_abs(T, e, 20.0)
    with pytest.raises(ValueError, match="band must be > 0"):
        settling_time(T, e, 0)


def test_funnel_violations_use_the_funnels_own_case():
    # e(0) = +0.1 then an overshoot to −0.05 at t >= 5 s (ρ(5) ≈ 0.031): outside (−ρ, σρ) only
    e = np.where(T < 5, 0.1 * np.exp(-T), -0.05)[:, None]
    printed, opposite = Funnel(0.2, 0.03, 1.0, 5.0), Funnel(0.2, 0.03, 1.0, 5.0, near="opposite")
    assert funnel_violations(T, e, printed)[0] == 0
    rho = opposite.rho(T)
    assert funnel_violations(T, e, opposite)[0] == np.sum((T >= 5) & (-0.05 <= -rho)) > 0


def test_overshoot_time_and_zero_crossings():
    from admit_course.loop.metrics import overshoot_time, zero_crossings
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    e = -np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * T))
    assert overshoot_time(T, e)[0] == pytest.approx(np.pi / wd, abs=2e-3)   # first peak of a step response
    # e crosses zero at ωd t = π − atan(√(1−ζ²)/ζ) + kπ: count them on [0, 10]
    t0 = (np.pi - np.arctan(np.sqrt(1 - zeta**2) / zeta)) / wd
    assert zero_crossings(T, e)[0] == int(np.floor((10 - t0) / (np.pi / wd))) + 1
    mono = np.c_[0.1 * np.exp(-T), np.r_[0.0, np.ones(T.size - 1)]]
    assert np.isnan(overshoot_time(T, mono)).all() and list(zero_crossings(T, mono)) == [0, 0]
    assert zero_crossings(T, np.sin(T)[:, None], t_from=5.0)[0] == 2            # 2π and 3π in [5, 10]


def _step_error(zeta=0.3, wn=4.0):
    wd = wn * np.sqrt(1 - zeta**2)
    return -np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * T)), wd


@pytest.mark.parametrize("zeta, expect_pct", [(0.75, 2.84), (0.7, 4.60)])
def test_small_overshoot_of_a_damped_response_reads_as_it_is(zeta, expect_pct):
    # a damped second-order response whose overshoot (2.84 %, 4.60 %) lies inside the 5 % settling band:
    # it peaks after settling, and the overshoot is still the classic 100 exp(-pi zeta / sqrt(1 - zeta^2))
    e, wd = _step_error(zeta)
    exact = 100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert round(exact, 2) == expect_pct
    assert settling_time(T, e)[0] < np.pi / wd                      # settled before its peak
    assert overshoot_pct(T, e)[0] == pytest.approx(exact, rel=1e-4)
    assert overshoot_pct(T, -e)[0] == pytest.approx(exact, rel=1e-4)   # either sign of e(0)
    assert overshoot_time(T, e)[0] == pytest.approx(np.pi / wd, abs=2e-3)
    m = tracking_metrics(T, e[:, None], Funnel(0.2, 0.03, 1.0, 5.0))
    assert m["overshoot_pct"][0] == pytest.approx(exact, rel=1e-4)
    assert overshoot_strict_pct is overshoot_pct                    # one overshoot (the name exercise 08 calls)


def test_ripple_after_settling_counts_in_the_overshoot_and_in_the_steady_error():
    # e(0) = -0.1, monotone decay (settles at ln(20)/2 s), then from t = 3 s a ripple of 2 % of |e(0)|
    w = 2.2 * np.pi
    e = np.where(T < 3, -0.1 * np.exp(-2 * T), 0.002 * np.sin(w * (T - 3)))[:, None]
    ts = settling_time(T, e)[0]
    assert ts == pytest.approx(np.log(20) / 2, abs=1e-3)
    assert overshoot_pct(T, e)[0] == pytest.approx(2.0, rel=1e-5)
    tp = overshoot_time(T, e)[0]                                 # the peak: a crest of the ripple
    assert tp > 3 and np.sin(w * (tp - 3)) == pytest.approx(1.0, abs=1e-5)
    m = tracking_metrics(T, e, Funnel(0.2, 0.03, 1.0, 5.0), t_steady=5.0)
    assert m["overshoot_pct"][0] == pytest.approx(2.0, rel=1e-5)
    assert m["steady_max_abs_error_rad"][0] == pytest.approx(0.002, rel=1e-5)   # the ripple on its own
    # one crossing at t = 3 s, then one per half period of the ripple: ω(t − 3) = kπ, k = 1..15 on (3, 10]
    assert m["zero_crossings"] == [16] and m["zero_crossings_after_settling"] == [16]


def test_never_crossing_is_zero_never_settling_uses_the_whole_run_and_zero_initial_error_is_nan():
    # e(0) = -0.1, then from t = 5 s a constant +0.008 (8 % of |e(0)|, outside the 5 % band): never settles
    e = np.c_[np.where(T < 5, -0.1 * np.exp(-2 * T), 0.008), 0.1 * np.cos(np.pi * T / 2), np.sin(T),
              -0.1 * np.exp(-T)]
    st = settling_time(T, e)
    assert np.isnan(st[:3]).all()
    np.testing.assert_allclose(overshoot_pct(T, e)[:2], [8.0, 100.0], rtol=1e-12)
    assert np.isnan(overshoot_pct(T, e)[2]) and overshoot_pct(T, e)[3] == 0.0
    m = tracking_metrics(T, e, Funnel(0.2, 0.03, 1.0, 5.0), t_steady=5.0)
    assert m["overshoot_pct"][2] is None and m["overshoot_pct"][3] == 0.0
    assert m["zero_crossings_after_settling"][:3] == [None, None, None]


def test_violated_bound_names_the_near_or_the_far_bound():
    f = Funnel(0.2, 0.03, 1.0, 5.0, near="opposite")
    rho = f.rho(T)
    # e(0) < 0: s = +1 (opposite), bounds (-sigma rho, rho): near bound +rho, far bound -sigma rho
    e = np.c_[np.where(T < 5, -0.1 * np.exp(-T), 0.04),            # crosses +rho after 5 s: near
              np.where(T < 5, -0.1 * np.exp(-T), -0.2),            # below -5 rho: far
              -0.1 * np.exp(-T)]                                   # inside
    assert violated_bound(T, e, f) == ["rho", "sigma*rho", None]
    assert funnel_violations(T, e, f)[0] == np.sum((T >= 5) & (0.04 >= rho))
    m = tracking_metrics(T, e, f, t_steady=5.0)
    assert m["violated_bound"] == ["rho", "sigma*rho", None]


def test_weight_growth_over_the_last_quarter():
    t = np.linspace(0.0, 20.0, 2001)
    settled = 2.0 * (1 - np.exp(-t))                 # levelled off long before 15 s
    drifting = 0.1 * t                               # grows by 5/15 of its value over [15, 20]
    falling = np.exp(-t / 10)
    g = weight_growth(t, np.c_[settled, drifting, falling, np.zeros_like(t)])
    assert g[0] == pytest.approx((settled[-1] - settled[1500]) / settled[1500], rel=1e-9) and g[0] < 1e-6
    assert g[1] == pytest.approx(5 / 15, rel=1e-9)
    assert g[2] == 0.0 and g[3] == 0.0
    assert weight_growth(t, np.r_[np.zeros(1600), np.ones(401)])[0] == np.inf   # from exactly 0
    with pytest.raises(ValueError, match="last must be a fraction"):
        weight_growth(t, drifting, last=1.0)
    with pytest.raises(ValueError, match="N >= 2"):
        weight_growth(t[:1], drifting[:1])
