"""Tests of the benchmarked observers' equations: each against an independent computation
(filterpy, scipy's discrete ARE, the continuous poles, the Riccati observer, PyBullet's momentum),
readable against compiled, the runner's protocol, and bad input named."""
import numpy as np
import pytest
import scipy.linalg
from filterpy.kalman import KalmanFilter

from admit_course.estimation.disturbance import DisturbanceObserver
from admit_course.estimation.kalman import MomentumKalmanFilter, kalman_matrices
from admit_course.estimation.momentum_balance import momentum_balance, sample
from admit_course.estimation.observer import MomentumObserver, ObserverError
from admit_course.estimation.second_order import SecondOrderMomentumObserver
from admit_course.estimation.sliding_mode import SuperTwistingObserver
from admit_course.experiments import ConfigError, load_config
from admit_course.experiments import observers as O

OMEGA = 150.0


@pytest.fixture(scope="module")
def cfg():
    c = load_config("observers")
    c["duration"] = 0.5
    return c


@pytest.fixture(scope="module")
def moving_run(cfg):
    """A short run of the arm moving with a step push at 0.2 s (exact model), every observer's estimate."""
    return O.run_scenario({"config": cfg, "spec": O.scenario_spec("moving_1khz", cfg), "observers": list(O.OBSERVERS)})


@pytest.fixture(scope="module")
def still_run(cfg):
    """The arm moving without a push."""
    spec = dict(O.scenario_spec("moving_1khz", cfg), magnitude=0.0, scenario="detect_moving")
    return O.run_scenario({"config": cfg, "spec": spec, "observers": ["dob"]})


def _logged(res):
    return res["q_meas"], res["qd_meas"], res["tau_applied"]


def test_second_order_readable_equals_compiled(baxter, moving_run):
    q, qd, tau = _logged(moving_run)
    model = baxter.fast_model
    kw = dict(name="second_order", scenario="moving", dt=baxter.dt)
    readable = O.estimate(SecondOrderMomentumObserver(model, baxter.dt, OMEGA, backend="numpy"), q, qd, tau, **kw)
    compiled = O.estimate(SecondOrderMomentumObserver(model, baxter.dt, OMEGA, backend="numba"), q, qd, tau, **kw)
    np.testing.assert_allclose(readable, compiled, rtol=0, atol=1e-12)
    rng = np.random.default_rng(0)           # and on random inputs
    qr, qdr, taur = rng.normal(0, 0.3, q.shape), rng.normal(0, 1.0, q.shape), rng.normal(0, 5.0, q.shape)
    a = O.estimate(SecondOrderMomentumObserver(model, baxter.dt, OMEGA, backend="numpy"), qr, qdr, taur, **kw)
    b = O.estimate(SecondOrderMomentumObserver(model, baxter.dt, OMEGA, backend="numba"), qr, qdr, taur, **kw)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_second_order_has_a_double_pole_at_minus_omega(baxter):
    obs = SecondOrderMomentumObserver(baxter.model, 1e-3, OMEGA, zeta=1.0)
    np.testing.assert_allclose(obs.K1 * obs.K2, OMEGA**2)
    ev = np.linalg.eigvals(obs.F)
    np.testing.assert_allclose(np.sort(ev.real), -OMEGA * np.ones(4), rtol=1e-6)
    assert np.all(np.abs(ev.imag) < 1e-3 * OMEGA)


def test_second_order_with_butterworth_damping_is_the_riccati_observer(baxter, moving_run):
    """Same map from (u, p) to the estimate: ζ = 1/√2 gives the Riccati observer's estimate."""
    q, qd, tau = _logged(moving_run)
    kw = dict(name="x", scenario="moving", dt=baxter.dt)
    so = O.estimate(SecondOrderMomentumObserver(baxter.fast_model, baxter.dt, OMEGA, zeta=1 / np.sqrt(2)), q, qd, tau, **kw)
    ric = O.estimate(MomentumObserver.from_bandwidth(baxter.fast_model, baxter.dt, OMEGA, discretization="euler"),
                     q, qd, tau, **kw)
    np.testing.assert_allclose(so, ric, rtol=0, atol=1e-8)


def _independent_inputs(model, q, qd, tau, dt):
    """ū_k and p_k computed here from the readable model's M, C, G (not the package's helper)."""
    N = q.shape[0]
    us, ps = np.zeros_like(q), np.zeros_like(q)
    for k in range(N):
        M1, C1, G1 = model.terms(q[k], qd[k])
        ps[k] = M1 @ qd[k]
        if k:
            M0, C0, G0 = model.terms(q[k - 1], qd[k - 1])
            us[k] = tau[k - 1] + (M1 - M0) @ qd[k] / dt - C0 @ qd[k - 1] - G0
    return us, ps


def test_kalman_filter_equals_filterpy(baxter, moving_run):
    q, qd, tau = _logged(moving_run)
    dt, n = baxter.dt, baxter.n
    ours = O.estimate(MomentumKalmanFilter(baxter.fast_model, dt, OMEGA, P0_tau=100.0), q, qd, tau,
                      name="kalman", scenario="moving", dt=dt)
    us, ps = _independent_inputs(baxter.model, q, qd, tau, dt)
    kf = KalmanFilter(dim_x=2 * n, dim_z=n, dim_u=n)
    m = kalman_matrices(n, dt, np.full(n, OMEGA**4), np.ones(n))
    kf.F, kf.B, kf.H, kf.Q, kf.R = m["F"], m["B"], m["H"], m["Q"], m["R"]
    kf.x = np.r_[ps[0], np.zeros(n)]
    kf.P = np.diag(np.r_[np.zeros(n), np.full(n, 100.0)])
    theirs = np.zeros_like(q)
    for k in range(1, q.shape[0]):
        kf.predict(u=us[k])
        kf.update(ps[k])
        theirs[k] = kf.x[n:]
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)
    assert np.abs(theirs).max() > 1.0       # the push is in the data
    library = O.estimate(MomentumKalmanFilter(baxter.fast_model, dt, OMEGA, P0_tau=100.0, backend="filterpy"),
                         q, qd, tau, name="kalman", scenario="moving", dt=dt)
    np.testing.assert_allclose(library, theirs, rtol=0, atol=1e-9)


def test_kalman_covariance_converges_to_the_discrete_riccati_solution(baxter):
    """The filter's predicted covariance tends to the DARE's solution (scipy), its gain to the steady one."""
    n, dt = baxter.n, 1e-3
    m = kalman_matrices(n, dt, np.full(n, OMEGA**4), np.ones(n))
    P_inf = scipy.linalg.solve_discrete_are(m["F"].T, m["H"].T, m["Q"], m["R"])
    kf = MomentumKalmanFilter(baxter.model, dt, OMEGA)
    P = kf.initial_covariance()
    for _ in range(3000):
        P_pred = m["F"] @ P @ m["F"].T + m["Q"]
        K = P_pred @ m["H"].T @ np.linalg.inv(m["H"] @ P_pred @ m["H"].T + m["R"])
        P = (np.eye(2 * n) - K @ m["H"]) @ P_pred
    np.testing.assert_allclose(P_pred, P_inf, rtol=1e-6, atol=1e-14)


def test_momentum_balance_is_exact_on_pybullet(baxter, moving_run):
    """On the exact model, (p_k − p_{k−1})/dt = ū_k − τ_ext (PyBullet's semi-implicit Euler)."""
    q, qd, tau = moving_run["q"], moving_run["qd"], moving_run["tau_applied"]
    dt, model = baxter.dt, baxter.fast_model
    before = sample(model, q[0], qd[0])
    p_prev = before[0] @ qd[0]
    worst = 0.0
    for k in range(1, q.shape[0]):
        now = sample(model, q[k], qd[k])
        p, u_bar = momentum_balance(before, now, tau[k - 1], dt)
        worst = max(worst, np.abs((p - p_prev) / dt - (u_bar - moving_run["tau_ext"][k - 1])).max())
        before, p_prev = now, p
    assert worst < 1e-6


def test_dob_reads_mdot_qd_while_the_arm_moves(baxter, still_run):
    """Without a push the DOB's estimate is the Q-filter of −ΔM q̇_k / dt (its constant-inertia
    assumption), computed here from the readable model."""
    q, qd = still_run["q_meas"], still_run["qd_meas"]
    dt, g = baxter.dt, OMEGA
    a = 1.0 / (1.0 + g * dt)
    want = np.zeros_like(q)
    for k in range(1, q.shape[0]):
        dM = baxter.model.M(q[k]) - baxter.model.M(q[k - 1])
        want[k] = a * want[k - 1] + (1 - a) * (-dM @ qd[k] / dt)
    est = still_run["tau_hat__dob"]
    assert np.abs(want).max() > 0.3           # the effect is there: several tenths of N m
    np.testing.assert_allclose(est, want, rtol=0, atol=1e-6)


class _ConstantInertia:
    n = 1

    def terms(self, q, qd):
        return np.array([[0.5]]), np.zeros((1, 1)), np.zeros(1)

    def M(self, q):
        return np.array([[0.5]])


def _synthetic(tau_ext, dt, N):
    """Samples of a 1-DOF constant-inertia plant, M q̈ = τ − τ_ext with τ = 0 (exact Euler)."""
    qd = np.zeros(N)
    for k in range(1, N):
        qd[k] = qd[k - 1] + dt * (0.0 - tau_ext[k - 1]) / 0.5
    q = np.cumsum(qd) * dt
    return q[:, None], qd[:, None], np.zeros((N, 1))


def test_super_twisting_converges_to_a_constant_torque_within_its_chattering():
    dt, N = 1e-3, 600
    tau_ext = np.where(np.arange(N) * dt >= 0.1, 2.0, 0.0)
    q, qd, tau = _synthetic(tau_ext, dt, N)
    obs = SuperTwistingObserver(_ConstantInertia(), dt, OMEGA, L=10.0)
    est = O.estimate(obs, q, qd, tau, name="super_twisting", scenario="synthetic", dt=dt)[:, 0]
    late = np.arange(N) * dt >= 0.3
    shifted = np.r_[0.0, tau_ext[:-1]]        # the estimate at t_k is of the torque over the last step
    assert np.abs(est[late] - shifted[late]).max() <= 3 * 1.1 * 10.0 * dt
    # and without its sliding terms (L = 0) it is a linear Butterworth filter: no chattering at all
    lin = O.estimate(SuperTwistingObserver(_ConstantInertia(), dt, OMEGA, L=0.0), q, qd, tau,
                     name="super_twisting", scenario="synthetic", dt=dt)[:, 0]
    assert np.abs(lin[late] - shifted[late]).max() < 1e-6


def test_the_runner_runs_each_observer_as_the_benchmark_does(baxter, cfg):
    """simulate(..., observer=obs) logs the same estimates as the benchmark's offline loop."""
    from admit_course.control.classic import PDGravity
    from admit_course.loop.simulate import MeasurementNoise, simulate
    from admit_course.robot.baxter import ExternalForce
    from admit_course.teleop.reference import SinusoidReference

    n = baxter.n
    ref = SinusoidReference(offset=baxter.q + 0.1, amplitude=np.full(n, 0.1), period=np.full(n, 0.5),
                            phase=np.full(n, -np.pi / 2))
    for name in O.OBSERVERS:
        obs = O.make_observer(name, baxter.fast_model, baxter.dt, cfg["tuning"])
        res = simulate(baxter, PDGravity(baxter.fast_model, kp=np.array([200.0, 40.0]), kd=np.array([20.0, 4.0])),
                       ref, 0.15, observer=obs, forces=[ExternalForce((5.0, 5.0, -10.0), 0.05)],
                       noise=MeasurementNoise(1e-5, 1e-3, 1))
        again = O.estimate(O.make_observer(name, baxter.fast_model, baxter.dt, cfg["tuning"]),
                           res["q_meas"], res["qd_meas"], res["tau_applied"], name=name, scenario="s", dt=baxter.dt)
        np.testing.assert_allclose(res["tau_ext_hat"], again, rtol=0, atol=1e-12, err_msg=name)


# ------------------------------------------------------------------------------ bad input
class _Bad:
    def __init__(self, out, at):
        self.out, self.at, self.k = out, at, 0

    def reset(self, q, qd):
        self.k = 0
        return np.zeros(2)

    def update(self, q, qd, tau):
        self.k += 1
        return self.out if self.k == self.at else np.zeros(2)


def test_an_observer_returning_nan_or_the_wrong_shape_is_named_with_scenario_and_step():
    data = (np.zeros((6, 2)), np.zeros((6, 2)), np.zeros((6, 2)))
    with pytest.raises(O.ObserverOutputError, match=r"observer 'bad' returned a non-finite estimate \[nan  0\.\] "
                                                     r"on scenario 'step' at step 3 \(t = 0\.003 s\)"):
        O.estimate(_Bad(np.array([np.nan, 0.0]), 3), *data, name="bad", scenario="step", dt=1e-3)
    with pytest.raises(O.ObserverOutputError, match=r"observer 'bad' returned an estimate of shape \(3,\), expected "
                                                     r"\(2,\), on scenario 'ramp' at step 2"):
        O.estimate(_Bad(np.zeros(3), 2), *data, name="bad", scenario="ramp", dt=1e-3)


def test_unknown_observer_or_scenario_is_refused_with_the_valid_names(baxter, cfg, tmp_path):
    with pytest.raises(ValueError, match=r"unknown observer 'luenberger'; valid observers: riccati, residual, "
                                         r"second_order, kalman, dob, super_twisting"):
        O.make_observer("luenberger", baxter.model, 1e-3, cfg["tuning"])
    with pytest.raises(ValueError, match=r"unknown scenario 'earthquake'; valid scenarios: step, ramp"):
        O.scenario_spec("earthquake", cfg)
    with pytest.raises(ValueError, match=r"unknown scenario 'earthquake'"):
        O.run(dict(cfg, scenarios=["step", "earthquake"]), tmp_path / "out")
    assert not (tmp_path / "out").exists()     # refused before anything ran or was written
    bad = tmp_path / "observers.toml"
    from admit_course.experiments import config_path

    src = config_path("observers").read_text()
    bad.write_text(src.replace('observers = ["riccati",', 'observers = ["kalmann", "riccati",'))
    with pytest.raises(ConfigError, match=r"observers: unknown 'kalmann'; valid: riccati, residual, second_order"):
        load_config(bad, experiment="observers")
    bad.write_text(src.replace("force = [5.0, 5.0, -10.0]", "force = [0.0, 0.0, 0.0]"))
    with pytest.raises(ConfigError, match=r"push.force = \[0, 0, 0\] is no push"):
        load_config(bad, experiment="observers")


def test_observer_design_input_is_checked(baxter):
    with pytest.raises(ObserverError, match="omega must be > 0"):
        SecondOrderMomentumObserver(baxter.model, 1e-3, -1.0)
    with pytest.raises(ObserverError, match="P0_tau"):
        MomentumKalmanFilter(baxter.model, 1e-3, OMEGA, P0_tau=0.0)
    with pytest.raises(ObserverError, match="g must be > 0"):
        DisturbanceObserver(baxter.model, 1e-3, 0.0)
    with pytest.raises(ObserverError, match="call reset"):
        SuperTwistingObserver(baxter.model, 1e-3, OMEGA).update(np.zeros(2), np.zeros(2), np.zeros(2))


def test_the_observers_model_is_the_urdfs_or_the_catalogues_never_the_plants(baxter, cfg):
    assert O.observer_model(O.scenario_spec("step", cfg), baxter) is baxter.fast_model
    spec = O.scenario_spec("mismatch", cfg)
    cat = O.observer_model(spec, baxter)
    q = baxter.q
    rel = np.linalg.norm(cat.G(q) - baxter.model.G(q)) / np.linalg.norm(baxter.model.G(q))
    assert rel > 0.01                                   # a model error the observers must read as force
    again = O.observer_model(spec, baxter)              # seeded: the same catalogue every time
    np.testing.assert_array_equal(cat.G(q), again.G(q))
