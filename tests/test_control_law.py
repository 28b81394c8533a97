"""The readable control law (admit_course.control.law) against an independent hand expansion and
the Lyapunov cancellation, and the controllers' two backends (compiled, readable) against each other."""
import math

import numpy as np
import pytest
import sympy as sp

from admit_course.control import law
from admit_course.control.adaptive import BACKENDS, AdaptiveNN, NNGains, PrescribedPerformanceNN, default_bases
from admit_course.control.performance import Funnel, FunnelExit
from admit_course.control.rbfnn import RBFBasis

F = Funnel(0.2, 0.03, 1.0, 5.0)
FUNNELS = {"initial": F, "opposite": Funnel(0.2, 0.03, 1.0, 5.0, near="opposite")}
BM, BC, BG = default_bases([-0.1, -0.7], [0.9, 0.7], 1.0, nodes_q=3, nodes_qd=2)
GAINS = NNGains(theta_M=[2.0, 0.5], theta_C=3.0, theta_G=[5.0, 7.0], gamma_M=0.1, gamma_C=0.2, gamma_G=0.3)
K1, K2 = np.array([12.0, 1.0]), np.array([15.0, 1.0])


def _scattered(b, seed):
    """The same nodes, no longer a grid (jittered centres, own widths): the general feature path."""
    rng = np.random.default_rng(seed)
    return RBFBasis(b.centres + 0.01 * rng.normal(size=b.centres.shape), b.widths * rng.uniform(0.9, 1.1, b.size))


def _random_weights(rng, shapes, scale=1.0):
    return {k: scale * rng.normal(size=s) for k, s in shapes.items()}


# ------------------------------------------------------- independent checks of law.py
def _hand_features(z, basis):
    """eq. (21) with scalar loops."""
    return [math.exp(-sum((z[k] - u[k]) ** 2 for k in range(len(z))) / b ** 2) for u, b in zip(basis.centres, basis.widths)]


def _sympy_vdot(k1, funnel, s):
    """v̇^d of one joint, differentiated by sympy from eq. (31) with ρ of eq. (26) and P of eq. (28)
    (corrected), as a function of (t, e, ė, q̈_r): independent of law.desired_acceleration."""
    T, E, Ed, Qdd = sp.symbols("t e edot qdd_r", real=True)
    eps, qdr = sp.Function("eps")(T), sp.Function("qdr")(T)
    rho = (funnel.rho0 - funnel.rho_inf) * sp.exp(-funnel.p * T) + funnel.rho_inf        # eq. (26)
    y = s * eps / rho
    eta = s * sp.log((y + funnel.sigma) / (funnel.sigma * (1 - y)))                       # eq. (28), corrected
    v = -k1 * rho * eta + qdr + sp.diff(rho, T) / rho * eps                                # eq. (31)
    vdot = sp.diff(v, T).subs({sp.Derivative(qdr, T): Qdd, sp.Derivative(eps, T): Ed}).subs(eps, E)
    assert not vdot.atoms(sp.Derivative, sp.core.function.AppliedUndef)      # only t, e, ė, q̈_r left
    return sp.lambdify((T, E, Ed, Qdd), vdot, "math")


@pytest.mark.parametrize("transform", [True, False], ids=["proposed", "no_transformation"])
def test_law_step_against_a_hand_expanded_two_joint_step(transform):
    """Eqs. (25)–(40) for n = 2 written out joint by joint with scalars (eq. (35) and (40) corrected,
    E5.2's layout: column j of M̂ is Ŵ_{M,j}ᵀ s_M), v̇^d by sympy: law.law_step gives the same."""
    bM, bC = default_bases([-0.1, -0.7], [0.9, 0.7], 1.0, nodes_q=2, nodes_qd=2)[:2]
    bG = RBFBasis(bM.centres + 0.05, 0.7)
    rng = np.random.default_rng(11)
    W = _random_weights(rng, {"M": (2 * bM.size, 2), "C": (2 * bC.size, 2), "G": (bG.size, 2)})
    t, q, qd = 0.7, np.array([0.35, 0.2]), np.array([0.3, -0.2])
    q_r, qd_r, qdd_r, tau_hat = np.array([0.3, 0.26]), np.array([0.1, 0.4]), np.array([-0.3, 0.5]), np.array([0.4, -0.2])
    funnel, sign = F, np.array([1.0, -1.0])
    got = law.law_step(t, q, qd, q_r, qd_r, qdd_r, W["M"], W["C"], W["G"], k1=K1, k2=K2, basis_M=bM, basis_C=bC,
                       basis_G=bG, gains=GAINS, dt=1e-3, tau_ext_hat=tau_hat, funnel=funnel if transform else None,
                       sign=sign)
    rho = (funnel.rho0 - funnel.rho_inf) * math.exp(-funnel.p * t) + funnel.rho_inf
    rho_dot = -funnel.p * (rho - funnel.rho_inf)
    v, vdot, cross, eta = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    for i in range(2):
        e, ed = q[i] - q_r[i], qd[i] - qd_r[i]
        if transform:
            y, sg = sign[i] * e / rho, funnel.sigma
            eta[i] = sign[i] * math.log((y + sg) / (sg * (1 - y)))
            Pd = 1 / (y + sg) + 1 / (1 - y)
            v[i] = -K1[i] * rho * eta[i] + qd_r[i] + rho_dot / rho * e
            vdot[i] = _sympy_vdot(K1[i], funnel, sign[i])(t, e, ed, qdd_r[i])
            cross[i] = Pd * eta[i] / rho
        else:
            v[i], vdot[i], cross[i] = qd_r[i] - K1[i] * e, qdd_r[i] - K1[i] * ed, e
    ev = [qd[i] - v[i] for i in range(2)]
    sM, sC, sG = _hand_features(q, bM), _hand_features(list(q) + list(qd), bC), _hand_features(q, bG)
    lM, lC = bM.size, bC.size
    tau = [-K2[i] * ev[i]
           + sum(W["M"][j * lM + r, i] * sM[r] * vdot[j] for j in range(2) for r in range(lM))   # (M̂ v̇^d)_i
           + sum(W["C"][j * lC + r, i] * sC[r] * v[j] for j in range(2) for r in range(lC))     # (Ĉ v^d)_i
           + sum(W["G"][r, i] * sG[r] for r in range(bG.size))                                  # Ĝ_i
           + tau_hat[i] - cross[i] for i in range(2)]
    np.testing.assert_allclose(got.v_d, v, rtol=1e-13)
    np.testing.assert_allclose(got.vdot_d, vdot, rtol=1e-12)
    np.testing.assert_allclose(got.e_v, ev, rtol=1e-13)
    np.testing.assert_allclose(got.tau, tau, rtol=1e-12)
    if transform:
        np.testing.assert_allclose(got.eta, eta, rtol=1e-13)
    th = {"M": GAINS.theta_M, "C": np.full(2, GAINS.theta_C), "G": GAINS.theta_G}
    gm = {"M": GAINS.gamma_M, "C": GAINS.gamma_C, "G": GAINS.gamma_G}
    for k, reg in (("M", [vdot[j] * sM[r] for j in range(2) for r in range(lM)]),
                   ("C", [v[j] * sC[r] for j in range(2) for r in range(lC)]), ("G", sG)):
        new = getattr(got, f"W_{k}")
        for a in range(len(reg)):
            for i in range(2):       # eq. (40), corrected: Ŵ ← Ŵ − dt Θ_i (z_a e_v,i + γ Ŵ)
                expect = W[k][a, i] - 1e-3 * th[k][i] * (reg[a] * ev[i] + gm[k] * W[k][a, i])
                assert abs(new[a, i] - expect) <= 1e-13 * max(1.0, abs(expect))


def test_estimates_times_velocities_are_the_regressor_products():
    """E5.2: M̂ v̇^d = Ŵ_Mᵀ (v̇^d ⊗ s_M) with M̂ = Ŵ_Mᵀ (I_n ⊗ s_M); likewise Ĉ."""
    rng = np.random.default_rng(3)
    sM, sC, sG = law.node_vectors(np.array([0.1, 0.2]), np.array([0.3, -0.1]), BM, BC, BG)
    W = _random_weights(rng, {"M": (2 * BM.size, 2), "C": (2 * BC.size, 2), "G": (BG.size, 2)})
    v, vdot = rng.normal(size=2), rng.normal(size=2)
    M, C, G = law.estimates(W["M"], W["C"], W["G"], sM, sC, sG)
    ZM, ZC, ZG = law.regressors(v, vdot, sM, sC, sG)
    assert M.shape == C.shape == (2, 2) and G.shape == (2,)
    np.testing.assert_allclose(M @ vdot, W["M"].T @ ZM, rtol=1e-13)
    np.testing.assert_allclose(C @ v, W["C"].T @ ZC, rtol=1e-13)
    np.testing.assert_allclose(M[:, 1], W["M"][BM.size:].T @ sM, rtol=1e-13)     # column j: Ŵ_{M,j}ᵀ s_M


@pytest.mark.parametrize("transform", [True, False], ids=["proposed", "no_transformation"])
def test_corrected_signs_cancel_every_cross_term_of_vdot(transform):
    """Lyapunov (eqs. 32, 39, 41, 42 corrected): for a plant the networks represent exactly
    (M = W*_Mᵀ S_M, C = W*_Cᵀ S_C, G = W*_Gᵀ s_G) and a perfect τ̂_ext, the torque and weight law
    of law.py make V̇ = −ηᵀṖK1η − e_vᵀK2e_v + Σ γ tr(W̃ᵀŴ) (W̃ = W* − Ŵ): every cross term
    (e_v with η, e_v with W̃) cancels. With the printed sign of eq. (40) they do not."""
    rng = np.random.default_rng(7)
    shapes = {"M": (2 * BM.size, 2), "C": (2 * BC.size, 2), "G": (BG.size, 2)}
    Wh, Ws = _random_weights(rng, shapes), _random_weights(rng, shapes)
    t, dt = 0.4, 1e-3
    q, qd = np.array([0.3, 0.1]), np.array([0.5, -0.4])
    q_r, qd_r, qdd_r, tau_ext = np.array([0.28, 0.13]), np.array([0.2, 0.1]), np.array([1.0, -2.0]), np.array([0.7, 0.3])
    sign = np.array([1.0, -1.0])
    s = law.law_step(t, q, qd, q_r, qd_r, qdd_r, Wh["M"], Wh["C"], Wh["G"], k1=K1, k2=K2, basis_M=BM, basis_C=BC,
                     basis_G=BG, gains=GAINS, dt=dt, tau_ext_hat=tau_ext, funnel=F if transform else None, sign=sign)
    sM, sC, sG = law.node_vectors(q, qd, BM, BC, BG)
    M, C, G = law.estimates(Ws["M"], Ws["C"], Ws["G"], sM, sC, sG)          # the "true" plant
    ev, e, edot = s.e_v, q - q_r, qd - qd_r
    Mev_dot = s.tau - tau_ext - C @ qd - G - M @ s.vdot_d                   # M ė_v from M q̈ + C q̇ + G + τ_ext = τ
    if transform:
        rho, rho_dot = F.derivatives(t)[:2]
        V1dot = s.eta @ (s.Pd * (edot - rho_dot / rho * e) / rho)           # V1 = ½ηᵀη
        expect = -(s.eta * s.Pd * K1) @ s.eta
    else:
        V1dot, expect = e @ edot, -(K1 * e) @ e                             # V1 = ½eᵀe
    V2dot = ev @ (Mev_dot + C @ ev)                                         # ½e_vᵀṀe_v = e_vᵀCe_v (Ṁ − 2C skew)
    th = {"M": np.asarray(GAINS.theta_M), "C": GAINS.theta_C, "G": np.asarray(GAINS.theta_G)}
    gm = {"M": GAINS.gamma_M, "C": GAINS.gamma_C, "G": GAINS.gamma_G}
    Wdot = {k: (getattr(s, f"W_{k}") - Wh[k]) / dt for k in "MCG"}           # eq. (40)'s dŴ/dt (Euler)
    VWdot = sum(-((Ws[k] - Wh[k]) * Wdot[k] / th[k]).sum() for k in "MCG")  # V_W = ½ Σ tr(W̃ diag(Θ)⁻¹ W̃ᵀ)
    expect += -(K2 * ev) @ ev + sum(gm[k] * ((Ws[k] - Wh[k]) * Wh[k]).sum() for k in "MCG")
    Vdot = V1dot + V2dot + VWdot
    assert abs(Vdot - expect) <= 1e-9 * (1.0 + abs(expect))
    Z = dict(zip("MCG", law.regressors(s.v_d, s.vdot_d, sM, sC, sG)))
    printed = {k: th[k] * (np.outer(Z[k], ev) - gm[k] * Wh[k]) for k in "MCG"}   # eq. (40) as printed
    VWdot_printed = sum(-((Ws[k] - Wh[k]) * printed[k] / th[k]).sum() for k in "MCG")
    left = -2.0 * sum(ev @ ((Ws[k] - Wh[k]).T @ Z[k]) for k in "MCG")       # −2 e_vᵀW̃ᵀZ is left over
    assert abs(V1dot + V2dot + VWdot_printed - expect - left) <= 1e-9 * (1.0 + abs(expect))
    assert abs(left) > 1e-2


# ------------------------------------------------------------- the two backends
def _controller(kind, grid, near, backend, tau_ext_hat=None, on_exit="clip"):
    bM, bC = (BM, BC) if grid else (_scattered(BM, 1), _scattered(BC, 2))
    if kind == "proposed":
        return PrescribedPerformanceNN(K1, K2, bM, bC, bM, FUNNELS[near], GAINS, tau_ext_hat=tau_ext_hat,
                                       on_exit=on_exit, backend=backend)
    return AdaptiveNN(K1, K2, bM, bC, bM, GAINS, tau_ext_hat=tau_ext_hat, backend=backend)


def _assert_same_state(a, b, tol=1e-12):
    np.testing.assert_allclose(a.W, b.W, rtol=tol, atol=tol)
    assert a.last.keys() == b.last.keys() and a.signals().keys() == b.signals().keys()
    for k in a.last:
        np.testing.assert_allclose(a.last[k], b.last[k], rtol=tol, atol=tol, err_msg=k)
    for k in a.signals():
        np.testing.assert_allclose(a.signals()[k], b.signals()[k], rtol=tol, atol=tol, err_msg=k)
    np.testing.assert_allclose(a.weight_norms(), b.weight_norms(), rtol=tol, atol=tol)
    assert a.exit_count == b.exit_count
    np.testing.assert_array_equal(a.sign, b.sign)


@pytest.mark.parametrize("exits", [False, True], ids=["inside", "exits"])
@pytest.mark.parametrize("near", ["initial", "opposite"])
@pytest.mark.parametrize("grid", [True, False], ids=["grid", "scattered"])
@pytest.mark.parametrize("kind", ["proposed", "no_transformation"])
def test_backends_are_equal_on_random_steps(kind, grid, near, exits):
    """numba and numpy backends: the same torque, signals, `last`, weights and exit count to 1e-12,
    step after step from random non-zero weights, random references and τ̂_ext, errors of both signs
    (both sign cases), inside the funnel and (``exits``) outside it (clipped)."""
    rng = np.random.default_rng([len(kind), int(grid), len(near), int(exits)])
    hat = {"v": np.zeros(2)}
    cs = [_controller(kind, grid, near, b, tau_ext_hat=lambda: hat["v"]) for b in BACKENDS]
    W = _random_weights(rng, {k: getattr(cs[0], f"W_{k}").shape for k in "MCG"}, 0.5)
    for c in cs:
        c.set_weights(W_M=W["M"], W_C=W["C"], W_G=W["G"])
    f = FUNNELS[near]
    for k in range(15):
        t = 0.0 if k == 0 else 0.25 * k + rng.uniform(0, 0.01)
        rho = float(f.rho(t))
        if k == 0:
            e = np.array([0.08, -0.05])                     # one joint of each sign case
        elif exits and k % 3 == 0:
            e = rho * rng.uniform(-8.0, 8.0, 2)             # mostly outside (the domain is at most 5ρ wide on a side)
        else:                                               # inside, anywhere in (−σρ, ρ) or (−ρ, σρ)
            e = cs[0].sign * rho * rng.uniform(-0.98 * f.sigma, 0.98, 2)
        q_r = rng.uniform(-0.2, 0.8, 2)
        args = (t, q_r + e, rng.normal(scale=0.5, size=2), q_r, rng.normal(size=2), rng.normal(size=2))
        hat["v"] = rng.normal(size=2)
        taus = [c(*args) for c in cs]
        np.testing.assert_allclose(taus[0], taus[1], rtol=1e-12, atol=1e-12)
        _assert_same_state(*cs)
    if kind == "proposed":
        assert (cs[0].exit_count > 0) == exits
    assert np.all(cs[0].W != 0) and cs[0].factorised == grid


def test_funnel_exit_raise_and_non_finite_inputs_give_the_same_errors():
    """Joint by joint, the first joint that fails decides (an exit on joint 0 before a NaN on
    joint 1, a NaN on joint 0 before an exit on joint 1); the weights stay as they were."""
    z = np.zeros(2)
    msgs = {}
    for b in BACKENDS:
        c = _controller("proposed", True, "initial", b, on_exit="raise")
        c(0.0, np.array([0.1, -0.1]), z, z, z, z)
        W0 = c.W.copy()
        with pytest.raises(FunnelExit, match=r"left the funnel at t=5\.0000 s") as ex:
            c(5.0, np.array([0.5, 0.0]), z, z, z, z)
        msgs[b, "exit"] = str(ex.value)
        with pytest.raises(FunnelExit, match=r"left the funnel") as ex:
            c(5.0, np.array([0.5, np.nan]), z, z, z, z)
        msgs[b, "exit_then_nan"] = str(ex.value)
        with pytest.raises(ValueError, match="non-finite input") as ex:
            c(5.0, np.array([np.nan, 0.5]), z, z, z, z)
        assert not isinstance(ex.value, FunnelExit)
        msgs[b, "nan"] = str(ex.value)
        np.testing.assert_array_equal(c.W, W0)
        c = _controller("no_transformation", False, "initial", b)
        c(0.0, np.array([0.1, -0.1]), z, z, z, z)
        W0 = c.W.copy()
        with pytest.raises(ValueError, match=r"non-finite input at t=0.1: q=\[0.1 inf\]$") as ex:
            c(0.1, np.array([0.1, np.inf]), z, z, z, z)
        msgs[b, "torque"] = str(ex.value)
        np.testing.assert_array_equal(c.W, W0)
    for what in ("exit", "exit_then_nan", "nan", "torque"):
        assert msgs["numba", what] == msgs["numpy", what]


def test_wrong_backend_names_the_choices():
    with pytest.raises(ValueError, match=r"backend must be one of \('numba', 'numpy'\), got 'jax'"):
        PrescribedPerformanceNN(K1, K2, BM, BC, BG, F, backend="jax")
    with pytest.raises(ValueError, match=r"backend must be one of \('numba', 'numpy'\), got 'Numba'"):
        AdaptiveNN(K1, K2, BM, BC, BG, backend="Numba")


@pytest.mark.parametrize("kind", ["proposed", "no_transformation"])
def test_backends_are_equal_along_a_closed_loop_run(kind):
    """2 s of the tracking experiment's loop on the PyBullet Baxter (e1, w0): the logged torque,
    weight norms and joint angles, and the final weights, of the two backends agree to 1e-9."""
    from admit_course.experiments import load_config
    from admit_course.experiments import tracking as T
    from admit_course.loop.simulate import simulate
    from admit_course.robot.baxter import Baxter

    cfg = load_config("tracking")
    plant = Baxter(active=("e1", "w0"))
    try:
        runs = {}
        for b in BACKENDS:
            c = T.make_controller(kind, dict(cfg, backend=b), plant.dt)
            assert c.backend == b
            ref, _ = T.make_reference(cfg)
            runs[b] = simulate(plant, c, ref, 2.0, q0=cfg["q0"], qd0=cfg["qd0"]), c
    finally:
        plant.close()
    (ra, ca), (rb, cb) = runs["numba"], runs["numpy"]
    assert len(ra.t) == len(rb.t) >= 2000
    for key in ("tau", "weight_norm", "q", "qd"):
        np.testing.assert_allclose(ra[key], rb[key], rtol=1e-9, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(ca.W, cb.W, rtol=1e-9, atol=1e-9)
    assert np.abs(ca.W).max() > 1e-3                      # the weights did learn


def test_experiment_command_passes_the_backend(monkeypatch, tmp_path):
    from admit_course import experiments
    from admit_course.cli import build_parser, main

    seen = {}

    class Fake:
        @staticmethod
        def run(config, out, progress=True):
            seen["backend"] = config["backend"]
            return {}

    monkeypatch.setattr(experiments, "get", lambda name: Fake)
    monkeypatch.setattr(experiments, "load_config", lambda name: {})
    for argv, expect in ((["--backend", "numpy"], "numpy"), ([], "numba")):
        assert main(["experiment", "tracking", "--out", str(tmp_path), "--quiet", *argv]) == 0
        assert seen["backend"] == expect
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "tracking", "--backend", "jax"])
