import numpy as np
import pytest
import sympy as sp

from admit_course.control.performance import (
    Funnel, FunnelError, desired_velocity, error_signs, funnel_bounds, inverse_transform, paper_inverse,
    paper_settling_time_bound, paper_transform, settling_time_bound, transform, transform_derivative,
)

F = Funnel(0.2, 0.03, 1.0, 5.0)


@pytest.mark.parametrize("kw, match", [
    (dict(rho0=0.2, rho_inf=0.2, p=1, sigma=5), "rho_inf must be < rho0"),
    (dict(rho0=0.2, rho_inf=0.3, p=1, sigma=5), "rho_inf must be < rho0"),
    (dict(rho0=0.2, rho_inf=0.0, p=1, sigma=5), "rho_inf must be > 0"),
    (dict(rho0=0.2, rho_inf=-0.1, p=1, sigma=5), "rho_inf must be > 0"),
    (dict(rho0=0.2, rho_inf=0.03, p=0, sigma=5), "p must be > 0"),
    (dict(rho0=0.2, rho_inf=0.03, p=1, sigma=0), "sigma must be > 0"),
    (dict(rho0=0.2, rho_inf=0.03, p=1, sigma=-1), "sigma must be > 0"),
    (dict(rho0=np.nan, rho_inf=0.03, p=1, sigma=5), "rho0 must be finite"),
])
def test_funnel_rejects_bad_parameters(kw, match):
    with pytest.raises(FunnelError, match=match):
        Funnel(**kw)
    assert issubclass(FunnelError, ValueError)


def test_rho_and_derivatives_match_sympy():
    t = sp.symbols("t")
    rho = (sp.Rational(2, 10) - sp.Rational(3, 100)) * sp.exp(-t) + sp.Rational(3, 100)  # eq. (26)
    for tv in (0.0, 0.7, 3.0):
        r, rd, rdd = F.derivatives(tv)
        np.testing.assert_allclose([r, rd, rdd], [float(rho.subs(t, tv)), float(rho.diff(t).subs(t, tv)),
                                                  float(rho.diff(t, 2).subs(t, tv))], rtol=1e-12)
    assert F.rho(0.0) == pytest.approx(0.2) and F.rho(50.0) == pytest.approx(0.03)


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_transform_and_inverse_are_inverse_and_zero_at_zero(s):
    sig = 5.0
    lo, hi = (-sig, 1.0) if s > 0 else (-1.0, sig)
    x = np.linspace(lo + 1e-6, hi - 1e-6, 2001)
    np.testing.assert_allclose(inverse_transform(transform(x, sig, s), sig, s), x, atol=1e-9)
    eta = np.linspace(-30, 30, 301)
    y = inverse_transform(eta, sig, s)
    assert np.all((y > lo) & (y < hi))                    # R maps onto the open domain (|η| <= 30)
    assert transform(0.0, sig, s) == pytest.approx(0.0)
    # derivative vs central finite differences
    xm = x[100:-100:50]
    h = 1e-6
    fd = (transform(xm + h, sig, s) - transform(xm - h, sig, s)) / (2 * h)
    np.testing.assert_allclose(transform_derivative(xm, sig, s), fd, rtol=1e-5)


def test_printed_transform_is_shifted_by_ln_sigma():
    sig = 5.0
    x = np.linspace(-0.9, 0.9, 7)
    np.testing.assert_allclose(paper_transform(x, sig, 1.0) - transform(x, sig, 1.0), np.log(sig))
    np.testing.assert_allclose(paper_transform(x, sig, -1.0) - transform(x, sig, -1.0), -np.log(sig))
    np.testing.assert_allclose(paper_inverse(paper_transform(x, sig, 1.0), sig, 1.0), x, atol=1e-12)
    # η = 0 with the printed P means x = (1 - σ)/2 = -2, not 0 (errata E5.1)
    assert paper_inverse(0.0, sig, 1.0) == pytest.approx((1 - sig) / 2)


def test_transform_rejects_outside_domain_and_bad_sign():
    with pytest.raises(FunnelError, match="outside the funnel domain"):
        transform(1.0, 5.0, 1.0)
    with pytest.raises(FunnelError, match="outside the funnel domain"):
        transform(-5.0, 5.0, 1.0)
    with pytest.raises(FunnelError, match="outside the funnel domain"):
        transform(np.nan, 5.0, 1.0)
    with pytest.raises(FunnelError, match="sign must contain only"):
        transform(0.1, 5.0, 0.0)


def test_inverse_transform_no_overflow():
    y = inverse_transform(np.array([-1e4, 1e4]), 5.0, 1.0)
    assert np.all(np.isfinite(y))
    np.testing.assert_allclose(y, [-5.0, 1.0])


def test_pdot_lower_bound_tight_constant():
    sig = 5.0
    x = np.linspace(-sig + 1e-6, 1 - 1e-6, 100001)
    m = transform_derivative(x, sig, 1.0).min()
    assert m == pytest.approx(4 / (1 + sig), rel=1e-6)  # >= 2/(1+σ) as the paper states


def test_bounds_and_signs():
    assert list(error_signs([-0.1, 0.0, 0.2])) == [-1.0, 1.0, 1.0]
    lo, hi = funnel_bounds(F, np.array([0.0, 100.0]), [1.0, -1.0])
    np.testing.assert_allclose(lo, [[-1.0, -0.2], [-0.15, -0.03]])
    np.testing.assert_allclose(hi, [[0.2, 1.0], [0.03, 0.15]])


def test_desired_velocity_eq31():
    # independent property of eq. (31): if q̇ = v^d, the normalised error x = e/ρ obeys
    # ẋ = (ė − (ρ̇/ρ) e)/ρ = −k1 η, with ė = v^d − q̇_d
    rng = np.random.default_rng(4)
    ev, qd_d, et, k = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), np.array([12.0, 1.0, 3.0])
    r, rd = F.derivatives(0.7)[:2]
    xd = ((desired_velocity(ev, qd_d, r, rd, et, k) - qd_d) - rd / r * ev) / r
    np.testing.assert_allclose(xd, -k * et, rtol=1e-12, atol=1e-14)


def test_settling_time_bound_numerically():
    ts = settling_time_bound(F)
    assert F.rho(ts) == pytest.approx(1.05 * F.rho_inf)
    assert F.rho(ts - 1e-3) > 1.05 * F.rho_inf
    assert paper_settling_time_bound(F) == pytest.approx(5 * np.log(0.17 / 0.0315))
    with pytest.raises(FunnelError, match="band must be > 0"):
        settling_time_bound(F, 0.0)


def test_funnel_near_option_flips_the_case_and_is_checked():
    e0 = [-0.1, 0.0, 0.2]
    assert list(F.signs(e0)) == [-1.0, 1.0, 1.0] and F.near == "initial"    # eq. (29) as printed
    Fo = Funnel(0.2, 0.03, 1.0, 5.0, near="opposite")
    assert list(Fo.signs(e0)) == [1.0, -1.0, -1.0]
    # e(0) = +0.1: printed case keeps e in (−σρ, ρ); "opposite" in (−ρ, σρ) (near bound on the overshoot side)
    lo, hi = funnel_bounds(Fo, 0.0, Fo.signs([0.1]))
    np.testing.assert_allclose([lo[0], hi[0]], [-0.2, 1.0])
    lo, hi = funnel_bounds(F, 0.0, F.signs([0.1]))
    np.testing.assert_allclose([lo[0], hi[0]], [-1.0, 0.2])
    with pytest.raises(FunnelError, match="near must be 'initial' or 'opposite'"):
        Funnel(0.2, 0.03, 1.0, 5.0, near="far")


@pytest.mark.parametrize("call, match", [
    (lambda: transform_derivative(1.0, 5.0, 1.0), "outside the funnel domain"),        # was 1/0 = inf
    (lambda: transform_derivative(-5.5, 5.0, 1.0), "outside the funnel domain"),       # was a negative P'
    (lambda: transform_derivative(np.nan, 5.0, 1.0), "outside the funnel domain"),
    (lambda: paper_transform(1.2, 5.0, 1.0), "outside the funnel domain"),             # was NaN
    (lambda: paper_transform(-1.2, 5.0, -1.0), "outside the funnel domain"),
    (lambda: transform(0.1, 0.0, 1.0), "sigma must be finite and > 0"),
    (lambda: transform(0.1, -2.0, 1.0), "sigma must be finite and > 0"),
    (lambda: inverse_transform(np.nan, 5.0, 1.0), "eta must not be NaN"),
    (lambda: inverse_transform(0.3, -1.0, 1.0), "sigma must be finite and > 0"),
    (lambda: paper_inverse([0.0, np.nan], 5.0, 1.0), "eta must not be NaN"),
    (lambda: desired_velocity(np.array([0.1]), np.array([0.0]), 0.0, -0.1, np.array([0.3]), 12.0), "rho must be finite and > 0"),
    (lambda: desired_velocity(np.array([0.1]), np.array([0.0]), np.nan, -0.1, np.array([0.3]), 12.0), "rho must be finite and > 0"),
])
def test_no_silent_nan_outside_the_domains(call, match):
    with pytest.raises(FunnelError, match=match):
        call()


def test_paper_inverse_has_its_limits_for_large_eta():
    np.testing.assert_allclose(paper_inverse(np.array([1e3, -1e3]), 5.0, 1.0), [1.0, -5.0])
    np.testing.assert_allclose(paper_inverse(np.array([1e3, -1e3]), 5.0, -1.0), [5.0, -1.0])
    eta = np.linspace(-5, 5, 11)
    E = np.exp(eta)
    np.testing.assert_allclose(paper_inverse(eta, 5.0, 1.0), (E - 5) / (1 + E), rtol=1e-13, atol=1e-15)   # eq. (27b)
    np.testing.assert_allclose(paper_inverse(eta, 5.0, -1.0), (5 * E - 1) / (1 + E), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("kw, match", [
    (dict(rho0="0.2", rho_inf=0.03, p=1, sigma=5), r"rho0 must be a number, got '0.2'"),
    (dict(rho0=0.2, rho_inf=None, p=1, sigma=5), r"rho_inf must be a number, got None"),
    (dict(rho0=0.2, rho_inf=0.03, p=True, sigma=5), r"p must be a number, got True"),
    (dict(rho0=0.2, rho_inf=0.03, p=1, sigma=[5]), r"sigma must be a number, got \[5\]"),
    (dict(rho0=0.2, rho_inf=0.03, p=1, sigma=5, near=1), r"near must be 'initial' or 'opposite', got 1"),
])
def test_funnel_rejects_what_is_not_a_number(kw, match):
    """Before: a string from a configuration gave a TypeError traceback."""
    with pytest.raises(FunnelError, match=match):
        Funnel(**kw)


def test_transform_rejects_a_string_sigma():
    with pytest.raises(FunnelError, match="sigma must be finite and > 0, got '5'"):
        transform(0.1, "5")
    with pytest.raises(FunnelError, match="sigma must be finite and > 0, got None"):
        inverse_transform(0.1, None)
    with pytest.raises(FunnelError, match="band must be a number"):
        settling_time_bound(F, "0.05")
