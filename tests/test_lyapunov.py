import numpy as np
import pytest

from admit_course.experiments import load_config
from admit_course.experiments import tracking as T
from admit_course.control.lyapunov import WeightRecorder, ideal_weights, lyapunov_along_run
from admit_course.loop.simulate import simulate


@pytest.fixture(scope="module")
def run():
    cfg = load_config("tracking")
    plant = T.make_plant(cfg)
    try:
        ref, _ = T.make_reference(cfg)
        c = T.make_controller("proposed", cfg, plant.dt)
        rec = WeightRecorder(c, every=5)
        simulate(plant, rec, ref, 0.6, q0=cfg["q0"], qd0=cfg["qd0"])
        rng = np.random.default_rng(0)
        qs = rng.uniform(cfg["network"]["q_low"], cfg["network"]["q_high"], (200, 2))
        qds = rng.uniform(-1, 1, (200, 2))
        W = ideal_weights(c, plant.model, qs, qds)
        return c, rec, plant.model, W, qs, qds
    finally:
        plant.close()


def test_ideal_weights_shapes_and_fit(run):
    c, rec, model, W, qs, qds = run
    assert W["M"].shape == c.W_M.shape and W["C"].shape == c.W_C.shape and W["G"].shape == c.W_G.shape
    q = qs[3]
    # M̂ = Ŵ_Mᵀ (I_n ⊗ s_M): the consistent dimensions of eq. (37)
    S_M = np.kron(np.eye(2), c.basis_M(q)[:, None])
    np.testing.assert_allclose(W["M"].T @ S_M, model.M(q), atol=2e-2)
    np.testing.assert_allclose(c.basis_G(q) @ W["G"], model.G(q), atol=5e-2)


def test_vdot_exact_matches_finite_differences_and_decreases_outside(run):
    c, rec, model, W, _, _ = run
    L = lyapunov_along_run(rec, model, W)
    assert np.all(np.isfinite(L["V"])) and L["kappa"] > 0
    # the analytic V̇ (true model, corrected law) agrees with d/dt of the logged V
    r = np.corrcoef(L["Vdot"][2:-2], L["Vdot_exact"][2:-2])[0, 1]
    assert r > 0.95
    # the run starts outside Ω_b (e(0) ≠ 0, Ŵ(0) = 0): the check below is not vacuous
    assert L["outside"].sum() >= 10
    assert L["decreasing_outside"] == 1.0
    with pytest.raises(ValueError, match="every must be >= 1"):
        WeightRecorder(c, every=0)


def test_lyapunov_along_run_bad_input(run):
    from admit_course.control.adaptive import AdaptiveNN
    c, rec, model, W, _, _ = run
    with pytest.raises(ValueError, match="holds no samples"):
        lyapunov_along_run(WeightRecorder(c), model, W)
    plain = AdaptiveNN(c.k1, c.k2, c.basis_M, c.basis_C, c.basis_G, c.gains)
    with pytest.raises(ValueError, match="needs a PrescribedPerformanceNN"):
        lyapunov_along_run(WeightRecorder(plain), model, W)
    with pytest.raises(ValueError, match="one row per recorded sample"):
        lyapunov_along_run(rec, model, W, tau_ext=np.zeros((3, 2)))


def test_fig_lyapunov_marks_every_outside_sample(run):
    from admit_course.control.plots import fig_lyapunov

    c, rec, model, W, _, _ = run
    L = lyapunov_along_run(rec, model, W)
    fig = fig_lyapunov(L, vdot_tmax=0.3)
    a, b, vdot_ax = fig.axes
    marked = [ln for ln in vdot_ax.get_lines() if ln.get_label() == "outside Ω_b"]
    assert len(marked) == 1 and marked[0].get_xdata().size == L["outside"].sum()
    assert vdot_ax.get_xlim() == (0.0, 0.3) and len(a.get_lines()) == 2
    np.testing.assert_allclose(b.get_lines()[0].get_ydata(), L["VW"] - L["VW"][-1])
