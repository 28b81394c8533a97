"""Tests of admit_course.admittance.models: the static model of eq. (19), the mass-damper-spring
model against python-control, the sign of erratum E4.1, and the stability checks."""
import control
import numpy as np
import pytest

from admit_course.admittance.models import (
    AdmittanceError,
    MassDamperSpringAdmittance,
    StaticAdmittance,
    admittance_state_space,
    check_admittance,
)

Z2 = np.zeros(2)


def test_static_compliant_sign():
    adm = StaticAdmittance([10.0, 40.0], dt=1e-3)
    adm.reset(Z2)
    tau_hat = np.array([2.0, -4.0])
    q_r, qd_r, qdd_r = adm.step(np.array([0.1, 0.2]), Z2, Z2, tau_hat)
    # K_d (q_r − q_d) = −τ̂_ext  (τ_h = −τ_ext, erratum E4.1)
    np.testing.assert_allclose(q_r - [0.1, 0.2], [-0.2, 0.1])
    np.testing.assert_array_equal(qd_r, Z2)  # first step: no difference yet
    paper = StaticAdmittance([10.0, 40.0], dt=1e-3, paper_sign=True)
    np.testing.assert_allclose(paper.modification(tau_hat), [0.2, -0.1])


def test_static_derivatives_by_difference():
    dt = 1e-3
    adm = StaticAdmittance(5.0, dt=dt, n=1)
    adm.reset(np.zeros(1))
    t = np.arange(5) * dt
    out = [adm.step(np.zeros(1), np.zeros(1), np.zeros(1), np.array([-5.0 * ti**2])) for ti in t]
    e = np.array([o[0][0] for o in out])
    np.testing.assert_allclose(e, t**2)
    ed = np.array([o[1][0] for o in out])
    np.testing.assert_allclose(ed[1:], np.diff(t**2) / dt)
    np.testing.assert_allclose(np.array([o[2][0] for o in out])[2:], 2.0, rtol=1e-9)
    still = StaticAdmittance(5.0, dt=dt, n=1, differentiate=False)
    still.reset(np.zeros(1))
    still.step(np.zeros(1), np.zeros(1), np.zeros(1), np.array([1.0]))
    _, qd_r, qdd_r = still.step(np.zeros(1), np.array([0.3]), np.array([0.1]), np.array([2.0]))
    assert qd_r[0] == 0.3 and qdd_r[0] == 0.1


@pytest.mark.parametrize("K", [0.0, -1.0, [10.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]])
def test_static_K_not_positive(K):
    with pytest.raises(AdmittanceError, match="K_d must be positive definite"):
        StaticAdmittance(K, dt=1e-3, n=2)


def test_static_bad_input():
    with pytest.raises(AdmittanceError, match="give n"):
        StaticAdmittance(1.0, dt=1e-3)
    with pytest.raises(AdmittanceError, match="dt must be a finite number > 0, got -1.0"):
        StaticAdmittance(1.0, dt=-1.0, n=1)
    adm = StaticAdmittance([1.0, 2.0], dt=1e-3)
    with pytest.raises(AdmittanceError, match=r"^tau_hat must have shape \(2,\), got \(3,\)$"):
        adm.step(Z2, Z2, Z2, np.zeros(3))
    with pytest.raises(AdmittanceError, match=r"^tau_hat contains non-finite values: \[nan +0\.\]$"):
        adm.step(Z2, Z2, Z2, np.array([np.nan, 0.0]))
    with pytest.raises(AdmittanceError, match=r"^qd_d must have shape \(2,\), got \(1,\)$"):
        adm.step(Z2, [0.0], Z2, Z2)
    mdk = MassDamperSpringAdmittance(1.0, 20.0, 100.0, dt=1e-3, n=2)
    with pytest.raises(AdmittanceError, match=r"^q_d contains non-finite values: \[inf +0\.\]$"):
        mdk.step(np.array([np.inf, 0.0]), Z2, Z2, Z2)
    assert issubclass(AdmittanceError, ValueError)
    with pytest.raises(AdmittanceError, match="Incompatible dimensions of K_d"):
        StaticAdmittance(np.ones((2, 3)), dt=1e-3)


@pytest.mark.parametrize("make, match", [
    (lambda: StaticAdmittance("10", 1e-3, n=2), r"K_d must be numbers \(a scalar, \(n,\) or \(n, n\)\), got '10'"),
    (lambda: StaticAdmittance(None, 1e-3, n=2), r"K_d must be numbers .*got None"),
    (lambda: StaticAdmittance([], 1e-3), r"K_d must have one value per joint at least, got an empty array"),
    (lambda: StaticAdmittance(10.0, 1e-3, n=0), r"n \(the number of joints\) must be an integer >= 1, got 0"),
    (lambda: StaticAdmittance(10.0, 1e-3, n=2.5), r"n \(the number of joints\) must be an integer >= 1, got 2.5"),
    (lambda: StaticAdmittance(10.0, "1e-3", n=2), r"dt must be a finite number > 0, got '1e-3' \(str\)"),
    (lambda: MassDamperSpringAdmittance(1.0, 20.0, 100.0, "0.001", n=2), r"dt must be a finite number > 0, got '0.001'"),
    (lambda: MassDamperSpringAdmittance(1.0, 20.0, 100.0, 1e-3, n="2"), r"n \(the number of joints\) must be an integer"),
    (lambda: MassDamperSpringAdmittance("1", 20.0, 100.0, 1e-3, n=2), r"M_d must be numbers .*got '1'"),
    (lambda: MassDamperSpringAdmittance(1.0, [20.0, "a"], 100.0, 1e-3), r"D_d must be numbers .*got \[20.0, 'a'\]"),
])
def test_arguments_of_the_wrong_kind_are_named(make, match):
    """A string or ``None`` where numbers belong, ``n`` not a positive integer: an error naming the
    argument (a string is never converted)."""
    with pytest.raises(AdmittanceError, match=match):
        make()


def test_mdk_step_response_matches_python_control():
    dt = 1e-3
    M, D, K = np.array([0.5, 0.2]), np.array([8.0, 3.0]), np.array([20.0, 15.0])
    adm = MassDamperSpringAdmittance(M, D, K, dt)
    adm.reset(Z2)
    N = 5000
    tau_ext = np.array([-1.0, 2.0])  # τ_h = −τ_ext
    out = np.array([adm.step(Z2, Z2, Z2, tau_ext)[0] for _ in range(N)])
    t = np.arange(N) * dt
    for j in range(2):
        sys = control.sample_system(control.tf([1.0], [M[j], D[j], K[j]]), dt, method="zoh")
        _, y = control.forced_response(sys, t, -tau_ext[j] * np.ones(N))
        np.testing.assert_allclose(out[:, j], y, atol=1e-10)
    np.testing.assert_allclose(out[-1], -tau_ext / K, rtol=1e-3)  # static gain 1/K_d


def test_mdk_acceleration_consistent_with_model():
    dt = 1e-3
    adm = MassDamperSpringAdmittance(0.3, 4.0, 25.0, dt, n=1)
    adm.reset(np.zeros(1))
    for _ in range(30):
        q_r, qd_r, qdd_r = adm.step(np.zeros(1), np.zeros(1), np.zeros(1), np.array([-1.0]))
    # M ë + D ė + K e = τ_h = 1
    assert abs(0.3 * qdd_r[0] + 4.0 * qd_r[0] + 25.0 * q_r[0] - 1.0) < 1e-12


def test_mdk_eigenvalues_match_python_control():
    M, D, K = 0.5, 2.0, 30.0
    ev = check_admittance(M, D, K, n=1)
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(control.poles(control.tf([1], [M, D, K]))))
    A, B = admittance_state_space(np.diag([M, 1.0]), np.diag([D, 1.0]), np.diag([K, 1.0]))
    assert A.shape == (4, 4) and B.shape == (4, 2)


def test_mdk_stability_decided_by_eigenvalues():
    # an indefinite (coupled) D_d can be stable: accepted, eigenvalues in the left half-plane
    D = np.array([[1.036, 1.444], [1.444, 1.646]])
    assert np.linalg.eigvalsh(D).min() < 0
    adm = MassDamperSpringAdmittance([1.0, 1.0], D, [1.0, 4.0], 1e-3)
    assert adm.eigenvalues.real.max() < 0
    np.testing.assert_allclose(np.sort_complex(adm.eigenvalues),
                               np.sort_complex(control.poles(control.ss(adm.A, adm.B, np.eye(4), 0))))


@pytest.mark.parametrize("D", [0.0, -1.0, [2.0, -0.1]])
def test_mdk_unstable(D):
    with pytest.raises(AdmittanceError, match="unstable admittance"):
        MassDamperSpringAdmittance([1.0, 1.0], D, [10.0, 10.0], 1e-3)


@pytest.mark.parametrize("K", [0.0, [10.0, -1.0]])
def test_mdk_K_not_positive(K):
    with pytest.raises(AdmittanceError, match="K_d must be positive definite"):
        MassDamperSpringAdmittance([1.0, 1.0], [2.0, 2.0], K, 1e-3)


def test_mdk_M_not_positive():
    with pytest.raises(AdmittanceError, match="M_d must be positive definite"):
        MassDamperSpringAdmittance([1.0, -1.0], [2.0, 2.0], [1.0, 1.0], 1e-3)


def _mdk_run(adm, inputs):
    """``adm``'s outputs and state over a sequence of ``(q_d, qd_d, qdd_d, tau_hat)``."""
    adm.reset(inputs[0][0])
    out = []
    for step in inputs:
        out.append(np.concatenate([*adm.step(*step), adm.x]))
    return np.array(out)


@pytest.mark.parametrize("n", [1, 2, 7])
@pytest.mark.parametrize("dense", [False, True])
def test_mdk_compiled_step_equals_the_readable_one(n, dense):
    """The compiled step (backend "numba") against the readable one ("numpy") on random inputs,
    diagonal and coupled (dense) parameters: equal to 1e-12 of the largest value (BLAS may sum a
    product in another order than the compiled loop)."""
    rng = np.random.default_rng(n + 10 * dense)
    if dense:
        A = rng.standard_normal((n, n))
        M, D, K = A @ A.T + n * np.eye(n), 10.0 * np.eye(n) + 0.1 * (A + A.T), 50.0 * np.eye(n) + A @ A.T
    else:
        M, D, K = rng.uniform(0.2, 2.0, n), rng.uniform(2.0, 20.0, n), rng.uniform(5.0, 50.0, n)
    inputs = [tuple(rng.standard_normal(n) * s for s in (0.5, 1.0, 5.0, 10.0)) for _ in range(300)]
    runs = {b: _mdk_run(MassDamperSpringAdmittance(M, D, K, 1e-3, backend=b), inputs) for b in ("numba", "numpy")}
    np.testing.assert_allclose(runs["numba"], runs["numpy"], rtol=0, atol=1e-12 * np.abs(runs["numpy"]).max())


def test_mdk_compiled_step_refuses_what_the_readable_one_refuses():
    """The compiled step leaves a bad input to the readable step's checks: same message, and a
    list where an array belongs is converted as before."""
    mdk = MassDamperSpringAdmittance(1.0, 20.0, 100.0, dt=1e-3, n=2, backend="numba")
    with pytest.raises(AdmittanceError, match=r"^q_d contains non-finite values: \[inf +0\.\]$"):
        mdk.step(np.array([np.inf, 0.0]), Z2, Z2, Z2)
    with pytest.raises(AdmittanceError, match=r"^tau_hat must have shape \(2,\), got \(3,\)$"):
        mdk.step(Z2, Z2, Z2, np.zeros(3))
    a = mdk.step(Z2, [0.0, 0.0], Z2, np.array([1.0, -1.0]))
    mdk.reset(Z2)
    np.testing.assert_array_equal(np.array(a), np.array(mdk.step(Z2, Z2, Z2, np.array([1.0, -1.0]))))
    with pytest.raises(AdmittanceError, match="backend must be one of"):
        MassDamperSpringAdmittance(1.0, 20.0, 100.0, dt=1e-3, n=2, backend="C")
