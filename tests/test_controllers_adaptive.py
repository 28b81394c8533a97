import warnings
import numpy as np
import pytest

from admit_course.control import law
from admit_course.control.adaptive import BACKENDS, AdaptiveNN, NNGains, PrescribedPerformanceNN, default_bases
from admit_course.control.pid import IndependentJointPID
from admit_course.control.performance import Funnel, FunnelError, FunnelExit
from admit_course.control.rbfnn import RBFBasis

F = Funnel(0.2, 0.03, 1.0, 5.0)
BM, BC, BG = default_bases([-0.1, -0.7], [0.9, 0.7], 1.0, nodes_q=3, nodes_qd=2)


def proposed(**kw):
    return PrescribedPerformanceNN([12, 1], [15, 1], BM, BC, BG, F, kw.pop("gains", NNGains()), **kw)


@pytest.mark.parametrize("make, match", [
    (lambda: PrescribedPerformanceNN([12, 1], [0.5, 1], BM, BC, BG, F), r"k2 must be > 1/2"),
    (lambda: PrescribedPerformanceNN([12, 1], 0.2, BM, BC, BG, F), r"k2 must be > 1/2"),
    (lambda: PrescribedPerformanceNN([0, 1], 15, BM, BC, BG, F), r"k1 must be > 0"),
    (lambda: NNGains(theta_G=0.0), r"theta_G \(Theta\) must be > 0"),
    (lambda: NNGains(theta_M=[1.0, -1.0]), r"theta_M \(Theta\) must be > 0"),
    (lambda: NNGains(gamma_C=0.0), r"gamma_C \(gamma\) must be > 0"),
    (lambda: NNGains(gamma_M=-1.0), r"gamma_M \(gamma\) must be > 0"),
    (lambda: NNGains(theta_G="20"), r"theta_G \(Theta\) must be a number > 0, got '20' \(str\)"),
    (lambda: NNGains(theta_C=[1.0, "a"]), r"theta_C \(Theta\) must be numbers > 0, got \[1.0, 'a'\]"),
    (lambda: PrescribedPerformanceNN(12, 15, BM, BM, BG, F), r"basis_C must take a 4-D input"),
    (lambda: PrescribedPerformanceNN(12, 15, BM, BC, BG, F, on_exit="ignore"), r"on_exit must be"),
    (lambda: PrescribedPerformanceNN(12, 15, BM, BC, BG, F, NNGains(theta_M=[1, 2, 3])), r"theta_M must be a scalar or shape \(2,\)"),
    (lambda: default_bases([0, 0], [1, 1], 0.0), r"qd_max must be finite and > 0"),
    (lambda: default_bases([0, 0], [1, 1], [1.0, -1.0]), r"qd_max must be finite and > 0"),
    (lambda: default_bases([0, 0], [0, 1], 1.0), r"q_high must be > q_low on every joint for 5 nodes per axis"),
    (lambda: default_bases([0, 0], [1, 1], 1.0, nodes_q=1.5), r"nodes_q must be an integer >= 1, got 1.5"),
    (lambda: default_bases([0, 0], [1, 1], 1.0, nodes_qd="3"), r"nodes_qd must be an integer >= 1, got '3' \(str\)"),
    (lambda: proposed(tau_ext_hat=lambda: np.zeros(3))(0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2),
                                                       np.zeros(2)), r"tau_ext_hat\(\) must return shape \(2,\)"),
    (lambda: IndependentJointPID(0, 1, 1), r"kp must be finite and > 0"),
    (lambda: IndependentJointPID(1, -1, 1), r"ki must be finite and >= 0"),
])
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_initial_error_outside_funnel_is_rejected():
    c = proposed()
    z = np.zeros(2)
    with pytest.raises(FunnelError, match="initial error .* outside the funnel"):
        c(0.0, np.array([0.25, 0.0]), z, z, z, z)
    c = proposed()
    with pytest.raises(FunnelError, match="outside the funnel"):
        c(0.0, np.array([0.0, -0.2]), z, z, z, z)


def test_initial_error_bound_with_the_near_bound_on_the_overshoot_side():
    fo = Funnel(0.2, 0.03, 1.0, 5.0, near="opposite")
    z = np.zeros(2)
    c = PrescribedPerformanceNN([12, 1], [15, 1], BM, BC, BG, fo)
    c(0.0, np.array([0.25, -0.9]), z, z, z, z)              # |e(0)| < σρ0 = 1.0 is inside
    assert list(c.sign) == [-1.0, 1.0] and np.all(np.isfinite(c.signals()["eta"]))
    c = PrescribedPerformanceNN([12, 1], [15, 1], BM, BC, BG, fo)
    with pytest.raises(FunnelError, match=r"initial error .* must be < sigma\*rho\(0\)=1"):
        c(0.0, np.array([0.0, 1.0]), z, z, z, z)


@pytest.mark.parametrize("backend", BACKENDS)
def test_funnel_exit_clip_is_finite_and_flagged_raise_raises(backend):
    z = np.zeros(2)
    c = proposed(backend=backend)
    c(0.0, np.array([0.1, -0.1]), z, z, z, z)
    tau = c(5.0, np.array([0.5, -3.0]), z, z, z, z)       # far outside ρ(5) ≈ 0.031
    assert np.all(np.isfinite(tau)) and c.exit_count == 1
    sig = c.signals()
    assert list(sig["outside"]) == [1.0, 1.0] and np.all(np.isfinite(sig["eta"]))
    assert np.all(np.isfinite(c.W_M)) and np.all(np.isfinite(c.W_C)) and np.all(np.isfinite(c.W_G))
    c = proposed(on_exit="raise", backend=backend)
    c(0.0, np.array([0.1, -0.1]), z, z, z, z)
    with pytest.raises(FunnelExit, match="left the funnel"):
        c(5.0, np.array([0.5, 0.0]), z, z, z, z)


def test_vdot_matches_finite_differences_of_vd():
    """v̇^d computed analytically from (q, q̇) equals d/dt of v^d along a smooth motion."""
    qf = lambda t: np.array([0.05 * np.cos(t), 0.1 + 0.02 * t])            # noqa: E731
    qdf = lambda t: np.array([-0.05 * np.sin(t), 0.02])                     # noqa: E731
    rf = lambda t: (np.array([0.3 * t, np.sin(t)]), np.array([0.3, np.cos(t)]), np.array([0.0, -np.sin(t)]))  # noqa: E731
    for cls in (proposed, lambda: AdaptiveNN([12, 1], [15, 1], BM, BC, BG)):
        c = cls()
        q_r, qd_r, qdd_r = rf(0.0)
        c(0.0, qf(0.0), qdf(0.0), q_r, qd_r, qdd_r)
        t, h = 0.4, 1e-5
        vals = []
        for tt in (t - h, t + h, t):
            c(tt, qf(tt), qdf(tt), *rf(tt))
            vals.append(c.last["v_d"].copy())
        np.testing.assert_allclose(c.last["vdot_d"], (vals[1] - vals[0]) / (2 * h), rtol=1e-5, atol=1e-7)


def test_zero_weights_torque_and_update_signs_cancel_lyapunov_terms():
    """τ = −k2 e_v − Ṗη/ρ at Ŵ = 0 (eq. 35 corrected), and the update (eq. 40 corrected)
    cancels the e_vᵀ W̃ᵀ S term of V̇ (eq. 42): −e_vᵀW̃ᵀs − tr(W̃ᵀΘ⁻¹Ŵ̇) = 0 up to the γ term."""
    g = NNGains(theta_M=2.0, theta_C=3.0, theta_G=[5.0, 7.0], gamma_M=1e-3, gamma_C=1e-3, gamma_G=1e-3)
    c = proposed(gains=g)
    q, qd = np.array([0.05, 0.12]), np.array([0.3, -0.2])
    q_r, qd_r, qdd_r = np.array([0.0, 0.1]), np.array([0.1, 0.0]), np.array([0.0, 0.5])
    tau = c(0.0, q, qd, q_r, qd_r, qdd_r)
    L = c.last
    np.testing.assert_allclose(tau, -c.k2 * L["e_v"] - L["Pd"] * L["eta"] / L["rho"])
    Wdot_G = c.W_G / c.dt                       # from Ŵ(0) = 0, the leak term is zero
    rng = np.random.default_rng(0)
    Wt = rng.normal(size=c.W_G.shape)
    sG = BG(q)
    theta = np.array([5.0, 7.0])
    lhs = -L["e_v"] @ (Wt.T @ sG) - np.trace(Wt.T @ (Wdot_G / theta))   # Θ acts per column
    assert abs(lhs) < 1e-9
    Wt = rng.normal(size=c.W_M.shape)
    Z_M = law.regressors(L["v_d"], L["vdot_d"], *law.node_vectors(q, qd, BM, BC, BG))[0]   # v̇^d ⊗ s_M
    lhs = -L["e_v"] @ (Wt.T @ Z_M) - np.trace(Wt.T @ (c.W_M / c.dt / 2.0))
    assert abs(lhs) < 1e-9


@pytest.mark.parametrize("backend", BACKENDS)
def test_sigma_modification_leaks_weights_to_zero(backend):
    c = AdaptiveNN(12, 15, BM, BC, BG, NNGains(gamma_G=1.0, theta_G=10.0), backend=backend)
    c.W_G[:] = 1.0
    z = np.zeros(2)
    q = np.array([0.1, 0.1])
    for k in range(10):
        c(k * 1e-3, q, z, q, z, z)             # e = e_v = 0: only the leak acts
    np.testing.assert_allclose(c.W_G, (1 - 1e-3 * 10.0) ** 10)


def test_pid_law_and_antiwindup():
    c = IndependentJointPID([10, 2], [5, 0], [1, 0.5], dt=0.01, integral_limit=0.05)
    z = np.zeros(2)
    tau = c(0.0, np.array([0.1, -0.2]), np.array([0.3, 0.0]), z, z, z)
    np.testing.assert_allclose(tau, [-10 * 0.1 - 0.3, 2 * 0.2])
    for _ in range(100):
        c(0.0, np.array([0.1, -0.2]), z, z, z, z)
    np.testing.assert_allclose(c.integral, [0.05, -0.05])


def test_set_weights_checks_shapes_and_writes_views():
    c = proposed()
    c.set_weights(W_G=np.ones(c.W_G.shape))
    assert np.all(c.W_G == 1.0) and np.all(c.W[-c.W_G.shape[0]:] == 1.0)
    with pytest.raises(ValueError, match="Incompatible dimensions of W_M"):
        c.set_weights(W_M=np.zeros((3, 2)))


def test_closed_loop_funnel_exit_under_saturation_is_safe():
    """With a payload too heavy for the wrist's 15 N m the error must leave the funnel: the
    controller flags it, keeps finite torques and weights (no log of a negative number, no
    NaN), and the runner completes."""
    from admit_course.robot.baxter import Baxter, Payload
    from admit_course.teleop.reference import SinusoidReference
    from admit_course.loop.simulate import simulate

    plant = Baxter(payload=Payload(6.0, "right_gripper", (0.0, 0.0, 0.05)))
    try:
        c = PrescribedPerformanceNN([12, 1], [15, 1], BM, BC, BG, F, dt=plant.dt)
        ref = SinusoidReference(offset=[0.0, 0.1], amplitude=[0.0, 0.0], period=[1.0, 1.0])
        res = simulate(plant, c, ref, 0.6, q0=[0.0, 0.1])
    finally:
        plant.close()
    assert c.exit_count > 0 and res["outside"][:, 1].max() == 1.0
    for key in ("tau", "eta", "weight_norm"):
        assert np.all(np.isfinite(res[key]))
    assert np.all(res["clipped"][:, 1][res["outside"][:, 1] > 0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_observer_estimate_enters_the_torque(backend):
    c = proposed(tau_ext_hat=lambda: np.array([1.5, -0.5]), backend=backend)
    c0 = proposed(backend=backend)
    q, z = np.array([0.05, 0.12]), np.zeros(2)
    q_r = np.array([0.0, 0.1])
    np.testing.assert_allclose(c(0.0, q, z, q_r, z, z) - c0(0.0, q, z, q_r, z, z), [1.5, -0.5])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("bad", ["q", "qd", "qdd_r", "tau_ext"])
@pytest.mark.parametrize("kind", ["proposed", "no_transformation"])
def test_non_finite_input_is_a_clear_error_and_leaves_the_weights(kind, bad, backend):
    hat = (lambda: np.array([np.nan, 0.0])) if bad == "tau_ext" else None
    c = (proposed(tau_ext_hat=hat, backend=backend) if kind == "proposed"
         else AdaptiveNN([12, 1], [15, 1], BM, BC, BG, tau_ext_hat=hat, backend=backend))
    z = np.zeros(2)
    good = (np.array([0.05, 0.1]), np.array([0.1, 0.0]), z, z, z)
    if bad != "tau_ext":
        c.tau_ext_hat = None
        c(0.0, *good)
    W0 = c.W.copy()
    args = {"q": good[0], "qd": good[1], "qdd_r": z}
    args[bad if bad != "tau_ext" else "q"] = np.array([0.05, np.nan]) if bad != "tau_ext" else good[0]
    with pytest.raises(ValueError, match="non-finite"):
        c(0.001, args["q"], args["qd"], z, z, args["qdd_r"])
    np.testing.assert_array_equal(c.W, W0)
    assert c.exit_count == 0


def _scattered(b, seed):
    """The same nodes, no longer a grid (jittered centres, own widths): the general feature path."""
    rng = np.random.default_rng(seed)
    return RBFBasis(b.centres + 0.01 * rng.normal(size=b.centres.shape), b.widths * rng.uniform(0.9, 1.1, b.size))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("grid", [True, False], ids=["grid", "scattered"])
@pytest.mark.parametrize("kind", ["proposed", "no_transformation"])
def test_torque_and_weight_update_with_nonzero_weights_against_the_law(kind, grid, backend):
    """Eq. (35) and eq. (40) (corrected) with random Ŵ: the controller's step (either backend,
    in-place transposed storage, factorised features on grids (``grid``) or the general path
    (``scattered``)) gives what :func:`law.law_step` gives (itself checked independently in
    tests/test_control_law.py)."""
    bM, bC = (BM, BC) if grid else (_scattered(BM, 1), _scattered(BC, 2))
    bG = bM
    g = NNGains(theta_M=[2.0, 0.5], theta_C=3.0, theta_G=[5.0, 7.0], gamma_M=0.1, gamma_C=0.2, gamma_G=0.3)
    c = (PrescribedPerformanceNN([12, 1], [15, 1], bM, bC, bG, F, g, backend=backend) if kind == "proposed"
         else AdaptiveNN([12, 1], [15, 1], bM, bC, bG, g, backend=backend))
    assert c.factorised == grid
    rng = np.random.default_rng(5)
    W = {k: rng.normal(size=getattr(c, f"W_{k}").shape) for k in "MCG"}
    c.set_weights(W_M=W["M"], W_C=W["C"], W_G=W["G"])
    q, qd = np.array([0.05, 0.12]), np.array([0.3, -0.2])
    q_r, qd_r, qdd_r = np.array([0.0, 0.1]), np.array([0.1, 0.0]), np.array([0.0, 0.5])
    tau = c(0.0, q, qd, q_r, qd_r, qdd_r)
    L = c.last
    s = law.law_step(0.0, q, qd, q_r, qd_r, qdd_r, W["M"], W["C"], W["G"], k1=c.k1, k2=c.k2, basis_M=bM, basis_C=bC,
                     basis_G=bG, gains=g, dt=c.dt, funnel=F if kind == "proposed" else None, sign=c.sign)
    np.testing.assert_allclose(tau, s.tau, rtol=1e-12)
    for k in ("e_v", "v_d", "vdot_d", "cross"):
        np.testing.assert_allclose(L[k], getattr(s, k), rtol=1e-12, atol=1e-15, err_msg=k)
    if kind == "proposed":
        np.testing.assert_allclose([L["rho"], *L["eta"], *L["Pd"]], [s.rho, *s.eta, *s.Pd], rtol=1e-12)
    np.testing.assert_allclose(L["e_v"], qd - L["v_d"], rtol=1e-12)
    for k in "MCG":
        np.testing.assert_allclose(getattr(c, f"W_{k}"), getattr(s, f"W_{k}"), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(c.weight_norms(), np.sqrt(sum((getattr(c, f"W_{k}") ** 2).sum(0) for k in "MCG")))


def test_separate_gravity_basis_enters_the_torque():
    bG = default_bases([-0.2, -0.5], [1.0, 0.5], 1.0, nodes_q=4)[0]     # not the same object as BM
    c = PrescribedPerformanceNN([12, 1], [15, 1], BM, BC, bG, F)
    WG = np.random.default_rng(6).normal(size=c.W_G.shape)
    c.set_weights(W_G=WG)
    q, z = np.array([0.05, 0.12]), np.zeros(2)
    tau = c(0.0, q, z, np.array([0.0, 0.1]), z, z)
    L = c.last
    np.testing.assert_allclose(tau, -c.k2 * L["e_v"] + WG.T @ bG(q) - L["Pd"] * L["eta"] / L["rho"], rtol=1e-12)


def test_a_gain_that_makes_the_euler_step_of_the_weight_law_unstable_is_refused():
    """Ŵ ← Ŵ(1 − dtΘγ) − dtΘ S e_vᵀ: for dtΘγ >= 2 the σ-leak amplifies the weights every step."""
    with pytest.raises(ValueError, match=r"gains.theta_G = 1000000000000.0 with gamma_G = 0.01 at dt = 0.001 s: "
                                         r"dt\*theta\*gamma = 1e\+07 >= 2"):
        proposed(gains=NNGains(theta_G=1e12))
    with pytest.raises(ValueError, match=r"gains.theta_M = \[1.0e\+00 2.1e\+05\] .* dt\*theta\*gamma = 2.1 >= 2"):
        proposed(gains=NNGains(theta_M=[1.0, 2.1e5]))
    proposed(gains=NNGains(theta_G=1.9e5))     # dtΘγ = 1.9: a leak factor of −0.9, still contracting


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_overflow_from_finite_inputs_blames_the_weights_not_the_inputs(backend):
    """Finite inputs whose torque overflows (weights grown to 1e308) are not called non-finite."""
    c = proposed(backend=backend)
    z = np.zeros(2)
    c(0.0, np.array([0.05, 0.0]), z, z, z, z)
    c.set_weights(W_G=np.full(c.W_G.shape, 1e308))
    with pytest.raises(ValueError, match=r"the control step overflowed at t=0.001 with finite inputs .* weight norms "
                                         r"W_M=\S+, W_C=\S+, W_G=inf: the inputs are too large or the weights diverged") as ex:
        c(0.001, np.array([0.05, 0.0]), z, z, z, z)
    assert "non-finite input" not in str(ex.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_inputs_of_a_control_step_are_named(backend):
    """A scalar or a wrong-length q is refused (not broadcast), and t = NaN is named, the same for both backends."""
    c = proposed(backend=backend)
    z = np.zeros(2)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\), got \(\)"):
        c(0.0, 0.1, z, z, z, z)
    with pytest.raises(ValueError, match=r"q_r must have shape \(2,\), got \(3,\)"):
        c(0.0, z, z, np.zeros(3), z, z)
    with pytest.raises(ValueError, match=r"^t must be a finite time, got nan$"):
        c(float("nan"), np.array([0.05, 0.0]), z, z, z, z)
    c(0.0, np.array([0.05, 0.0]), z, z, z, z)        # a valid step still works
    with pytest.raises(ValueError, match=r"W_G contains non-finite values"):
        c.set_weights(W_G=np.full(c.W_G.shape, np.nan))
    assert np.all(np.isfinite(c.W_G))


@pytest.mark.parametrize("make, match", [
    (lambda: PrescribedPerformanceNN("12", 15, BM, BC, BG, F), r"k1 must be a finite number, got '12' \(str\)"),
    (lambda: PrescribedPerformanceNN([12, 1, 1], 15, BM, BC, BG, F), r"k1 must have shape \(2,\), got \(3,\)"),
    (lambda: PrescribedPerformanceNN(12, 15, None, BC, BG, F), r"basis_M must be an RBFBasis, got NoneType"),
    (lambda: PrescribedPerformanceNN(12, 15, BM, BC, BG, F, dt="0.001"), r"dt must be a finite number > 0, got '0.001' \(str\)"),
    (lambda: default_bases([0, 0], [1, 1], [1.0, 1.0, 1.0]), r"qd_max must have shape \(2,\), got \(3,\)"),
    (lambda: IndependentJointPID("a", 1, 1), r"kp must be a finite number, got 'a' \(str\)"),
    (lambda: IndependentJointPID([1, 2, 3], 1, 1), r"kp must have shape \(2,\), got \(3,\)"),
    (lambda: IndependentJointPID(1, 1, 1, dt="0.001"), r"dt must be a finite number > 0, got '0.001' \(str\)"),
    (lambda: IndependentJointPID(1, 1, 1, integral_limit=None), r"integral_limit must be a finite number > 0, got None"),
])
def test_bad_arguments_are_named(make, match):
    with pytest.raises((ValueError, TypeError), match=match):
        make()


def test_pid_refuses_a_nan_that_would_stay_in_its_integral():
    p = IndependentJointPID(100, 1, 10)
    z = np.zeros(2)
    with pytest.raises(ValueError, match=r"q contains non-finite values"):
        p(0.0, np.array([np.nan, 0.0]), z, z, z, z)
    assert np.all(np.isfinite(p(0.001, np.array([0.1, 0.0]), z, z, z, z))) and np.all(np.isfinite(p.integral))
    with pytest.raises(ValueError, match=r"q must have shape \(2,\), got \(1,\)"):
        p(0.0, [0.1], z, z, z, z)


def test_the_funnel_is_defined_for_finite_times_from_zero():
    with pytest.raises(FunnelError, match=r"t must be finite times >= 0 s"):
        F.rho(float("nan"))
    with pytest.raises(FunnelError, match=r"t must be finite times >= 0 s"):
        F.rho(-1e4)
    with pytest.raises(FunnelError, match=r"t must be a time in s \(a number\), got '1'"):
        F.derivatives("1")
    assert F.derivatives(0.0)[0] == pytest.approx(0.2) and F.rho([0.0, 1e9])[1] == pytest.approx(0.03)


@pytest.mark.parametrize("kw, match", [
    (dict(q_low=[1.0, 0.0], q_high=[0.0, 1.0], nodes_q=1),
     r"q_high must be >= q_low on every joint \(the bounds are reversed on joint 0: q_low = 1, q_high = 0 rad\)"),
    (dict(q_low=[1.0, 0.0], q_high=[0.0, 1.0]), r"bounds are reversed on joint 0"),
    (dict(q_low=[-1e308, 0.0], q_high=[1e308, 1.0]), r"q_high - q_low must be a finite float64 on every joint"),
    (dict(qd_max=1e308), r"2 qd_max must be a finite float64 on every joint"),
    (dict(q_high=[1e-300, 1.0]), r"s_M's nodes on the q axis of joint 0 are 2.5e-301 apart for its width 0.25 "
                                 r"\(spacing/width < 1e-08\): their features are equal in float64"),
    (dict(q_low=[1.0, 0.0], q_high=[1.0 + 2.3e-16, 1.0]), r"s_M's nodes on the q axis of joint 0 .*\(identical nodes\)"),
    (dict(qd_max=1e-300), r"s_C's nodes on the qd axis of joint 0 are 1e-300 apart"),
    (dict(q_low=[1e12, 0.0], q_high=[1e12 + 1e-4, 1.0]),
     r"the 5 nodes of the q axis of joint 0 on \[1000000000000, 1000000000000.0001\] repeat in float64"),
    (dict(width_scale=1e308), r"s_M's nodes .* for its width 2.5e\+307 .* width_scale"),
    (dict(width_scale=1e-320), r"width_scale = 9.99989e-321 gives s_M the width .* not a usable float64"),
    (dict(width_scale=1e-160), r"width_scale = 1e-160 gives s_M the width 2.5e-161"),
    (dict(q_low=[], q_high=[]), r"q_low must be a list of numbers \(rad\), one per joint, got shape \(0,\)"),
    (dict(q_low=["a", 0.0]), r"q_low must be a list of numbers \(rad\), one per joint, got \['a', 0.0\]"),
    (dict(q_low=[0.0] * 4, q_high=[1.0] * 4, nodes_q=20, nodes_qd=20),
     r"nodes_q = 20, nodes_qd = 20 on 4 joints lay 20\^4 x 20\^4 = 2.56e\+10 centres in the C network, more than 200,000"),
])
def test_degenerate_grids_are_refused_naming_the_argument(kw, match):
    """Each of these either raised a message naming no argument of default_bases ("RBFBasis centres
    and widths must be finite", "need at least one array to stack", a 191 GiB MemoryError) or was
    accepted with nodes whose features are equal in float64 (a rank-deficient network)."""
    args = dict(q_low=[0.0, 0.0], q_high=[1.0, 1.0], qd_max=1.0)
    args.update(kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # and no RuntimeWarning of an overflow on the way
        with pytest.raises(ValueError, match=match):
            default_bases(**args)


def test_one_node_per_axis_is_a_documented_grid():
    """One node per axis: its centre is the middle of the interval (equal bounds allowed); with one
    node on every axis there is no spacing and the width is width_scale itself."""
    sM, sC, sG = default_bases([0.0, 0.2], [1.0, 0.2], 1.0, nodes_q=1, nodes_qd=1, width_scale=0.7)
    np.testing.assert_array_equal(sM.centres, [[0.5, 0.2]])
    np.testing.assert_array_equal(sC.centres, [[0.5, 0.2, 0.0, 0.0]])
    assert sM.widths[0] == sC.widths[0] == 0.7 and sG is sM
    sM, sC, _ = default_bases([0.0, 0.2], [1.0, 0.2], 1.0, nodes_q=1, nodes_qd=3)
    assert sM.widths[0] == 1.0 and sC.widths[0] == 1.0 and sC.size == 9    # s_C's width: the q-dot spacing, 1 rad/s
    with pytest.raises(ValueError, match=r"q_high must be > q_low on every joint for 2 nodes per axis"):
        default_bases([0.0, 0.2], [1.0, 0.2], 1.0, nodes_q=2)


@pytest.mark.parametrize("with_estimate", [False, True])
def test_the_one_call_step_equals_the_written_inputs_step(with_estimate):
    """The compiled step that writes its own inputs (float64 arrays, a float t) gives the torques,
    signals and weights of the step that takes them written by NumPy (here forced by a t that is a
    numpy float, and by lists), bit for bit."""
    rng = np.random.default_rng(3)
    steps = [(float(k * 1e-3), *(rng.standard_normal(2) * s for s in (0.02, 0.3, 0.02, 0.3, 2.0, 1.0)))
             for k in range(300)]
    out = {}
    for how in ("one call", "written"):
        now = [None]                                   # the estimate of the step (read as often as wanted)
        ctl = proposed(tau_ext_hat=(lambda: now[0]) if with_estimate else None)
        rows = []
        for t, q, qd, q_r, qd_r, qdd_r, hat in steps:
            now[0] = hat
            if how == "written":
                t, q_r = np.float64(t), list(q_r)
            tau = ctl(t, q, qd, q_r, qd_r, qdd_r)
            rows.append(np.concatenate([tau, *ctl.signals().values(), ctl.W.ravel()]))
        out[how] = np.array(rows)
    np.testing.assert_array_equal(out["one call"], out["written"])
    assert np.abs(out["one call"]).max() > 0
