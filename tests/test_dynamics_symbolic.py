"""The sympy closed form (admit_course.dynamics_symbolic) against the numeric model."""
import numpy as np
import pytest
import sympy as sp

from admit_course.dynamics_symbolic import compile_dynamics, symbolic_dynamics


@pytest.fixture(scope="module")
def sym(baxter):
    return symbolic_dynamics(baxter.model)


def test_compiled_matches_numeric_model(baxter):
    fast = baxter.fast_model
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, qd = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)
        M, C, G = fast.terms(q, qd)
        assert np.abs(M - baxter.model.M(q)).max() <= 1e-12
        assert np.abs(C - baxter.model.C(q, qd)).max() <= 1e-12
        assert np.abs(G - baxter.model.G(q)).max() <= 1e-12
        assert np.allclose(fast.M(q), M, atol=0) and np.allclose(fast.G(q), G, atol=0)
        assert np.allclose(fast.C(q, qd), C, atol=0)


def test_mdot_equals_c_plus_ct_symbolically(sym):
    # eq. (8): Ṁ = Σ_k ∂M/∂q_k q̇_k = C + Cᵀ, as an identity in q and q̇
    M = sym.in_q(sym.M)
    Mdot = sum((M.diff(qk) * qdk for qk, qdk in zip(sym.q, sym.qd)), sp.zeros(2, 2))
    C = sym.in_q(sym.C)
    R = (Mdot - C - C.T).applyfunc(lambda e: sp.expand(sp.expand_trig(e)))
    f = sp.lambdify(list(sym.q) + list(sym.qd), R, "numpy")
    rng = np.random.default_rng(5)
    for _ in range(5):
        assert np.abs(np.array(f(*rng.uniform(-3, 3, 4)), float)).max() <= 1e-12


def test_gravity_is_gradient_of_potential(sym, baxter):
    V = sp.lambdify(sym.q, sym.in_q(sym.V), "math")
    q, h = np.array([0.4, -0.7]), 1e-6
    G_fd = [(V(*(q + h * e)) - V(*(q - h * e))) / (2 * h) for e in np.eye(2)]
    assert np.allclose(G_fd, baxter.model.G(q), atol=1e-7)


def test_compiled_rejects_bad_input(baxter):
    with pytest.raises(ValueError, match="finite"):
        baxter.fast_model.G([np.nan, 0.0])
    with pytest.raises(ValueError, match="qd"):
        baxter.fast_model.terms([0.0, 0.0], [0.0])


def test_too_many_joints_is_refused():
    from admit_course.baxter import Baxter

    with Baxter(active=("s0", "s1", "e0", "e1")) as b:
        with pytest.raises(ValueError, match="too large"):
            symbolic_dynamics(b.model)
        assert b.fast_model is b.model  # documented fallback
