"""Public tests of exercise 05 (``admit_course/exercises/ex05_rbfnn.py``).

Tolerances: ``gaussian_basis`` within 1e-12 + 1e-9 relative of
``exp(-cdist(z, centres)**2 / widths**2)`` (scipy); ``weight_update`` within 1e-12 + 1e-10
relative of the einsum form of eq. (40) (sign corrected, errata E5.5). Points: 1 + 2 and 1 + 2
(both ungraded warm-ups).

``smallest_leak`` (graded, design): the law of eq. (40) is stepped at 1 kHz from ``Ŵ = 0`` with
the student's constant regressor and velocity offset (drawn from the student id): with the
answer's ``γ`` the largest ``‖Ŵ‖`` over the run is at most ``W_max`` (plus 0.1 %), with a ``γ``
2 % smaller it exceeds ``W_max``. Points: 3.
"""
import numpy as np
from scipy.spatial.distance import cdist

from admit_course.grading.cases import Case, close, pytest_tests, satisfies
from admit_course.grading.students import student_rng


def basis_oracle(z, centres, widths):
    return np.exp(-cdist(z[None, :], centres, "sqeuclidean")[0] / widths**2)


def at_centre():
    c = np.array([[0.0, 0.0], [1.0, -1.0], [0.5, 2.0]])
    return [dict(z=c[1].copy(), centres=c, widths=np.array([1.0, 0.7, 2.0]))]


def random_basis(seed=505, count=8):
    rng = np.random.default_rng(seed)
    return [dict(z=rng.uniform(-1, 1, size=2), centres=rng.uniform(-1, 1, size=(25, 2)),
                 widths=rng.uniform(0.3, 1.5, size=25)) for _ in range(count)]


def update_oracle(W, S, e_v, theta, gamma, dt):
    # eq. (40) with the regressor sign corrected (errata E5.5)
    return W - dt * theta * (np.einsum("i,j->ij", S, e_v) + gamma * W)


def zero_error():
    rng = student_rng(WU, "zero")
    return [dict(W=rng.normal(size=(9, 2)), S=rng.uniform(size=9), e_v=np.zeros(2),
                 theta=20.0, gamma=0.1, dt=1e-3)]


def random_update(seed=None, count=8):
    rng = np.random.default_rng(seed) if seed is not None else student_rng(WU, "random")
    return [dict(W=rng.normal(size=(16, 2)), S=rng.uniform(size=16), e_v=rng.normal(size=2),
                 theta=float(rng.uniform(1, 50)), gamma=float(rng.uniform(0.01, 1)), dt=1e-3)
            for _ in range(count)]


GB = "ex05_rbfnn.gaussian_basis"
WU = "ex05_rbfnn.weight_update"
CASES = [
    Case(GB, "equals 1 at its own centre", 1, at_centre, close(basis_oracle, rtol=1e-9)),
    Case(GB, "random inputs against scipy cdist", 2, random_basis, close(basis_oracle, rtol=1e-9)),
    Case(WU, "zero error: weights decay by (1 - dt theta gamma)", 1, zero_error,
         close(lambda W, theta, gamma, dt, **kw: W * (1 - dt * theta * gamma), rtol=1e-10)),
    Case(WU, "random inputs against the einsum form", 2, random_update,
         close(update_oracle, rtol=1e-10)),
]



# ----------------------------------------------------------------------------- the leak
SL = "ex05_rbfnn.smallest_leak"
#: the smaller gain tried: with (1 - SHORT) gamma the bound must be exceeded
SHORT = 0.02


def largest_norm(S, e_v, theta, gamma, T, dt=1e-3):
    """max over the run of the Frobenius norm of Ŵ, the law of eq. (40) stepped from 0.

    With S and e_v held, every step keeps Ŵ a multiple of the push S e_vᵀ: from Ŵ_0 = 0,
    Ŵ_k = c_k S e_vᵀ with c_{k+1} = c_k - dt θ (1 + γ c_k) (Ŵ_{k+1} = Ŵ_k - dt θ (S e_vᵀ + γ Ŵ_k)),
    so |Ŵ_k| = |c_k| |S e_vᵀ| and the law is stepped on the one number c."""
    S, e_v = np.asarray(S, float), np.asarray(e_v, float)
    push = float(np.linalg.norm(np.einsum("i,j->ij", S, e_v)))
    c, peak, rate = 0.0, 0.0, dt * float(theta)
    for _ in range(int(round(T / dt))):
        c = c - rate * (1.0 + gamma * c)
        peak = max(peak, abs(c))
    return peak * push


def leak_bounds(inp, out):
    try:
        gamma = float(out)
    except (TypeError, ValueError):
        return f"expected a number, got {str(out)[:100]}"
    if not (0 < gamma < 1.0 / (1e-3 * inp["theta"])):
        return f"gamma = {gamma:g} is not in (0, 1/(dt theta)) (the explicit step is unstable beyond)"
    args = dict(S=inp["S"], e_v=inp["e_v"], theta=inp["theta"], T=inp["T"])
    peak = largest_norm(gamma=gamma, **args)
    if not (peak <= inp["W_max"] * 1.001):
        return f"with gamma = {gamma:.5g} the weights reach |W| = {peak:.5g} > W_max = {inp['W_max']:g}"
    peak = largest_norm(gamma=(1 - SHORT) * gamma, **args)
    if not (peak > inp["W_max"]):
        return (f"with gamma {SHORT:.0%} smaller the weights stay within W_max too (|W| <= {peak:.5g}): "
                "a smaller leak suffices")
    return None


def my_leak():
    from admit_course.grading.problems import problem
    return [problem(SL)]


CASES += [
    Case(SL, "your arm and offset: the weights stay within W_max, and not with 2 % less leak", 3,
         my_leak, satisfies(leak_bounds), kind="correct"),
]

test_public = pytest_tests(CASES)
