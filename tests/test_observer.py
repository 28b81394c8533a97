"""Tests of admit_course.estimation.observer: Riccati gain vs python-control, discretization vs scipy,
responses vs python-control, and the observer on the PyBullet Baxter."""
import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from scipy.integrate import solve_ivp

from admit_course.estimation.observer import (
    BACKENDS,
    DISCRETIZATIONS,
    MomentumObserver,
    MomentumResidualObserver,
    ObserverError,
    estimate_offline,
    foh_discretize,
    momentum,
    momentum_input,
    momentum_state_space,
    observability_rank,
    observer_gain,
    observer_step,
    process_noise,
    zoh_discretize,
)


class ConstantInertia:
    """A stub model: constant diagonal M, no Coriolis, no gravity (ṗ = τ − τ_ext exactly)."""

    def __init__(self, m):
        self.m = np.asarray(m, float)
        self.n = self.m.size

    def M(self, q):
        return np.diag(self.m)

    def terms(self, q, qd):
        return np.diag(self.m), np.zeros((self.n, self.n)), np.zeros(self.n)


# ------------------------------------------------------------------------- design
@pytest.mark.parametrize("A_tau", [None, [-5.0, -20.0], [[-3.0, 1.0], [0.0, -4.0]]])
def test_gain_equals_python_control(A_tau):
    A, B, C = momentum_state_space(2, A_tau)
    Q = process_noise([1e7, 3e8], 2)
    R = np.diag([0.5, 2.0])
    L, P = observer_gain(A, C, Q, R)
    Lc, Pc, E = control.lqe(A, np.eye(4), C, Q, R)
    np.testing.assert_allclose(L, Lc, rtol=1e-9, atol=1e-9 * np.abs(Lc).max())
    np.testing.assert_allclose(P, Pc, rtol=1e-9, atol=1e-9 * np.abs(Pc).max())
    # P solves eq. (16)
    res = A @ P + P @ A.T - P @ C.T @ np.linalg.inv(R) @ C @ P + Q
    assert np.abs(res).max() < 1e-8 * np.abs(Q).max()
    assert np.all(np.linalg.eigvals(A - L @ C).real < 0)


def test_state_space_eq13_and_observability():
    A, B, C = momentum_state_space(2)
    np.testing.assert_array_equal(A, [[0, 0, -1, 0], [0, 0, 0, -1], [0, 0, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_array_equal(B, [[1, 0], [0, 1], [0, 0], [0, 0]])
    np.testing.assert_array_equal(C, [[1, 0, 0, 0], [0, 1, 0, 0]])
    assert observability_rank(A, C) == 4 == np.linalg.matrix_rank(control.obsv(A, C))


def test_closed_form_butterworth_gain():
    # per joint, A_tau = 0: L = [√2 ω, −ω²], ω = (q/r)^(1/4)
    q, r = 3e8, 2.0
    w = (q / r) ** 0.25
    A, B, C = momentum_state_space(1)
    L, P = observer_gain(A, C, process_noise(q, 1), [[r]])
    np.testing.assert_allclose(L.ravel(), [np.sqrt(2) * w, -(w**2)], rtol=1e-12)


@pytest.mark.parametrize("r", [1e-16, 1e-8, 1e6])
def test_gain_independent_of_the_covariances_units(r):
    # Q_c, R_c both scaled by r: same P / r and the same gain (closed form L = [√2 ω, −ω²], ω = 100)
    A, B, C = momentum_state_space(1)
    L, P = observer_gain(A, C, process_noise(1e8 * r, 1), [[r]])
    np.testing.assert_allclose(L.ravel(), [np.sqrt(2) * 100.0, -1e4], rtol=1e-12)
    np.testing.assert_allclose(P / r, [[np.sqrt(2) * 100.0, -1e4], [-1e4, np.sqrt(2) * 1e6]], rtol=1e-12)


def test_process_noise_eq17():
    Q = process_noise([2.0, 3.0], 2)
    np.testing.assert_array_equal(Q, np.diag([0, 0, 2.0, 3.0]))


# ---------------------------------------------------------------------- bad input
def test_Q_not_psd():
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match="Q must be positive semidefinite"):
        observer_gain(A, C, np.diag([0.0, -1.0]), [[1.0]])


def test_Q_not_psd_in_small_units():
    # the definiteness tests are relative: −1e-14 next to 1e-16 is not round-off
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match="Q must be positive semidefinite"):
        observer_gain(A, C, np.diag([1e-16, -1e-14]), [[1e-16]])
    with pytest.raises(ObserverError, match="Q must be symmetric"):
        observer_gain(A, C, [[0.0, 1e-14], [0.0, 1e-14]], [[1e-16]])


def test_Q_not_symmetric():
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match="Q must be symmetric"):
        observer_gain(A, C, [[0.0, 1.0], [0.0, 1.0]], [[1.0]])


@pytest.mark.parametrize("R", [[[0.0]], [[-1.0]]])
def test_R_not_pd(R):
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match="R must be positive definite"):
        observer_gain(A, C, process_noise(1.0, 1), R)


def test_unobservable_pair():
    A, B, C = momentum_state_space(1)
    C_bad = np.array([[0.0, 1.0]])  # measure τ only: p unobservable
    with pytest.raises(ObserverError, match="not observable: observability matrix rank 1 < 2"):
        observer_gain(A, C_bad, process_noise(1.0, 1), [[1.0]])


def test_shape_message():
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match=r"Incompatible dimensions of Q matrix; expected \(2, 2\) but found \(3, 3\)"):
        observer_gain(A, C, np.eye(3), [[1.0]])
    with pytest.raises(ObserverError, match=r"Incompatible dimensions of R matrix"):
        observer_gain(A, C, np.eye(2), np.eye(2))


@pytest.mark.parametrize("A_tau", [[1.0, -1.0], [[0.0, 1.0], [-1.0, 0.0]], [0.0, -2.0], [[-1.0, 0.0], [0.0, 0.5]],
                                   [[0.0, 1.0], [0.0, 0.0]]])  # the last: nilpotent, not the zero matrix
def test_A_tau_not_hurwitz(A_tau):
    with pytest.raises(ObserverError, match="A_tau must be the zero matrix .random walk"):
        momentum_state_space(2, A_tau)


def test_A_tau_zero_is_random_walk():
    A, _, _ = momentum_state_space(2, np.zeros((2, 2)))
    np.testing.assert_array_equal(A[2:, 2:], 0.0)


def test_no_stabilizing_solution():
    # Q_c = 0: the torque mode on the imaginary axis gets no noise, so no Riccati gain stabilizes it
    A, B, C = momentum_state_space(1)
    with pytest.raises(ObserverError, match="stabiliz"):
        observer_gain(A, C, np.zeros((2, 2)), [[1.0]])


def test_zero_Q_tau_rejected():
    with pytest.raises(ObserverError, match="Q_tau must be positive definite"):
        MomentumObserver(ConstantInertia([1.0, 1.0]), 1e-3, Q_tau=[1e8, 0.0], R=1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_arguments(backend):
    model = ConstantInertia([1.0, 1.0])
    with pytest.raises(ObserverError, match="dt must be a finite number > 0, got 0.0"):
        MomentumObserver.from_bandwidth(model, 0.0, 100.0)
    with pytest.raises(ObserverError, match="omega must be > 0"):
        MomentumObserver.from_bandwidth(model, 1e-3, -1.0)
    with pytest.raises(ObserverError, match=r"omega must be a scalar or \(2,\) \(a diagonal\)"):
        MomentumObserver.from_bandwidth(model, 1e-3, [100.0, 100.0, 100.0])
    with pytest.raises(ObserverError, match=r"R must be a scalar or \(2,\) \(a diagonal\)"):
        MomentumObserver.from_bandwidth(model, 1e-3, 100.0, R=np.eye(2))
    with pytest.raises(ObserverError, match="R must be > 0"):
        MomentumObserver.from_bandwidth(model, 1e-3, 100.0, R=[1.0, np.nan])
    with pytest.raises(ObserverError, match="discretization must be one of"):
        MomentumObserver.from_bandwidth(model, 1e-3, 100.0, discretization="tustin")
    with pytest.raises(ObserverError, match="K_O must be positive definite"):
        MomentumResidualObserver(model, 1e-3, 0.0)
    obs = MomentumObserver.from_bandwidth(model, 1e-3, 100.0, backend=backend)
    np.testing.assert_array_equal(obs.tau_hat(), np.zeros(2))  # safe before reset
    with pytest.raises(ObserverError, match="call reset"):
        obs.update(np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ObserverError, match=r"q must have shape \(2,\), got \(3,\)"):
        obs.reset(np.zeros(3), np.zeros(2))
    with pytest.raises(ObserverError, match="qd contains non-finite"):
        obs.reset(np.zeros(2), [np.inf, 0.0])
    obs.reset(np.zeros(2), np.zeros(2))
    with pytest.raises(ObserverError, match=r"tau must have shape \(2,\)"):
        obs.update(np.zeros(2), np.zeros(2), np.zeros(3))
    with pytest.raises(ObserverError, match=r"q must have shape \(2,\), got \(2, 1\)"):
        obs.update([[0.0], [0.0]], np.zeros(2), np.zeros(2))
    with pytest.raises(ObserverError, match="qd contains non-finite"):
        obs.update(np.zeros(2), np.array([0.0, np.nan]), np.zeros(2))
    with pytest.raises(ObserverError, match="qd contains non-finite"):   # a list takes the checker's path
        obs.update([0.0, 0.0], [0.0, np.nan], [0.0, 0.0])
    with pytest.raises(ObserverError, match="tau must be numbers of shape"):
        obs.update(np.zeros(2), np.zeros(2), ["a", "b"])


def test_arguments_of_the_wrong_kind_are_named():
    """A string, ``None`` or a missing model is an error naming the argument, never converted."""
    model = ConstantInertia([1.0, 1.0])
    cases = [
        (lambda: MomentumObserver(model, "0.001", Q_tau=1e8, R=1.0), r"dt must be a finite number > 0, got '0.001' \(str\)"),
        (lambda: MomentumResidualObserver(model, None, 50.0), r"dt must be a finite number > 0, got None"),
        (lambda: MomentumObserver(model, 1e-3, Q_tau="a", R=1.0), r"Q_tau must be numbers: a scalar, \(2,\) or \(2, 2\), got 'a'"),
        (lambda: MomentumObserver(model, 1e-3, Q_tau="1e8", R=1.0), r"Q_tau must be numbers.*got '1e8'"),
        (lambda: MomentumObserver(model, 1e-3, Q_tau=1e8, R=None), r"R must be numbers.*got None"),
        (lambda: MomentumObserver.from_bandwidth(model, 1e-3, omega="150"), r"omega must be numbers > 0: a scalar or \(2,\), got '150'"),
        (lambda: MomentumResidualObserver(model, 1e-3, K_O=["5", "5"]), r"K_O must be numbers"),
        (lambda: momentum_state_space(None), r"n must be an integer >= 1, got None"),
        (lambda: zoh_discretize(np.zeros((1, 1)), np.ones((1, 1)), "1e-3"), r"dt must be a finite number > 0, got '1e-3'"),
    ]
    for make, match in cases:
        with pytest.raises(ObserverError, match=match):
            make()
    for make in (lambda: MomentumObserver(None, 1e-3, Q_tau=1e8, R=1.0),
                 lambda: MomentumObserver.from_bandwidth(None, 1e-3, omega=150.0),
                 lambda: MomentumResidualObserver(object(), 1e-3, 50.0)):
        with pytest.raises(TypeError, match=r"model must be a rigid-body model with n, M\(q\) and terms\(q, qd\)"):
            make()


def test_estimate_offline_bad_samples_are_named():
    model = ConstantInertia([1.0, 1.0])
    obs = MomentumObserver(model, 1e-3, Q_tau=1e8, R=1.0)
    z = np.zeros((5, 2))
    with pytest.raises(ObserverError, match=r"q must be an \(N, n\) array of numbers, got 'abc'"):
        estimate_offline(obs, "abc", z, z)
    with pytest.raises(ObserverError, match=r"tau_applied must be an \(N, n\) array of numbers"):
        estimate_offline(obs, z, z, [["a", "b"]] * 5)
    with pytest.raises(ObserverError, match=r"hold no sample \(N = 0\): estimate_offline needs at least one"):
        estimate_offline(obs, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    with pytest.raises(ObserverError, match=r"t must be sample times \(s\)"):
        estimate_offline(obs, z, z, z, t="abc")
    with pytest.raises(TypeError, match=r"observer must be an observer \(reset, update\), got NoneType"):
        estimate_offline(None, z, z, z)
    assert estimate_offline(obs, z[:1], z[:1], z[:1]).shape == (1, 2)   # one sample: the reset


def test_unknown_backend_names_the_choices():
    model = ConstantInertia([1.0, 1.0])
    for make in (lambda b: MomentumObserver.from_bandwidth(model, 1e-3, 100.0, backend=b),
                 lambda b: MomentumObserver(model, 1e-3, Q_tau=1e8, R=1.0, backend=b),
                 lambda b: MomentumResidualObserver(model, 1e-3, 50.0, backend=b)):
        with pytest.raises(ValueError, match=r"backend must be one of \('numba', 'numpy'\), got 'cuda'"):
            make("cuda")
        with pytest.raises(ObserverError, match="backend must be one of"):
            make(None)
        assert make("numpy").backend == "numpy" and make("numba").backend == "numba"
    assert MomentumObserver.from_bandwidth(model, 1e-3, 100.0).backend == "numba"   # the default


# ------------------------------------------------------------------ discretization
def test_zoh_matches_scipy():
    F = np.array([[-1.0, 2.0], [-3.0, -0.5]])
    G = np.array([[1.0], [0.5]])
    Phi, Gam = zoh_discretize(F, G, 0.01)
    Ad, Bd, *_ = scipy.signal.cont2discrete((F, G, np.eye(2), np.zeros((2, 1))), 0.01, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-12)
    np.testing.assert_allclose(Gam, Bd, rtol=1e-12)


def test_foh_exact_for_ramp_input():
    F = np.array([[-1.0, 2.0], [-3.0, -0.5]])
    G = np.array([[1.0], [0.5]])
    dt, v0, v1 = 0.05, 0.3, -1.2
    Phi, G0, G1 = foh_discretize(F, G, dt)
    x0 = np.array([0.2, -0.1])
    x1 = Phi @ x0 + G0[:, 0] * v0 + G1[:, 0] * (v1 - v0)
    sol = solve_ivp(lambda t, x: F @ x + G[:, 0] * (v0 + (v1 - v0) * t / dt), (0, dt), x0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(x1, sol.y[:, -1], rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------- responses (exact)
def _step_run(observer, model, tau_ext, N, dt):
    """Exact simulation of ṗ = −τ_ext(t) (τ = 0) for the stub model, fed to the observer."""
    qd = np.zeros(model.n)
    q = np.zeros(model.n)
    observer.reset(q, qd)
    out = [np.zeros(model.n)]
    for k in range(1, N):
        # τ_ext constant on [t_{k-1}, t_k): p_k = p_{k-1} − τ_ext dt (exact)
        qd = qd - tau_ext((k - 1) * dt) * dt / model.m
        out.append(observer.update(q, qd, np.zeros(model.n)))
    return np.array(out)


@pytest.mark.parametrize("backend", BACKENDS)
def test_riccati_step_response_matches_python_control(backend):
    model, dt, w = ConstantInertia([1.3, 0.4]), 1e-3, 120.0
    obs = MomentumObserver.from_bandwidth(model, dt, w, backend=backend)
    N = 200
    tau = np.array([2.0, -0.5])
    est = _step_run(obs, model, lambda t: tau, N, dt)
    t = np.arange(N) * dt
    sys = control.tf([w**2], [1, np.sqrt(2) * w, w**2])
    sysd = control.sample_system(sys, dt, method="zoh")
    _, y = control.forced_response(sysd, t, np.ones(N))
    # the estimate at t_k is the ZOH-sampled Butterworth response (one-step delay of the step)
    np.testing.assert_allclose(est[:, 0], tau[0] * y, atol=1e-9)
    np.testing.assert_allclose(est[:, 1], tau[1] * y, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_baseline_step_response_first_order(backend):
    model, dt, K = ConstantInertia([0.7]), 1e-3, 80.0
    obs = MomentumResidualObserver(model, dt, K, backend=backend)
    N = 100
    est = _step_run(obs, model, lambda t: np.array([1.5]), N, dt)
    t = np.arange(N) * dt
    np.testing.assert_allclose(est[:, 0], 1.5 * (1 - np.exp(-K * t)), atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_negative_A_tau_dc_gain(backend):
    model, dt = ConstantInertia([1.0]), 1e-3
    a = -30.0
    obs = MomentumObserver(model, dt, Q_tau=1e8, R=1.0, A_tau=a, backend=backend)
    L1, L2 = obs.L.ravel()
    est = _step_run(obs, model, lambda t: np.array([1.0]), 500, dt)
    np.testing.assert_allclose(est[-1, 0], 1.0 / (1.0 + a * L1 / L2), rtol=1e-6)
    assert est[-1, 0] < 0.9


@pytest.mark.parametrize("backend", BACKENDS)
def test_estimate_offline_equals_loop(backend):
    model, dt = ConstantInertia([1.0, 2.0]), 1e-3
    rng = np.random.default_rng(0)
    q, qd, tau = rng.normal(size=(3, 50, 2))
    a = estimate_offline(MomentumObserver.from_bandwidth(model, dt, 100.0, backend=backend), q, qd, tau)
    obs = MomentumObserver.from_bandwidth(model, dt, 100.0, backend=backend)
    b = [obs.reset(q[0], qd[0])] + [obs.update(q[k], qd[k], tau[k - 1]) for k in range(1, 50)]
    np.testing.assert_allclose(a, np.array(b))
    with pytest.raises(ObserverError, match="same"):
        estimate_offline(obs, q, qd, tau[:, :1])


# ------------------------------------------------------------------------- Baxter
@pytest.fixture(scope="module")
def plant():
    from admit_course.robot.baxter import Baxter

    b = Baxter()
    yield b
    b.close()


def _pd_run(plant, observers, duration, forces=()):
    plant.clear_forces()
    for f in forces:
        plant.add_force(f)
    plant.reset()
    q0 = plant.q
    kp, kd = np.array([100.0, 30.0]), np.array([20.0, 3.0])
    for o in observers:
        o.reset(plant.q, plant.qd)
    tau_prev = np.zeros(2)
    est, true = [], []
    for k in range(int(round(duration / plant.dt))):
        t = k * plant.dt
        q, qd = plant.q, plant.qd
        if k:
            est.append([o.update(q, qd, tau_prev) for o in observers])
        else:
            est.append([np.zeros(2) for o in observers])
        true.append(plant.external_torque(t))
        q_des = q0 + np.array([0.2 * (1 - np.cos(2 * np.pi * t)), 0.3 * np.sin(2 * np.pi * t / 0.8)])
        tau_prev = plant.step(plant.model.G(q) + kp * (q_des - q) - kd * qd)
    return np.array(est), np.array(true)


def test_momentum_eqs_5_9_12_against_finite_differences(plant):
    # ṗ of p = M q̇ (eq. 5), by central differences along q(s) = q + s q̇ + s² q̈/2, equals
    # u − τ_ext with u = τ + Cᵀq̇ − G (eqs. 9, 11, 12) for τ = M q̈ + C q̇ + G + τ_ext (eq. 4)
    model, rng = plant.model, np.random.default_rng(3)
    tau_ext = np.array([0.7, -1.3])
    for _ in range(3):
        q = plant.q + rng.normal(scale=0.3, size=2)
        qd, qdd = 2.0 * rng.normal(size=2), 5.0 * rng.normal(size=2)
        np.testing.assert_allclose(momentum(model, q, qd), model.M(q) @ qd, rtol=1e-14)
        tau = model.inverse_dynamics(q, qd, qdd) + tau_ext
        h = 1e-5
        p = lambda s: momentum(model, q + s * qd + 0.5 * s * s * qdd, qd + s * qdd)
        pdot = (p(h) - p(-h)) / (2 * h)
        np.testing.assert_allclose(momentum_input(model, q, qd, tau) - tau_ext, pdot, atol=1e-8)


def test_no_force_estimate_near_zero(plant):
    obs = [MomentumObserver.from_bandwidth(plant.model, plant.dt, 150.0), MomentumResidualObserver(plant.model, plant.dt, 150.0)]
    est, true = _pd_run(plant, obs, 1.0)
    assert np.abs(true).max() == 0.0
    assert np.abs(est).max() < 5e-3  # N m, during fast motion


def test_force_step_rise_and_steady_error(plant):
    from admit_course.robot.baxter import ExternalForce

    obs = MomentumObserver.from_bandwidth(plant.model, plant.dt, 150.0)
    est, true = _pd_run(plant, [obs], 0.8, [ExternalForce(force=(0.0, 0.0, -10.0), t_start=0.3, t_end=0.7)])
    est = est[:, 0]
    k_on = 300
    assert abs(true[k_on, 0]) < 1e-9 and abs(true[k_on, 1]) > 1.0  # vertical force: only w0 loaded
    ratio = est[k_on:700, 1] / true[k_on:700, 1]
    k90 = np.argmax(ratio >= 0.9)
    assert k90 * plant.dt <= 0.05
    window = slice(k_on + 100, 700)
    assert np.abs(est[window, 1] - true[window, 1]).mean() <= 0.02 * np.abs(true[window, 1]).mean()
    assert np.abs(est[window, 0]).max() < 1e-2


def test_euler_discretization_matches_pybullet_integrator(plant):
    obs = [MomentumObserver.from_bandwidth(plant.fast_model, plant.dt, 150.0, discretization=d)
           for d in ("euler", "foh", "zoh")]
    est, true = _pd_run(plant, obs, 0.8)  # fast motion, no external torque: τ̂ should be 0
    err = np.abs(est).max(axis=(0, 2))
    assert err[0] < 1e-8  # exact for a semi-implicit Euler plant (PyBullet)
    assert err[1] > 100 * err[0]  # the continuous forms differ by O(dt) during fast motion
    assert err[2] > err[1]  # and the zero-order hold lags more than the first-order hold


def test_plots_return_figures():
    from matplotlib.figure import Figure

    from admit_course.estimation import plots as op

    t = np.linspace(0, 1, 50)
    assert isinstance(op.fig_responses(t, {"a": t, "b": (t, 2 * t)}, "title", "y", reference=t), Figure)
    assert isinstance(op.fig_bode({"first order": control.tf([10.0], [1.0, 10.0])}), Figure)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tau_hat_reads_the_last_update_and_follows_a_state_set_from_outside(plant, backend):
    obs = MomentumObserver.from_bandwidth(plant.model, plant.dt, 150.0, backend=backend)
    q, qd = np.array([0.3, 0.2]), np.array([0.1, -0.2])
    obs.reset(q, qd)
    est = obs.update(q, qd, np.array([1.0, -2.0]))
    assert np.array_equal(obs.tau_hat(), est)
    obs.tau_hat()[:] = 99.0  # a copy: the observer's estimate is not changed through it
    assert np.array_equal(obs.tau_hat(), est)
    obs.x_hat = obs.x_hat + 1.0  # set from outside: eq. (18) is evaluated again
    assert np.allclose(obs.tau_hat(), obs.H @ obs.x_hat + obs.D @ momentum(plant.model, q, qd))
    assert not np.allclose(obs.tau_hat(), est)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
def test_step_is_eq14_as_one_matrix_product(plant, discretization, backend):
    # either backend's step against eq. (14) written out with numpy: x̂⁺ = [Φ Γτ Γ₀ Γ₁] z
    model = plant.fast_model
    obs = MomentumObserver.from_bandwidth(model, plant.dt, 120.0, discretization=discretization, backend=backend)
    rng = np.random.default_rng(11)
    q0, qd0 = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    obs.reset(q0, qd0)
    x0 = obs.x_hat.copy()
    q1, qd1, tau = q0 + 1e-3 * qd0, qd0 + rng.normal(0, 0.1, 2), rng.normal(0, 3, 2)
    est = obs.update(q1, qd1, tau)
    (M0, C0, G0), (M1, C1, G1) = model.terms(q0, qd0), model.terms(q1, qd1)
    p0, p1 = M0 @ qd0, M1 @ qd1
    if discretization == "euler":
        u0 = (M1 - M0) @ qd1 / plant.dt - (C0 @ qd0 + G0)
        z = np.concatenate([x0, tau, u0, p0, np.zeros(2), p1 - p0])
    else:
        w0, w1 = qd0 @ C0 - G0, qd1 @ C1 - G1   # eq. (12) without τ
        z = np.concatenate([x0, tau, w0, p0, w1 - w0, p1 - p0])
    x1 = np.hstack([obs.Phi, obs.Gamma_tau, obs.Gamma0, obs.Gamma1]) @ z
    np.testing.assert_allclose(obs.x_hat, x1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(est, x1[2:], rtol=1e-12, atol=1e-12)   # eq. (18): τ̂ = [0 I] x̂


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("model", ["fast_model", "model"])
def test_bad_input_is_named(plant, model, backend):
    # the compiled model (its kernel fills the step's buffer) and the Python model; both backends
    obs = MomentumObserver.from_bandwidth(getattr(plant, model), plant.dt, 100.0, backend=backend)
    obs.reset(np.zeros(2), np.zeros(2))
    x = obs.x_hat.copy()
    with pytest.raises(ObserverError, match="q contains non-finite"):
        obs.update(np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2))
    with pytest.raises(ObserverError, match="tau contains non-finite"):
        obs.update(np.zeros(2), np.zeros(2), np.array([0.0, np.inf]))
    with pytest.raises(ObserverError, match=r"momentum quantities .* are not finite"):
        obs.update(np.zeros(2), np.array([1e300, 1e300]), np.zeros(2))
    np.testing.assert_array_equal(obs.x_hat, x)   # nothing was changed by the refused steps
    assert np.all(np.isfinite(obs.update(np.zeros(2), np.zeros(2), np.zeros(2))))


# -------------------------------------------------- the readable step and the two backends
def _random_sample(rng, n):
    """``(M, C, G, q̇)`` of a random plant state: M symmetric positive definite."""
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n), rng.normal(size=(n, n)), rng.normal(size=n), rng.normal(size=n)


def _scaled_error(a, b):
    """max |a − b| relative to max(1, max |b|): the backends' difference in units of the values."""
    a, b = np.asarray(a), np.asarray(b)
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
def test_observer_step_is_the_exact_solution_of_the_continuous_observer(discretization):
    # eq. (14) integrated by solve_ivp over one step, its inputs in between as the discretization says:
    # τ held; v = Cᵀq̇ − G and y = p = M q̇ linear ("foh") or held ("zoh"); "euler": v held at the
    # step's mean ΔM q̇⁺/dt − C q̇ − G, p linear. τ̂ = H x̂ + D p at the end (eq. 18).
    rng, n, dt = np.random.default_rng(5), 2, 2e-3
    model = ConstantInertia([1.0, 1.0])                      # only its n: the samples are given
    obs = MomentumObserver(model, dt, Q_tau=[3e7, 1e8], R=[1.0, 0.5], discretization=discretization, backend="numpy")
    before, now = _random_sample(rng, n), _random_sample(rng, n)
    (M0, C0, G0, qd0), (M1, C1, G1, qd1) = before, now
    x0, tau = rng.normal(size=2 * n), rng.normal(size=n)
    p0, p1 = M0 @ qd0, M1 @ qd1
    if discretization == "euler":
        v0 = v1 = (M1 - M0) @ qd1 / dt - (C0 @ qd0 + G0)
    else:
        v0, v1 = C0.T @ qd0 - G0, C1.T @ qd1 - G1
    if discretization == "zoh":
        v1, p_end = v0, p0
    else:
        p_end = p1

    def rhs(t, x):
        s = t / dt
        v, p = v0 + s * (v1 - v0), p0 + s * (p_end - p0)
        return obs.F @ x + obs.B @ (tau + v) + obs.L @ p     # eq. (14): (A − LC) x̂ + B u + L y

    sol = solve_ivp(rhs, (0.0, dt), x0, method="DOP853", rtol=1e-13, atol=1e-13)
    x_ref = sol.y[:, -1]
    x1, tau_hat = observer_step(x0, tau, before, now, obs.Phi, obs.Gamma_tau, obs.Gamma0, obs.Gamma1,
                                obs.H, obs.D, dt, discretization)
    np.testing.assert_allclose(x1, x_ref, rtol=1e-10, atol=1e-10 * np.abs(x_ref).max())
    np.testing.assert_allclose(tau_hat, x_ref[n:], rtol=1e-10, atol=1e-10 * np.abs(x_ref).max())  # eq. (18)


def test_observer_step_zoh_against_a_matrix_exponential():
    # "zoh": every input held over the step, x̂⁺ = e^{F dt} x̂ + F⁻¹(e^{F dt} − I)(B u + L y) (F invertible)
    rng, n, dt = np.random.default_rng(8), 2, 1e-3
    obs = MomentumObserver(ConstantInertia([1.0, 1.0]), dt, Q_tau=1e8, R=1.0, discretization="zoh", backend="numpy")
    before, now = _random_sample(rng, n), _random_sample(rng, n)
    M0, C0, G0, qd0 = before
    x0, tau = rng.normal(size=2 * n), rng.normal(size=n)
    E = scipy.linalg.expm(obs.F * dt)
    u, y = tau + C0.T @ qd0 - G0, M0 @ qd0                   # eqs. (12), (5) at t_{k−1}
    x_ref = E @ x0 + np.linalg.solve(obs.F, (E - np.eye(2 * n)) @ (obs.B @ u + obs.L @ y))
    x1, tau_hat = observer_step(x0, tau, before, now, obs.Phi, obs.Gamma_tau, obs.Gamma0, obs.Gamma1,
                                obs.H, obs.D, dt, "zoh")
    np.testing.assert_allclose(x1, x_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(tau_hat, x_ref[n:], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("discretization", ["foh", "zoh"])
def test_observer_step_butterworth_response_to_a_constant_torque(discretization):
    # ṗ = −τ_ext, τ_ext constant from t = 0 (τ = 0, C = 0, G = 0): the continuous Riccati observer's
    # estimate is the step response of ω²/(s² + √2 ω s + ω²), 1 − e^{−at}(cos at + sin at), a = ω/√2.
    # With "foh" the ramp p(t) is exact, so the samples are exact; "zoh" lags half a step.
    n, dt, w = 2, 1e-3, 150.0
    m, tau_ext = np.array([1.3, 0.4]), np.array([2.0, -0.5])
    obs = MomentumObserver.from_bandwidth(ConstantInertia(m), dt, w, discretization=discretization, backend="numpy")
    Z = np.zeros((n, n))
    qd = np.array([0.2, -0.1])
    sample = (np.diag(m), Z, np.zeros(n), qd)
    x = np.concatenate([np.diag(m) @ qd, np.zeros(n)])       # reset: x̂ = [p; 0]
    est = [np.zeros(n)]
    for k in range(1, 300):
        qd = qd - tau_ext * dt / m                           # exact: p_k = p_{k−1} − τ_ext dt
        now = (np.diag(m), Z, np.zeros(n), qd)
        x, tau_hat = observer_step(x, np.zeros(n), sample, now, obs.Phi, obs.Gamma_tau, obs.Gamma0, obs.Gamma1,
                                   obs.H, obs.D, dt, discretization)
        sample = now
        est.append(tau_hat)
    t = np.arange(300) * dt
    a = w / np.sqrt(2)
    step = 1 - np.exp(-a * t) * (np.cos(a * t) + np.sin(a * t))
    err = np.abs(np.array(est) - np.outer(step, tau_ext)).max()
    if discretization == "foh":
        assert err < 1e-11
    else:   # the held ramp lags half a step: an error of about max|ṡ| dt/2 ≈ 0.32 ω dt of the torque
        assert 0.1 < err / (w * dt * np.abs(tau_ext).max()) < 0.5


def _equal_backends(make, model, q, qd, tau):
    """Run the same samples through both backends; returns (scaled error of τ̂, of the states)."""
    a, b = make("numba"), make("numpy")
    ea, eb = estimate_offline(a, q, qd, tau), estimate_offline(b, q, qd, tau)
    assert a.backend == "numba" and b.backend == "numpy"
    return _scaled_error(eb, ea), _scaled_error(b.x_hat, a.x_hat), (a, b)


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
@pytest.mark.parametrize("model", ["stub", "fast_model", "model"])
def test_backends_equal_on_random_inputs(plant, model, discretization):
    # random (q, q̇, τ) sequences, both observers, three models (a stub, the compiled and the Python Baxter)
    m = ConstantInertia([1.3, 0.4]) if model == "stub" else getattr(plant, model)
    rng = np.random.default_rng(21)
    N = 300
    q = np.cumsum(rng.normal(0, 0.02, size=(N, 2)), axis=0)
    qd, tau = rng.normal(0, 1.0, size=(N, 2)), rng.normal(0, 5.0, size=(N, 2))
    for make in (lambda b: MomentumObserver.from_bandwidth(m, 1e-3, [150.0, 90.0], discretization=discretization, backend=b),
                 lambda b: MomentumObserver(m, 1e-3, Q_tau=[1e8, 3e7], R=[1.0, 2.0], A_tau=[-5.0, -1.0],
                                            discretization=discretization, backend=b),
                 lambda b: MomentumResidualObserver(m, 1e-3, [80.0, 40.0], discretization=discretization, backend=b)):
        e_hat, e_x, (a, b) = _equal_backends(make, m, q, qd, tau)
        assert e_hat <= 1e-12 and e_x <= 1e-12, (e_hat, e_x)
        assert _scaled_error(b.tau_hat(), a.tau_hat()) <= 1e-12
        a.x_hat = b.x_hat = a.x_hat + 0.5                    # a state set from outside: eq. (18) again
        assert _scaled_error(b.tau_hat(), a.tau_hat()) <= 1e-12


def _closed_loop(plant, observer, duration, forces):
    """A PD loop on the Baxter whose torque compensates the observer's estimate (τ = G + PD + τ̂):
    the estimate feeds back, so the two backends' runs stay equal only if every step is."""
    plant.clear_forces()
    for f in forces:
        plant.add_force(f)
    plant.reset()
    q0 = plant.q
    kp, kd = np.array([100.0, 30.0]), np.array([20.0, 3.0])
    observer.reset(plant.q, plant.qd)
    tau_prev, tau_hat = np.zeros(2), np.zeros(2)
    log_q, log_hat = [], []
    for k in range(int(round(duration / plant.dt))):
        t = k * plant.dt
        q, qd = plant.q, plant.qd
        if k:
            tau_hat = observer.update(q, qd, tau_prev)
        log_q.append(q)
        log_hat.append(tau_hat)
        q_des = q0 + np.array([0.2 * (1 - np.cos(2 * np.pi * t)), 0.3 * np.sin(2 * np.pi * t / 0.8)])
        tau_prev = plant.step(plant.model.G(q) + kp * (q_des - q) - kd * qd + tau_hat)
    return np.array(log_q), np.array(log_hat)


@pytest.mark.parametrize("kind", ["riccati", "baseline"])
def test_backends_equal_on_a_2s_closed_loop(plant, kind):
    # the observers of Experiment C's configuration (make_observer passes cfg["backend"]), the
    # estimate in the loop, a push from 0.5 s to 1.5 s
    import copy

    from admit_course import experiments
    from admit_course.experiments import admittance as expC
    from admit_course.robot.baxter import ExternalForce

    cfg = copy.deepcopy(experiments.load_config("admittance"))
    runs = {}
    for backend in BACKENDS:
        obs = expC.make_observer(kind, dict(cfg, backend=backend), plant.fast_model, plant.dt)
        assert obs.backend == backend
        runs[backend] = _closed_loop(plant, obs, 2.0, [ExternalForce(force=(0.0, 4.0, -10.0), t_start=0.5, t_end=1.5)])
    (q_a, hat_a), (q_b, hat_b) = runs["numba"], runs["numpy"]
    assert np.abs(hat_a).max() > 1.0                          # the push is seen
    assert _scaled_error(hat_b, hat_a) <= 1e-12
    assert _scaled_error(q_b, q_a) <= 1e-12
    assert expC.make_observer(kind, cfg, plant.fast_model, plant.dt).backend == "numba"   # the default


@pytest.mark.parametrize("model", ["stub", "fast_model", "model"])
def test_backends_raise_the_same_errors(plant, model):
    m = ConstantInertia([1.3, 0.4]) if model == "stub" else getattr(plant, model)
    bad = [((np.nan, 0.0), (0.0, 0.0), (0.0, 0.0)), ((0.0, 0.0), (0.0, np.inf), (0.0, 0.0)),
           ((0.0, 0.0), (0.0, 0.0), (np.nan, 0.0)), ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0)),
           ((np.nan, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0)),        # the first bad argument is named
           ((0.0,), (0.0, 0.0), (0.0, 0.0)), ((0.0, 0.0), (1.5e308, 1.5e308), (0.0, 0.0)), ("ab", (0.0, 0.0), (0.0, 0.0))]
    for discretization in DISCRETIZATIONS:
        obs = {b: MomentumObserver.from_bandwidth(m, 1e-3, 100.0, discretization=discretization, backend=b) for b in BACKENDS}
        for o in obs.values():
            o.reset(np.array([0.1, 0.2]), np.array([0.3, -0.4]))
            o.update(np.array([0.1, 0.2]), np.array([0.2, -0.3]), np.array([1.0, 2.0]))
        for q, qd, tau in bad:
            msgs = {}
            for b, o in obs.items():
                x = o.x_hat.copy()
                for args in ((np.array(q), np.array(qd), np.array(tau)), (list(q), list(qd), list(tau))):
                    with pytest.raises(ObserverError) as err:
                        o.update(*args)
                    msgs.setdefault(b, set()).add(str(err.value))
                np.testing.assert_array_equal(o.x_hat, x)       # a refused step changes nothing
            assert msgs["numba"] == msgs["numpy"], (q, qd, tau, msgs)
        a, b = (o.update(np.array([0.1, 0.2]), np.array([0.1, -0.2]), np.array([0.5, 0.5])) for o in obs.values())
        assert _scaled_error(b, a) <= 1e-12                     # and the next step is the same on both


def test_estimate_offline_checks_the_observers_period_against_the_sample_times():
    model = ConstantInertia([1.0, 1.0])
    N, dt = 50, 1e-3
    q = np.zeros((N, 2))
    t = np.arange(N) * dt
    est = estimate_offline(MomentumObserver(model, dt, Q_tau=1e8, R=1.0), q, q, q, t=t)
    assert est.shape == (N, 2)
    with pytest.raises(ObserverError, match=r"built for dt = 0.002 s but the samples are t\[\d+\] - t\[\d+\] = 0.001 s apart"):
        estimate_offline(MomentumObserver(model, 2 * dt, Q_tau=1e8, R=1.0), q, q, q, t=t)
    with pytest.raises(ObserverError, match=r"t must have shape \(50,\)"):
        estimate_offline(MomentumObserver(model, dt, Q_tau=1e8, R=1.0), q, q, q, t=t[:-1])
