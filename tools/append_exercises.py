#!/usr/bin/env python
"""Place the exercise cells in course notebooks, each after the section that teaches its idea (idempotent).

Usage::

    python tools/append_exercises.py notebooks/01_geometry_vector.ipynb [more.ipynb ...]
    python tools/append_exercises.py --no-execute notebooks/0*.ipynb

For each notebook ``NN_*.ipynb`` whose number has exercises (see
``admit_course.grading.registry.ALL_EXERCISES``: graded ones and ungraded warm-ups), every
earlier exercise cell (any cell tagged ``exercise`` or ``exercise-check``) is removed, then,
per exercise, three cells are inserted at the end of the section named in :data:`ANCHORS` (the
markdown heading ``## …`` that teaches the idea; the section ends before the next ``## ``
heading), or at the end of the notebook for an exercise without an anchor:

1. a markdown cell (tag ``exercise``): the task, the frozen signature, how it is graded
   (:data:`CONTENT`; :data:`OVERRIDES` where the default wording of the last two does not fit);
2. a code cell (tag ``exercise``): imports the exercise and compares it with the package's own
   function where the package has one (or with an independent computation);
3. a code cell (tag ``exercise-check``): ``check("<exercise>")``, one line per public test.

The appended code cells are self-contained (their own imports), so by default only they are
executed (in a fresh kernel, in the notebook's folder) and their outputs stored; the other
cells and their outputs are left exactly as they were. ``--no-execute`` skips that.
Running the script twice gives the same notebook.

In the student release (``python -m admit_course.grading release``) the two code cells
raise ``NotImplementedError`` until the student fills the exercise in; the release builder
tags them ``raises-exception`` for nbval.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from admit_course.grading.registry import ALL_EXERCISES  # noqa: E402

TAGS = ("exercise", "exercise-check")

# ----------------------------------------------------------------------------- cell sources
#: per exercise: (what to do, in markdown; the comparison cell's code)
CONTENT: dict[str, tuple[str, str]] = {
    "ex01_angles.vector_angle": (
        "Implement the vector-angle formula, eq. (2): the angle in `[0, π]` between two 3-vectors, "
        "with a `ValueError` for a zero-length, non-finite or wrongly shaped vector. Mind the "
        "round-off near 0 and π (clip the cosine, or use `atan2`).",
        '''import numpy as np
from admit_course.teleop import geometry
from admit_course.exercises.ex01_angles import vector_angle

rng = np.random.default_rng(1)
pairs = rng.normal(size=(6, 2, 3))
mine = np.array([vector_angle(a, b) for a, b in pairs])
package = np.array([geometry.vector_angle(a, b) for a, b in pairs])
np.testing.assert_allclose(mine, package, atol=1e-9)
print("vector_angle == admit_course.teleop.geometry.vector_angle on 6 random pairs:", np.round(mine, 4))'''),
    "ex01_angles.plane_angle": (
        "Implement the signed angle between the half-planes `(axis, a)` and `(axis, b)`: the "
        "rotation about `axis` (right-hand rule) taking one onto the other, in `(−π, π]` "
        "(any answer 2π apart is accepted). Use `atan2` of the components perpendicular to the "
        "axis, so the sign survives; `ValueError` when a plane is undefined.",
        '''import numpy as np
from admit_course.teleop import geometry
from admit_course.exercises.ex01_angles import plane_angle

rng = np.random.default_rng(3)
for _ in range(6):
    axis, a, b = rng.normal(size=(3, 3))
    mine, package = plane_angle(axis, a, b), float(geometry.plane_angle(axis, a, b))
    assert abs((mine - package + np.pi) % (2 * np.pi) - np.pi) < 1e-9, (mine, package)
    print(f"plane_angle = {mine:+.4f} rad == admit_course.teleop.geometry.plane_angle")'''),
    "ex01_angles.wrist_coefficients": (
        "Solve eqs. (3b)–(3d) for `k1, k2`: `X5 = k1·BI + k2·BK` perpendicular to the forearm "
        "`AB` with `|X5| = 1`. Either of the two solutions `±(k1, k2)` is accepted; degenerate "
        "inputs (no unique solution) raise `ValueError`.",
        '''import numpy as np
from admit_course.teleop import geometry
from admit_course.exercises.ex01_angles import wrist_coefficients

rng = np.random.default_rng(2)
for _ in range(5):
    BI, BK, AB = rng.normal(size=(3, 3))
    k = np.array(wrist_coefficients(BI, BK, AB))
    k_pkg = np.array(geometry.wrist_k(BI, BK, AB), dtype=float)
    if k @ k_pkg < 0:          # the other root: same wrist vector up to sign
        k = -k
    np.testing.assert_allclose(k, k_pkg, rtol=1e-9, atol=1e-12)
    x5 = k[0] * BI + k[1] * BK
    assert abs(x5 @ AB) < 1e-9 and abs(np.linalg.norm(x5) - 1) < 1e-9
print("wrist_coefficients == admit_course.teleop.geometry.wrist_k (up to the sign) on 5 random hands")'''),
    "ex02_momentum.momentum_input": (
        "Implement `u = τ + Cᵀ q̇ − G` (eq. 12), the known input of the momentum dynamics "
        "`ṗ = u − τ_ext` (eq. 11), from `τ`, the Coriolis matrix `C`, `q̇` and `G`.",
        '''import numpy as np
from admit_course.robot.baxter import Baxter
from admit_course.estimation.observer import momentum_input as package_momentum_input
from admit_course.exercises.ex02_momentum import momentum_input

plant = Baxter()               # the paper's two active joints e1, w0
model = plant.model
q, qd, tau = np.array([0.3, -0.4]), np.array([0.8, -1.1]), np.array([2.0, -1.5])
M, C, G = model.terms(q, qd)
plant.close()
mine = momentum_input(tau, C, qd, G)
np.testing.assert_allclose(mine, package_momentum_input(model, q, qd, tau), rtol=1e-12, atol=1e-12)
print("u =", mine, "== admit_course.estimation.observer.momentum_input on the Baxter model")'''),
    "ex03_observer.riccati_gain": (
        "For one joint (`A = [[0, −1], [0, a_τ]]`, `C = [1, 0]`, `Q = diag(0, q_τ)`, `R = r`) "
        "return the observer gain `L` (eq. 15) and the solution `P` of the filter ARE (eq. 16). "
        "A closed form, the Hamiltonian, or scipy are all fine.",
        '''import numpy as np
from admit_course.estimation.observer import momentum_state_space, observer_gain, process_noise
from admit_course.exercises.ex03_observer import riccati_gain

for a_tau in (0.0, -2.0):
    for q_tau, r in ((1e4, 1e-3), (1e8, 1.0)):
        A, B, C = momentum_state_space(1, A_tau=a_tau if a_tau else None)
        L_pkg, P_pkg = observer_gain(A, C, process_noise(q_tau, 1), np.array([[r]]))
        L, P = riccati_gain(a_tau, q_tau, r)
        np.testing.assert_allclose(np.ravel(L), np.ravel(L_pkg), rtol=1e-7)
        np.testing.assert_allclose(P, P_pkg, rtol=1e-7, atol=1e-9 * np.abs(P_pkg).max())
        print(f"a_tau={a_tau:5.1f} q_tau={q_tau:8.0e} r={r:6.0e}: L = {np.round(np.ravel(L), 3)}"
              " == admit_course.estimation.observer.observer_gain")'''),
    "ex03_observer_fix.observer_step": (
        "A colleague's explicit-Euler step of the per-joint observer of eq. (14) with the gain of "
        "eq. (15), `_observer_step_as_given` in the exercise module, makes the estimate diverge. It "
        "holds **two** mistakes, and either one alone makes the observer unstable: find them "
        "(compare it with the scheme in the docstring) and write the corrected step "
        "`observer_step(p_hat, tau_hat, p, u, L1, L2, a_tau, dt) -> (p_hat_next, tau_hat_next)`: "
        "`p̂ ← p̂ + dt (u − τ̂ + L1 (p − p̂))`, `τ̂ ← τ̂ + dt (a_τ τ̂ + L2 (p − p̂))`, joint-wise, both "
        "from the values at the start of the step, with a `ValueError` for different shapes, a "
        "non-finite value, `dt ≤ 0` or an `a_τ > 0`. Leave the colleague's function as it is. "
        "A diagnostic: the step is affine in `(p̂, τ̂)`, and the iteration is stable only if the "
        "spectral radius of its matrix is below 1; for explicit Euler that matrix is "
        "`I + dt (A − L C)`.",
        '''import numpy as np
from admit_course.estimation.observer import momentum_state_space, observer_gain, process_noise
from admit_course.exercises.ex03_observer_fix import _observer_step_as_given, observer_step
from admit_course.grading import plants
from admit_course.grading.drivers import observer_run

# the Riccati gain of warm-up 03.a (a_tau = 0, q_tau = 1e4, r = 1e-3) on both joints
A, B, C = momentum_state_space(1)
L, _ = observer_gain(A, C, process_noise(1e4, 1), np.array([[1e-3]]))
gain = dict(L1=np.full(2, L[0, 0]), L2=np.full(2, L[1, 0]), a_tau=np.zeros(2))
data = plants.observer_data(seed=3, push=(1.0, -0.5))       # a two-joint arm, pushed from 0.3 s on
t, truth, dt = data["t"], data["tau_ext"], data["dt"]


def spectral_radius(step):
    """Of the matrix of one step in (p_hat, tau_hat) of one joint (the step is affine in them)."""
    fixed = dict(p=np.zeros(1), u=np.zeros(1), L1=gain["L1"][:1], L2=gain["L2"][:1], a_tau=np.zeros(1), dt=dt)
    x0 = np.ravel(step(p_hat=np.zeros(1), tau_hat=np.zeros(1), **fixed))
    cols = [np.ravel(step(p_hat=np.eye(2)[j, :1], tau_hat=np.eye(2)[j, 1:], **fixed)) - x0 for j in range(2)]
    return max(abs(np.linalg.eigvals(np.column_stack(cols))))


with np.errstate(over="ignore", invalid="ignore"):          # the given step overflows
    given = observer_run(_observer_step_as_given, data["p"], data["u"], dt=dt, **gain)
off = np.nonzero(~(np.abs(given) <= 1e3).all(axis=1))[0][0]
print(f"given step: spectral radius {spectral_radius(_observer_step_as_given):.3f}; "
      f"|tau_hat| passes 1e3 N m at t = {t[off]:.3f} s")
mine = observer_run(observer_step, data["p"], data["u"], dt=dt, **gain)
np.testing.assert_allclose(mine, plants.observer_reference_run(data["p"], data["u"], dt=dt, **gain),
                           rtol=1e-9, atol=1e-9 * np.abs(mine).max())
euler = max(abs(1.0 + dt * np.linalg.eigvals(A - L @ C)))
late = t >= 0.5
print(f"your step:  spectral radius {spectral_radius(observer_step):.4f} "
      f"(max |1 + dt eig(A - L C)| = {euler:.4f}); the estimate == the documented observer's, and from "
      f"0.5 s on within {np.abs(mine[late] - truth[late]).max() * 1e3:.2f} mN m of the push "
      f"({truth[-1, 0]:g}, {truth[-1, 1]:g}) N m")'''),
    "ex03_observer_fix.longest_period": (
        "A second colleague's observer uses the documented step (the one you fixed above), with "
        "a gain `L = [L1, L2]` tuned by hand on a joint with the torque model `a_τ`, at a "
        "control period `dt`, and its estimate diverges. Nothing is wrong in the code: the "
        "period is too long for the gain. Find the longest period at which this observer "
        "converges: `longest_period(L1, L2, a_tau, dt) -> dt_max` (s). Hints: subtract the step "
        "from the true momentum dynamics to get the estimation error's recursion (the data drop "
        "out); which eigenvalues does its matrix have, and where must `1 + dt λ` lie?",
        '''import numpy as np
from admit_course.grading import plants
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex03_observer_fix import longest_period

mine = my_problem("ex03_observer_fix.longest_period")
dt_max = longest_period(**mine)
gain = {k: np.full(2, float(mine[k])) for k in ("L1", "L2", "a_tau")}
for label, dt_try in (("the colleague's", mine["dt"]), ("3 % above yours", 1.03 * dt_max),
                      ("3 % below yours", 0.97 * dt_max)):
    data = plants.observer_data(seed=11, T=3000 * dt_try, dt=dt_try, t_push=100 * dt_try, push=(1.0, -0.5))
    with np.errstate(over="ignore", invalid="ignore"):
        est = plants.observer_reference_run(data["p"], data["u"], dt=dt_try, **gain)
    big = np.abs(est) > 1e3
    verdict = (f"diverges (|tau_hat| passes 1e3 N m at step {np.nonzero(big.any(axis=1))[0][0]})" if big.any()
               else f"converges (tau_hat -> {est[-1, 0]:.3f}, {est[-1, 1]:.3f} N m; push 1, -0.5)")
    print(f"{label:16s} period {dt_try * 1e3:7.4f} ms: {verdict}")'''),
    "ex03_riccati_symbolic.closed_form_gain": (
        "Warm-up 03.a solves the filter ARE (eq. 16) numerically, section 2 by hand for "
        "`A_τ = 0`. Derive it for an observer of the force `f` (N) a person applies at a handle "
        "`ℓ = lever_cm/100` m from the joint, modelled as `ḟ = a f + w_f` with `a < 0`: one "
        "joint, state `[p, f]`, `A = [[0, direction·ℓ], [0, a]]` (`direction = +1` if your "
        "push accelerates the joint, `−1` if it resists it, the paper's sign), `C = [1, 0]`, "
        "`Q = diag(0, q)`, `R = r`. Write `P = [[p1, p2], [p2, p3]]`, take the three scalar "
        "equations of `A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0`, eliminate `p2`, `p3` and keep the root "
        "for which `P` is positive definite. `closed_form_gain(lever_cm, direction) -> (L1, L2)` "
        "returns `L = P Cᵀ R⁻¹` (eq. 15) for your handle as two sympy expressions in the module's "
        "symbols `a` (negative), `q` and `r` (positive) only; any form equal to the solution "
        "counts. Check yourself: at `a = 0`, `ℓ = 1`, `direction = −1` they reduce to section 2's "
        "`[√2 ω, −ω²]`, `ω = (q/r)^(1/4)`.",
        '''import numpy as np
import scipy.linalg
import sympy as sp
from admit_course.estimation.observer import observer_gain
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex03_riccati_symbolic import a, closed_form_gain, q, r

mine = my_problem("ex03_riccati_symbolic.closed_form_gain")
ell = mine["lever_cm"] / 100
L1, L2 = closed_form_gain(**mine)
assert (L1.free_symbols | L2.free_symbols) <= {a, q, r}, "use only the module's symbols a, q, r"
for av, qv, rv in ((-0.5, 1e4, 1e-3), (-5.0, 1e3, 1e-3), (-2.0, 1e8, 1.0)):
    at = {a: sp.Float(av, 30), q: sp.Float(qv, 30), r: sp.Float(rv, 30)}
    values = np.array([complex(sp.N(L.subs(at), 30)) for L in (L1, L2)])
    assert np.all(np.abs(values.imag) <= 1e-12 * np.abs(values.real)), f"complex at {at}: {values}"
    values = values.real
    A = np.array([[0.0, mine["direction"] * ell], [0.0, av]])     # your handle's state matrix
    C = np.array([[1.0, 0.0]])
    L_pkg, _ = observer_gain(A, C, np.diag([0.0, qv]), np.array([[rv]]))
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, qv]), np.array([[rv]]))
    np.testing.assert_allclose(values, np.ravel(L_pkg), rtol=1e-8)
    np.testing.assert_allclose(values, np.ravel(P @ C.T) / rv, rtol=1e-8)
    print(f"a={av:5.1f} q={qv:6.0e} r={rv:6.0e}: L = {np.round(values, 3)} == observer_gain == scipy's ARE")
omega = (q / r) ** sp.Rational(1, 4)
limit = [sp.simplify(sp.limit(L, a, 0, "-")) for L in (L1, L2)]
print("a -> 0: L1 ->", limit[0], ", L2 ->", limit[1], "(sympy)")'''),
    "ex04_admittance.admittance_step": (
        "One semi-implicit Euler step of `M_d δ̈ + D_d δ̇ + K_d δ = τ_h` (eq. 19 with inertia and "
        "damping, `δ = q_r − q_d`, `τ_h = −τ̂_ext`), element-wise per joint, with `ValueError` "
        "for non-physical parameters.",
        '''import numpy as np
from admit_course.admittance.models import MassDamperSpringAdmittance
from admit_course.exercises.ex04_admittance import admittance_step

M_d, D_d, K_d, dt = np.array([0.5, 0.5]), np.array([10.0, 10.0]), np.array([40.0, 40.0]), 1e-3
tau_ext_hat = np.array([0.0, -2.0])        # a push on w0 only, in the sign of eq. (4)
adm = MassDamperSpringAdmittance(M_d, D_d, K_d, dt)   # exact zero-order-hold discretization
adm.reset(np.zeros(2))
e, ed = np.zeros(2), np.zeros(2)
worst = 0.0
for k in range(2000):
    q_r, _, _ = adm.step(np.zeros(2), np.zeros(2), np.zeros(2), tau_ext_hat)
    worst = max(worst, np.abs(q_r - e).max())           # package x_k vs ours x_k
    e, ed = admittance_step(e, ed, -tau_ext_hat, M_d, D_d, K_d, dt)
static = -tau_ext_hat / K_d + 0.0   # (+ 0.0: no "-0.")
assert worst < 0.02 * np.abs(static).max(), worst     # Euler vs exact: O(dt)
np.testing.assert_allclose(e, static, atol=1e-4)
print(f"2 s step response: max |ours - package| = {worst:.2e} rad; final e = {np.round(e, 5)} ~ K_d^-1 tau_h = {static}")'''),
    "ex04_admittance_design.design_admittance": (
        "A designer specifies how the arm should feel: the stiffness `K_d` (the bend `τ_h/K_d` a "
        "lasting push leaves), the damping ratio `ζ = D_d/(2√(K_d M_d))` and the 5 % settling "
        "time `t_s` of the bend after a constant push from rest. "
        "`design_admittance(K_d, settling_time, zeta=1.0) -> (M_d, D_d)` returns the virtual "
        "inertia and damping of eq. (19) that give exactly that. With `ω_n = √(K_d/M_d)` the step "
        "response depends on `ω_n t` and `ζ` only, so `t_s = c(ζ)/ω_n`: find `c(ζ)` numerically "
        "(`c(1) ≈ 4.744`; for `ζ < 1` the last exit from the ±5 % band may be a peak of the "
        "oscillation, not the envelope). `ValueError` for a non-finite value, `K_d ≤ 0`, "
        "`t_s ≤ 0` or `ζ` outside `[0.3, 3]`.",
        '''import numpy as np
from admit_course.admittance.models import MassDamperSpringAdmittance
from admit_course.loop import metrics
from admit_course.exercises.ex04_admittance_design import design_admittance

K_d, t_s, dt = 40.0, 0.5, 1e-3
tau_ext_hat = np.array([-2.0])         # a constant push: tau_h = 2 N m, in the sign of eq. (4)
static = -tau_ext_hat[0] / K_d         # the bend it leaves, rad
t = np.arange(0.0, 4 * t_s, dt)
for zeta in (0.6, 1.0, 1.5):
    M_d, D_d = design_admittance(K_d=K_d, settling_time=t_s, zeta=zeta)
    adm = MassDamperSpringAdmittance([M_d], [D_d], [K_d], dt)   # exact zero-order-hold discretization
    adm.reset(np.zeros(1))
    e = np.array([adm.step(np.zeros(1), np.zeros(1), np.zeros(1), tau_ext_hat)[0][0] for _ in t])
    settle = metrics.settling_time(t, e - static)[0]           # 5 % of |e(0) - static| = static
    over = metrics.overshoot_pct(t, e - static)[0]
    theory = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
    assert np.isclose(D_d / (2 * np.sqrt(K_d * M_d)), zeta), "D_d does not give the damping ratio zeta"
    assert abs(settle - t_s) <= 0.01 * t_s + dt and abs(over - theory) <= 0.5, (settle, over)
    print(f"zeta={zeta:3.1f}: M_d = {M_d:.4f} kg m2, D_d = {D_d:.3f} N m s/rad -> settles at {settle:.3f} s "
          f"(asked {t_s} s), overshoot {over:.2f} % (theory {theory:.2f} %), e -> {e[-1]:.4f} rad = tau_h/K_d")'''),
    "ex05_rbfnn.gaussian_basis": (
        "Implement the Gaussian basis of eq. (21), `s_i(z) = exp(−‖z − u_i‖² / b_i²)` (widths `b_i`: the paper writes σ_i, the course keeps σ for the funnel), for "
        "centres `(l, m)` and widths `(l,)`.",
        '''import numpy as np
from admit_course.control.rbfnn import rbf_features
from admit_course.exercises.ex05_rbfnn import gaussian_basis

rng = np.random.default_rng(5)
centres, widths = rng.uniform(-1, 1, (30, 2)), rng.uniform(0.3, 1.0, 30)
for z in rng.uniform(-1, 1, (4, 2)):
    np.testing.assert_allclose(gaussian_basis(z, centres, widths), rbf_features(z, centres, widths),
                               rtol=1e-12)
print("gaussian_basis == admit_course.control.rbfnn.rbf_features (30 nodes, 4 inputs)")'''),
    "ex05_rbfnn.weight_update": (
        "One explicit Euler step of the σ-modification law for `Ŵ_G` with the course's "
        "corrected sign (eq. 40, errata E5.5): `Ŵ ← Ŵ − dt·Θ (S e_vᵀ + γ Ŵ)`.",
        '''import numpy as np
from admit_course.exercises.ex05_rbfnn import weight_update

# the controller (admit_course.control.adaptive) applies this law inside its step; here it is
# checked against eq. (40) written with einsum, and the sigma-modification's pull toward 0 is shown
rng = np.random.default_rng(6)
W, S, e_v = rng.normal(size=(9, 2)), rng.uniform(size=9), rng.normal(size=2)
theta, gamma, dt = 20.0, 0.1, 1e-3
expected = W - dt * theta * (np.einsum("i,j->ij", S, e_v) + gamma * W)
np.testing.assert_allclose(weight_update(W, S, e_v, theta, gamma, dt), expected, rtol=1e-12)
Wk = W.copy()
for _ in range(1000):                  # zero error: only the sigma term acts
    Wk = weight_update(Wk, S, np.zeros(2), theta, gamma, dt)
print(f"|W| = {np.linalg.norm(W):.3f} -> {np.linalg.norm(Wk):.3f} after 1 s at e_v = 0 "
      f"(|W| exp(-theta gamma t) = {np.linalg.norm(W) * np.exp(-theta * gamma):.3f})")'''),
    "ex05_rbfnn.smallest_leak": (
        "The σ-modification term `−Θ γ Ŵ` of eq. (40) is there for an error the network cannot "
        "learn away. Hold the arm still at one pose (the regressor `S` is constant) with a "
        "velocity sensor whose offset leaves a constant `e_v`: without the leak (`γ = 0`) the "
        "law integrates `S e_vᵀ` for ever and the weights drift without bound. Design the leak: "
        "`smallest_leak(S, e_v, theta, W_max, T) -> gamma`, the smallest `γ` for which the "
        "largest Frobenius norm `‖Ŵ‖` over a `T`-second run from `Ŵ = 0`, the law stepped at "
        "1 kHz, stays at most `W_max`. How does `‖Ŵ(t)‖` evolve for a constant `S e_vᵀ`, and "
        "where over the run is it largest?",
        '''import numpy as np
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex05_rbfnn import smallest_leak, weight_update

mine = my_problem("ex05_rbfnn.smallest_leak")
gamma = smallest_leak(**mine)
W_start = np.zeros((len(mine["S"]), len(mine["e_v"])))
for label, g in (("no leak", 1e-12), ("2 % less leak", 0.98 * gamma), ("your leak", gamma)):
    W, peak = W_start, 0.0
    for _ in range(int(round(mine["T"] / 1e-3))):
        W = weight_update(W, mine["S"], mine["e_v"], mine["theta"], g, 1e-3)
        peak = max(peak, np.linalg.norm(W))
    print(f"{label:14s} gamma = {g:9.3g}: largest |W| over {mine['T']:g} s = {peak:8.4f} "
          f"({'within' if peak <= mine['W_max'] else 'above'} W_max = {mine['W_max']:g})")'''),
    "ex06_performance.performance_bound": (
        "Implement the performance function `ρ(t) = (ρ0 − ρ∞) e^{−pt} + ρ∞` (eq. 26) for "
        "scalar or array `t`, with `ValueError` for `ρ∞ ≤ 0`, `ρ0 ≤ ρ∞`, `p ≤ 0` or `t < 0`.",
        '''import numpy as np
from admit_course.control.performance import Funnel
from admit_course.exercises.ex06_performance import performance_bound

funnel = Funnel(rho0=0.2, rho_inf=0.03, p=1.0, sigma=5.0)   # the paper's rho0, rho_inf, sigma
t = np.linspace(0.0, 10.0, 11)
np.testing.assert_allclose(performance_bound(t, 0.2, 0.03, 1.0), funnel.rho(t), rtol=1e-12)
print("rho(t) == admit_course.control.performance.Funnel.rho:", np.round(performance_bound(t, 0.2, 0.03, 1.0), 4))'''),
    "ex06_performance.transformed_error": (
        "Implement `η = P(e/ρ)` (eqs. 28, 30) with the course's correction `P(0) = 0` "
        "(errata E5.1), both branches, and a `ValueError` (never NaN) outside the funnel.",
        '''import numpy as np
from admit_course.control.performance import transform
from admit_course.exercises.ex06_performance import transformed_error

sigma, rho = 5.0, 0.1
for positive, sign, x in ((True, 1.0, np.linspace(-4.9, 0.99, 7)), (False, -1.0, np.linspace(-0.99, 4.9, 7))):
    np.testing.assert_allclose(transformed_error(rho * x, rho, sigma, positive),
                               transform(x, sigma, sign), rtol=1e-12, atol=1e-12)
print("transformed_error == admit_course.control.performance.transform on both branches")'''),
    "ex07_controller.desired_velocity": (
        "Implement the desired joint velocity of eq. (31), "
        "`v^d = −k1 ρ η + q̇_d + (ρ̇/ρ) e_q`.",
        '''import numpy as np
from admit_course.control.performance import desired_velocity as package_desired_velocity
from admit_course.exercises.ex07_controller import desired_velocity

rng = np.random.default_rng(7)
k1 = np.array([12.0, 1.0])                   # the paper's k1
for _ in range(5):
    e, eta, qd_d = rng.normal(size=(3, 2)) * [[0.05], [1.0], [0.5]]
    rho, rho_dot = 0.1, -0.07
    np.testing.assert_allclose(desired_velocity(e, eta, rho, rho_dot, qd_d, k1),
                               package_desired_velocity(e, qd_d, rho, rho_dot, eta, k1), rtol=1e-12)
print("desired_velocity == admit_course.control.performance.desired_velocity")'''),
    "ex08_metrics.error_metrics": (
        "Compute the overshoot (%) and the ±5 % settling time (s) of a tracking error that "
        "should decay to 0, as defined in the docstring (`inf` if it never settles).",
        '''import numpy as np
from admit_course.loop import metrics
from admit_course.exercises.ex08_metrics import error_metrics

t = np.arange(0.0, 8.0, 1e-3)
zeta, wn = 0.4, 3.0
wd = wn * np.sqrt(1 - zeta**2)
e = 0.1 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
overshoot, settling = error_metrics(t, e)
np.testing.assert_allclose(overshoot, metrics.overshoot_strict_pct(t, e)[0], rtol=1e-12)
np.testing.assert_allclose(settling, metrics.settling_time(t, e)[0], atol=1e-12)
print(f"overshoot {overshoot:.2f} % (theory {100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)):.2f} %), "
      f"settling {settling:.3f} s == admit_course.loop.metrics")'''),
    "ex08_tuning.funnel_gains": (
        "Choose the funnel and the gain for a specification. The loop "
        "(`admit_course.grading.plants.funnel_run`) is one joint `J q̈ = τ − b q̇ − d` with a load "
        "`d` the controller does not know (your `J` and `d = load`), regulated from your "
        "`e(0) = e0` by the course's law: `ρ(t)` of eq. (26) from your `ρ0` with your ratio σ "
        "(the near bound `ρ` on the overshoot side, as in this notebook, the far bound `σ ρ` on "
        "the side of `e(0)`), `η` of eq. (28), `v^d` of eq. (31) and your drive's velocity loop "
        "`τ = −k2 (q̇ − v^d)`. `funnel_gains(J, k2, load, e0, rho0, sigma, settling_time) -> "
        "(rho_inf, p, k1)` (rad, 1/s, 1/s) returns your choice. Over the 3 s run it must meet "
        "`plants.TUNING_SPEC`: the error never leaves the funnel, it settles to 5 % of `|e(0)|` "
        "inside your window `[settling_time − 0.05 s, settling_time]` (fast enough, and no "
        "faster: a faster loop asks for more torque than the task needs) and overshoots by at "
        "most 5 %, `max |τ| ≤ 30` N m, `max |e| ≤ 6` mrad from 1.5 s on, and the funnel "
        "guarantees `max(1, σ) ρ∞ ≤ 10` mrad. `plants.tuning_problems((rho_inf, p, k1), "
        "plants.with_plant(J=J, k2=k2, d=load, e0=e0, rho0=rho0, sigma=sigma))` lists what a "
        "choice fails: explore with it (what does `k1` do to the settling and to the torque? "
        "`p`? Near `e = 0`, how does σ scale the transformed error, and so the loop's rate?).",
        '''import numpy as np
from admit_course.control.performance import Funnel, FunnelError, desired_velocity, transform
from admit_course.grading import plants
from admit_course.loop import metrics
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex08_tuning import funnel_gains

mine = my_problem("ex08_tuning.funnel_gains")
rho_inf, p, k1 = (float(v) for v in funnel_gains(**mine))
plant = plants.with_plant(J=mine["J"], k2=mine["k2"], d=mine["load"], e0=mine["e0"], rho0=mine["rho0"],
                          sigma=mine["sigma"])
spec = dict(plants.TUNING_SPEC, settling_time_s=mine["settling_time"])
run = plants.funnel_run(rho_inf, p, k1, plant)
t, e = run["t"], run["e"]

# the same loop from the package's blocks: Funnel (eq. 26), transform (eq. 28), desired_velocity (eq. 31)
funnel = Funnel(rho0=plant.rho0, rho_inf=rho_inf, p=p, sigma=plant.sigma, near="opposite")
sign = funnel.signs([plant.e0])
q, w, e_pkg = plant.e0, 0.0, []
try:
    for k in range(t.size):
        rho, rho_dot, _ = funnel.derivatives(t[k])
        eta = transform([q / rho], plant.sigma, sign)        # FunnelError once e leaves the funnel
        e_pkg.append(q)
        tau = -plant.k2 * (w - desired_velocity(np.array([q]), 0.0, rho, rho_dot, eta, k1)[0])
        w += plant.dt * (tau - plant.b * w - plant.d) / plant.J       # semi-implicit Euler, as funnel_run
        q += plant.dt * w
except FunnelError:
    print(f"the error leaves the funnel at t = {t[k]:.3f} s")
np.testing.assert_allclose(e_pkg, e[:len(e_pkg)], rtol=1e-9, atol=1e-12)
assert np.all(np.isfinite(e)), "the loop diverges with these gains (the torque overflows)"
measured = {"settling_time_s": metrics.settling_time(t, e)[0], "overshoot_pct": metrics.overshoot_pct(t, e)[0],
            "max_abs_torque_nm": np.abs(run["tau"]).max(), "steady_max_abs_error_rad": np.abs(e[t >= 1.5]).max(),
            "guaranteed_bound_rad": max(1.0, plant.sigma) * rho_inf}
print(f"rho_inf = {rho_inf:g} rad, p = {p:g} 1/s, k1 = {k1:g} 1/s: the package's blocks give the same "
      f"{len(e_pkg) * plant.dt:g} s of run; {metrics.funnel_violations(t, e, funnel, sign)[0]} samples outside the funnel")
for key, limit in spec.items():
    print(f"  {key:26s} {measured[key]:9.4g}  (<= {limit:g})  {'met' if measured[key] <= limit else 'NOT MET'}")
early = measured["settling_time_s"] < mine["settling_time"] - 0.05
print(f"  settling window starts at {mine['settling_time'] - 0.05:.3f} s: {'TOO EARLY' if early else 'met'}")'''),
}


CONTENT.update({
    "ex01_noise.angle_jitter": (
        "Section 6 measured how the angles fluctuate under jitter; now predict it. The elbow angle "
        "is eq. (2) between `B − A` (elbow to shoulder, length `length_a`) and `C − A` (elbow to "
        "wrist, `length_b`) at the true angle `angle`; each coordinate of each of the three points "
        "gets independent Gaussian noise of standard deviation `sigma`. "
        "`angle_jitter(length_a, length_b, angle, sigma)` returns the standard deviation of the "
        "measured angle, from a first-order expansion of eq. (2) — no simulation. Think about how "
        "far the angle turns when one end of a segment moves sideways, and about the shared point A.",
        """import numpy as np
from admit_course.grading.problems import my_problem
from admit_course.teleop.geometry import vector_angle
from admit_course.exercises.ex01_noise import angle_jitter

mine = my_problem("ex01_noise.angle_jitter")
predicted = angle_jitter(**mine)
# a small look at the truth: 400 noisy skeletons through the package's eq. (2)
rng = np.random.default_rng(0)
A, B = np.zeros(3), np.array([mine["length_a"], 0.0, 0.0])
C = mine["length_b"] * np.array([np.cos(mine["angle"]), np.sin(mine["angle"]), 0.0])
noisy = [vector_angle(B + rng.normal(0, mine["sigma"], 3) - (a := A + rng.normal(0, mine["sigma"], 3)),
                      C + rng.normal(0, mine["sigma"], 3) - a) for _ in range(400)]
print(f"predicted std {np.degrees(predicted):.3f} deg; 400 noisy skeletons: {np.degrees(np.std(noisy)):.3f} deg "
      f"(this small sample is itself uncertain by about 4 %)")"""),
    "ex02_payload.payload_mass": (
        "Section 4 predicted the momentum from the torque alone. Turn it around: a one-joint "
        "pendulum (link mass, centre of mass, inertia about the axis, length and friction given; "
        "`q` from hanging) carries an unknown point payload at its tip, "
        "`(I_l + m_p L²) q̈ = τ − β q̇ − g (m_l c + m_p L) sin q`. From one run — `t`, `q`, `qd`, "
        "`tau`, no accelerations — find `m_p`: "
        "`payload_mass(t, q, qd, tau, link_mass, link_com, link_inertia, length, damping)`. "
        "Differentiating a measured velocity amplifies its noise; the momentum does not need it.",
        """import numpy as np
from admit_course.grading.problems import my_problem, pendulum_run
from admit_course.exercises.ex02_payload import payload_mass

mine = my_problem("ex02_payload.payload_mass")
m_p = payload_mass(**mine)
plant = {k: mine[k] for k in ("link_mass", "link_com", "link_inertia", "length")}
print(f"identified payload: {m_p:.3f} kg; the run swings q between {np.degrees(mine['q'].min()):.1f} and "
      f"{np.degrees(mine['q'].max()):.1f} deg under |tau| <= {np.abs(mine['tau']).max():.2f} N m")"""),
    "ex03_weights.riccati_weights": (
        "Section 3 showed that the Riccati observer's estimate of a torque step is a second-order "
        "response, faster the larger `Q_τ/R`, and noisier. A designer asks for the slowest observer "
        "that still reaches 90 % of a step at a given time: `riccati_weights(rise_time, r)` returns "
        "the `Q_τ` (with `Q = diag(0, Q_τ)`, `R = r`, one joint, `A_τ = 0`) whose estimate first "
        "reaches 90 % of a torque step exactly at `rise_time`. Section 2's closed form tells you how "
        "`ω` depends on the weights; what is the 90 % time of that response in units of `1/ω`?",
        """import numpy as np
from admit_course.estimation.observer import momentum_state_space, observer_gain, process_noise
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex03_weights import riccati_weights

mine = my_problem("ex03_weights.riccati_weights")
Q_tau = riccati_weights(**mine)
A, B, C = momentum_state_space(1)
L, _ = observer_gain(A, C, process_noise(Q_tau, 1), np.array([[mine["r"]]]))
print(f"Q_tau = {Q_tau:.4g}: observer gain L = {np.round(np.ravel(L), 2)}, "
      f"poles {np.round(np.linalg.eigvals(A - L @ C), 1)} 1/s")"""),
    "ex04_push.peak_bend": (
        "Section 4 pushed the admittances for a long time. An operator's push is often short: "
        "`τ_h = tau` for `duration` seconds, then nothing. `peak_bend(M_d, D_d, K_d, tau, duration)` "
        "predicts the largest `|δ(t)|` of eq. (19) from rest over all `t ≥ 0`: how far the arm "
        "gives way. It need not be `tau/K_d`, nor be reached while the push lasts.",
        """import numpy as np
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex04_push import peak_bend

mine = my_problem("ex04_push.peak_bend")
peak = peak_bend(**mine)
zeta = mine["D_d"] / (2 * np.sqrt(mine["K_d"] * mine["M_d"]))
print(f"predicted peak bend {peak * 1e3:.2f} mrad; the lasting bend would be tau/K_d = "
      f"{mine['tau'] / mine['K_d'] * 1e3:.2f} mrad (zeta = {zeta:.2f}, push {mine['duration'] * 1e3:.0f} ms)")"""),
    "ex05_centres.fewest_centres": (
        "Section 3 fitted Baxter's `G` offline; section 4 shows what every extra node costs in a "
        "control step. Design the smallest network for an accuracy: the function "
        "`f(x) = sin(frequency·x) + curvature·x²` on `[−1, 1]`, `N` centres spaced evenly on "
        "`[−1, 1]` (both ends included), every width twice the spacing, the weights the least-squares "
        "fit on `numpy.linspace(−1, 1, 401)`. `fewest_centres(frequency, curvature, tolerance)` "
        "returns the smallest `N ≥ 2` whose largest error on those points is at most `tolerance`. "
        "Look at where the error of a fit is largest before you add nodes.",
        """import numpy as np
from admit_course.control.rbfnn import rbf_features
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex05_centres import fewest_centres

mine = my_problem("ex05_centres.fewest_centres")
n = fewest_centres(**mine)
x = np.linspace(-1, 1, 401)
f = np.sin(mine["frequency"] * x) + mine["curvature"] * x**2
S = rbf_features(x[:, None], np.linspace(-1, 1, n)[:, None], 4.0 / (n - 1))
err = np.abs(S @ np.linalg.lstsq(S, f, rcond=None)[0] - f)
print(f"{n} centres: largest error {err.max():.4f} (tolerance {mine['tolerance']}) at x = {x[err.argmax()]:+.2f}")"""),
    "ex06_funnel.funnel_rate": (
        "Section 4 bounded the settling time by the funnel. Turn it into a design: whatever the sign "
        "of `e(0)`, what the funnel guarantees about `|e|` at time `t` is the wider side, "
        "`max(1, σ) ρ(t)`. A requirement says that from `deadline` on this guarantee is at most "
        "`e_max`. `funnel_rate(rho0, rho_inf, sigma, e_max, deadline)` returns the slowest decay rate "
        "`l` (1/s) that meets it (`0.0` if no decay is needed), and raises `ValueError` when no "
        "funnel can — a faster funnel than needed asks for larger torques at the start.",
        """import numpy as np
from admit_course.control.performance import Funnel
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex06_funnel import funnel_rate

mine = my_problem("ex06_funnel.funnel_rate")
l = funnel_rate(**mine)
f = Funnel(rho0=mine["rho0"], rho_inf=mine["rho_inf"], p=max(l, 1e-9), sigma=mine["sigma"])
print(f"l = {l:.4f} 1/s: guaranteed |e| at the deadline {max(1, mine['sigma']) * f.rho(mine['deadline']) * 1e3:.3f} mrad "
      f"(required <= {mine['e_max'] * 1e3:.3f} mrad)")"""),
    "ex07_diagnose.first_violation": (
        "The proof holds only while every error stays strictly inside its funnel. A colleague's "
        "three-joint run was disturbed once; its log holds the times `t`, the errors `e` and the "
        "funnel's bounds `lo`, `hi` (`(N, 3)` each). `first_violation(t, e, lo, hi)` returns the time "
        "and the joint of the first sample on or outside a bound (`(nan, -1)` if there is none): "
        "from that sample on, eq. (28) is undefined and the guarantees of this chapter are void. "
        "Plot the log first, then find the sample.",
        """import numpy as np
import matplotlib.pyplot as plt
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex07_diagnose import first_violation

log = my_problem("ex07_diagnose.first_violation")
t_v, j_v = first_violation(**log)
fig, axes = plt.subplots(1, 3, figsize=(12, 2.8), sharex=True)
for j, ax in enumerate(axes):
    ax.fill_between(log["t"], log["lo"][:, j], log["hi"][:, j], color="0.85")
    ax.plot(log["t"], log["e"][:, j], lw=1)
    ax.set_title(f"joint {j}"); ax.set_xlabel("t (s)")
axes[0].set_ylabel("e (rad)")
plt.show()
print(f"first sample outside the funnel: t = {t_v:.3f} s on joint {j_v}")"""),
    "ex08_push.steady_error": (
        "Section 7 put an unknown payload on the arm: a load the controller must hold for good. Take "
        "the one-joint loop of exercise 08.2 below (`plants.funnel_run`: `J q̈ = τ − b q̇ − d`, the funnel of "
        "eq. (26) with σ and the near bound on the overshoot side, `η` of eq. (28), `v^d` of "
        "eq. (31), `τ = −k2 (q̇ − v^d)`) and a constant push `d = load`. "
        "`steady_error(rho_inf, k1, k2, load, sigma, e0)` predicts the error the loop settles at once "
        "`ρ` has reached `ρ∞`. Derive it: at rest, which torque must the loop produce, which `η` "
        "gives it, which `e` gives that `η`? Your formula also shows why no push, however hard, "
        "takes the error out of the funnel.",
        """import numpy as np
from admit_course.grading import plants
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex08_push import steady_error

mine = my_problem("ex08_push.steady_error")
e_ss = steady_error(**mine)
band = sorted([-mine["rho_inf"], mine["sigma"] * mine["rho_inf"]] if mine["e0"] > 0 else
              [-mine["sigma"] * mine["rho_inf"], mine["rho_inf"]])
print(f"predicted steady error {e_ss * 1e3:+.3f} mrad; the closed funnel is ({band[0] * 1e3:+.1f}, {band[1] * 1e3:+.1f}) mrad")"""),
    "ex09_friction.fit_friction": (
        "Section 3 fitted the friction plant's friction to the observer's estimate on a run without "
        "contact, and the fit came out close. But the estimate is not the torque: a momentum observer "
        "follows the torque it cannot explain through a first-order lag, `ṙ = K (F_v q̇ + F_c tanh(q̇/v_s) "
        "+ b − r)`, so a fit of `r` itself returns the friction of a lagging copy of the joint. Your arm "
        "has a slow observer (its rate `K` is given) and accelerates hard. From one no-contact run — the "
        "velocities `qd` and the observer's estimate `residual`, every `dt` seconds — find the arm's own "
        "friction and load per joint: `fit_friction(qd, residual, v_s, dt, observer_rate)` returns "
        "`(F_v, F_c, b)`, with `F_v, F_c >= 0` (friction dissipates). How do you get from what the "
        "observer reports back to the torque it lags behind, and what does that do to the noise?",
        """import numpy as np
from admit_course.estimation.corrections import identify_friction
from admit_course.grading.problems import my_problem
from admit_course.exercises.ex09_friction import fit_friction

mine = my_problem("ex09_friction.fit_friction")
Fv_mine, Fc_mine, b_mine = fit_friction(**mine)
lagging = identify_friction(mine["qd"], mine["residual"], mine["v_s"])      # the residual itself, lag and all
print(f"your observer's rate: K = {mine['observer_rate']:g} 1/s")
for jnt in range(2):
    print(f"joint {jnt}: yours F_v = {Fv_mine[jnt]:.3f} N m s/rad, F_c = {Fc_mine[jnt]:.3f} N m, b = {b_mine[jnt]:+.3f} N m; "
          f"the residual itself: F_v = {lagging.friction.viscous[jnt]:.3f}, F_c = {lagging.friction.coulomb[jnt]:.3f}, "
          f"b = {lagging.bias[jnt]:+.3f}")"""),
    "ex10_armature.predict_torque": (
        "Section 6 ended on what a regressor cannot do: fit a term it has no column for. A real arm "
        "has one: each motor drives its joint through a gearbox, and its rotor, spinning that many "
        "times faster, adds its reflected inertia `I_a,k q̈_k` to joint `k`'s torque. Your arm is the "
        "two-link arm of section 6 (its link lengths, masses, centres and inertias unknown to you, "
        "`length` of link 1 given) with viscous and Coulomb friction and a rotor on each joint. From "
        "one excitation run without contact — `q`, `qd`, `qdd` and the measured, noisy `tau` — "
        "predict the torque the arm needs along another motion: "
        "`predict_torque(q, qd, qdd, tau, q_new, qd_new, qdd_new, length, v_s)`. Which columns does a "
        "rotor add, which of them does the regressor already have, and why does a least-squares fit "
        "whose parameters are not all identifiable still predict the torque?",
        """import numpy as np
from admit_course.estimation.identification import friction_regressor, inertial_regressor
from admit_course.grading.problems import my_problem
from admit_course.robot.dynamics import RigidBodyModel
from admit_course.exercises.ex10_armature import predict_torque

mine = my_problem("ex10_armature.predict_torque")
tau_new = predict_torque(**mine)
# section 6's regressor alone (the bodies and the friction, no rotor), fitted on the same run
frames = np.stack([np.eye(4), np.eye(4)])
frames[1][0, 3] = mine["length"]
guess = RigidBodyModel(("j1", "j2"), frames, np.array([[0.0, 0.0, 1.0]] * 2), np.ones(2), np.full((2, 3), 0.1),
                       np.array([0.01 * np.eye(3)] * 2), {}, np.array([0.0, -9.81, 0.0]))


def without_rotors(q, qd, qdd):
    return np.concatenate([inertial_regressor(guess, q, qd, qdd), friction_regressor(qd, mine["v_s"])], axis=2)


Y_run = without_rotors(mine["q"], mine["qd"], mine["qdd"])
fit, *_ = np.linalg.lstsq(Y_run.reshape(-1, Y_run.shape[2]), mine["tau"].reshape(-1), rcond=None)
tau_bodies = without_rotors(mine["q_new"], mine["qd_new"], mine["qdd_new"]) @ fit
rms = np.sqrt(np.mean(tau_new**2, axis=0))
gap = np.sqrt(np.mean((tau_new - tau_bodies) ** 2, axis=0)) / rms
print(f"your prediction along the new motion: RMS {np.round(rms, 2).tolist()} N m (joints 1, 2); section 6's "
      f"regressor alone, fitted on the same run, differs from it by {np.round(100 * gap, 1).tolist()} % RMS")"""),
})

#: names an exercise cell would otherwise share with its chapter (see :func:`clobbered`):
#: renamed in the cell's code (word-wise; an import gets an ``as``)
RENAMES: dict[str, dict[str, str]] = {
    "ex01_angles.vector_angle": {"rng": "rng_ex", "vector_angle": "my_vector_angle"},
    "ex01_angles.plane_angle": {"rng": "rng_ex"},
    "ex01_angles.wrist_coefficients": {"rng": "rng_ex", "k": "k_ex"},
    "ex01_noise.angle_jitter": {"rng": "rng_ex", "k": "k_ex"},
    "ex02_momentum.momentum_input": {"model": "model_ex", "plant": "plant_ex"},
    "ex03_riccati_symbolic.closed_form_gain": {"omega": "omega_ex"},
    "ex03_observer_fix.observer_step": {"dt": "dt_ex"},
    "ex04_admittance.admittance_step": {"adm": "adm_ex", "dt": "dt_ex"},
    "ex04_admittance_design.design_admittance": {"adm": "adm_ex", "dt": "dt_ex", "t": "t_ex"},
    "ex05_rbfnn.gaussian_basis": {"rng": "rng_ex"},
    "ex06_performance.performance_bound": {"funnel": "funnel_ex", "t": "t_ex"},
    "ex06_performance.transformed_error": {"funnel": "funnel_ex", "rho": "rho_ex", "x": "x_ex"},
    "ex08_metrics.error_metrics": {"metrics": "loop_metrics"},
    "ex08_tuning.funnel_gains": {"k": "k_ex", "v": "v_ex", "metrics": "loop_metrics"},
}


def _renamed(code: str, renames: dict[str, str]) -> str:
    """``code`` with the names of ``renames`` replaced as Python names only (not in strings, not
    an attribute ``x.old``, not a keyword argument ``f(old=…)``); an imported one gets an ``as``."""
    import io
    import tokenize

    toks = list(tokenize.generate_tokens(io.StringIO(code).readline))
    lines = code.splitlines(keepends=True)
    edits = []                                  # (row, col, old, new), applied right to left
    depth, in_import = 0, False
    for k, tok in enumerate(toks):
        if tok.type == tokenize.OP and tok.string in "([{":
            depth += 1
        elif tok.type == tokenize.OP and tok.string in ")]}":
            depth -= 1
        if tok.type == tokenize.NEWLINE:
            in_import = False
        if tok.type == tokenize.NAME and tok.string in ("import",):
            in_import = True
        if renames and tok.type == tokenize.STRING and re.match(r"^[rRbB]?[fF]", tok.string):
            # an f-string (one token before Python 3.12): rename inside its {fields}
            def field(m):
                return re.sub(r"(?<![\w.])(" + "|".join(map(re.escape, renames)) + r")\b(?!=[^=])",
                              lambda n: renames[n.group(1)], m.group(0))
            text = re.sub(r"\{[^{}]*\}", field, tok.string)
            if text != tok.string and tok.start[0] == tok.end[0]:
                edits.append((tok.start[0] - 1, tok.start[1], tok.string, text))
            continue
        if tok.type != tokenize.NAME or tok.string not in renames:
            continue
        prev = toks[k - 1].string if k else ""
        nxt = toks[k + 1].string if k + 1 < len(toks) else ""
        if prev == "." or (nxt == "=" and depth > 0):
            continue
        new = renames[tok.string]
        if in_import:
            if nxt == "as":
                continue
            new = f"{tok.string} as {new}"
        edits.append((tok.start[0] - 1, tok.start[1], tok.string, new))
    for row, col, old, new in sorted(edits, reverse=True):
        line = lines[row]
        lines[row] = line[:col] + new + line[col + len(old):]
    return "".join(lines)


#: the graded exercises whose numbers are drawn per student (their markdown says so)
DRAWN = ("ex01_noise.angle_jitter", "ex02_payload.payload_mass", "ex03_weights.riccati_weights",
         "ex03_observer_fix.longest_period", "ex03_riccati_symbolic.closed_form_gain",
         "ex04_admittance_design.design_admittance",
         "ex04_push.peak_bend", "ex05_rbfnn.smallest_leak", "ex05_centres.fewest_centres",
         "ex06_funnel.funnel_rate", "ex07_diagnose.first_violation", "ex08_push.steady_error",
         "ex08_tuning.funnel_gains", "ex09_friction.fit_friction", "ex10_armature.predict_torque")

#: where each exercise goes: the heading of the section that teaches its idea (the cells go at
#: the end of that section)
ANCHORS: dict[str, str] = {
    "ex01_angles.vector_angle": "## 2. Eq. (1) and the vector angle",
    "ex01_angles.plane_angle": "## 3. The angle between two planes",
    "ex01_angles.wrist_coefficients": "## 4. The wrist",
    "ex01_noise.angle_jitter": "## 6. Kinect-like noise",
    "ex02_momentum.momentum_input": "## 3. Eq. (8)",
    "ex02_payload.payload_mass": "## 4. Eq. (9) on the simulated Baxter",
    "ex03_observer.riccati_gain": "## 2. The Riccati equation in closed form",
    "ex03_riccati_symbolic.closed_form_gain": "## 2. The Riccati equation in closed form",
    "ex03_weights.riccati_weights": "## 3. What the estimate does",
    "ex03_observer_fix.observer_step": "## 4. Discrete time at the control rate",
    "ex03_observer_fix.longest_period": "## 4. Discrete time at the control rate",
    "ex04_admittance.admittance_step": "## 3. The mass–damper–spring model",
    "ex04_admittance_design.design_admittance": "## 3. The mass–damper–spring model",
    "ex04_push.peak_bend": "## 4. What each feels like",
    "ex05_rbfnn.gaussian_basis": "## 1. The Gaussian node",
    "ex05_centres.fewest_centres": "## 4. Why C(q, q̇) needs a 4-D input",
    "ex05_rbfnn.weight_update": "## 6. The online laws",
    "ex05_rbfnn.smallest_leak": "## 6. The online laws",
    "ex06_performance.performance_bound": "## 1. The performance function",
    "ex06_performance.transformed_error": "## 3. η (eq. 30)",
    "ex06_funnel.funnel_rate": "## 4. The settling-time bound",
    "ex07_controller.desired_velocity": "## 1. v^d and V1",
    "ex07_diagnose.first_violation": "## 7. What the ultimate bound guarantees",
    "ex08_push.steady_error": "## 7. The unknown payload",
    "ex08_metrics.error_metrics": "## 9. Our numbers against the paper's",
    "ex08_tuning.funnel_gains": "## 13. Prescribed against achieved",
    "ex09_friction.fit_friction": "## 3. An uncertain manipulator",
    "ex10_armature.predict_torque": "## 6. The regressor of the identification",
}


#: the default wording of what is frozen and of how the exercise is graded (markdown cell)
FROZEN = ("**Do not change the function's name, inputs or output**: the checks call it by "
          "keyword. Its docstring gives the units, shapes and the errors to raise.")
GRADED = ("The next cell compares your function with the course's own implementation; the cell "
          "after it runs the public tests, one line per test with its points (restart the kernel "
          "after editing the file). The instructor grades with further hidden tests: other "
          "random inputs, edge cases and bad inputs.")
_RESTART = "one line per test with its points (restart the kernel after editing the file)"

#: per exercise, where the defaults do not fit: ``"frozen"`` (a function without inputs, symbols
#: the checks rely on) and ``"graded"`` (what the next two cells do, what the hidden tests vary)
OVERRIDES: dict[str, dict[str, str]] = {
    "ex09_friction.fit_friction": {
        "graded": (
            "The next cell runs your fit on your arm's run and prints beside it section 3's fit of the "
            "residual itself (the package's `identify_friction`, which does not model the lag). The cell "
            f"after it runs the public tests, {_RESTART}: each coefficient within 3 % (+ 0.01) of your "
            "plant's own — the fit of the residual itself misses that on every drawn arm — and, on another "
            "run of your arm, the friction your model predicts within 5 % RMS of the plant's. The "
            "instructor grades with further hidden tests: two more arms of your id, a joint without "
            "Coulomb friction (the bound is active), and bad inputs."),
    },
    "ex10_armature.predict_torque": {
        "graded": (
            "The next cell runs your prediction on your arm and sets beside it a fit of section 6's "
            "regressor alone (the package's `inertial_regressor` and `friction_regressor`, no rotor) on "
            "the same run: the gap is what the rotors weigh on your arm. The cell after it runs the "
            f"public test, {_RESTART}: the torque along your new motion, computed from your plant's own "
            "parameters in the textbook form `M(q) q̈ + C q̇ + G + I_a q̈ + friction` (not a "
            "regressor), within 1 % RMS per joint — the regressor alone misses by 4 % or more on every "
            "drawn arm. The instructor grades with further hidden tests: two more arms of your id, the "
            "excitation's own motion against its noise-free torque, and bad inputs."),
    },
    "ex03_observer_fix.observer_step": {
        "graded": (
            "The next cell runs the colleague's step and yours through "
            "`admit_course.grading.drivers.observer_run` on `admit_course.grading.plants.observer_data()` "
            "(a two-joint arm pushed with (1, −0.5) N m from 0.3 s), with warm-up 03.a's gain from "
            "the package's `observer_gain`; it prints the spectral radius of each step and compares "
            "your estimate with the documented explicit-Euler observer "
            "(`plants.observer_reference_run`) and with the push. The cell after it runs the public "
            f"tests, {_RESTART}: one step against the documented scheme on random inputs, and in "
            "closed loop the estimate against the documented observer's (1e-9 relative) and "
            "against the push (2 % from 0.5 s on). The instructor grades with further hidden "
            "tests: seven joints, other arms, gains and pushes, a slow drift, a stable torque "
            "model `a_τ < 0`, and bad inputs."),
    },
    "ex03_riccati_symbolic.closed_form_gain": {
        "frozen": ("**Do not change the function's name, inputs or output, nor the module's "
                   "symbols `a`, `q`, `r`**: the checks call it with your handle and evaluate your "
                   "expressions in these symbols (their assumptions, `a` negative, `q` and `r` "
                   "positive, decide how sympy simplifies). The module docstring gives the "
                   "equations; the function's docstring, what to return."),
        "graded": (
            "The next cell evaluates your expressions for your handle in high precision at three "
            "points and compares them with the package's `observer_gain` and with scipy's ARE "
            "solution for your `A`, then lets sympy take the limit `a → 0`. The cell after it "
            f"runs the public tests, {_RESTART}: six points against scipy (1e-8 relative) and "
            "the limit `a → 0`. The instructor grades with further hidden tests: sympy must show "
            "your expressions equal to the closed form, and a second handle drawn from your id "
            "over a wide range of `a, q, r` against scipy."),
    },
    "ex03_observer_fix.longest_period": {
        "graded": (
            "The next cell runs the documented observer (`plants.observer_reference_run`) with "
            "your colleague's gain on `plants.observer_data` (a two-joint arm, 3000 samples, pushed "
            "with (1, −0.5) N m from the 100th) sampled at the colleague's period and at 3 % above and "
            "below yours, and says whether the estimate converges. The cell after it runs the "
            f"public test, {_RESTART}: it converges 3 % below your period and diverges 3 % above "
            "it. The instructor grades with two more colleagues' gains drawn from your id (some "
            "with two real poles)."),
    },
    "ex05_rbfnn.smallest_leak": {
        "graded": (
            "The next cell steps your numbers through eq. (40) (your `weight_update` of the "
            "warm-up above) without a leak, with 2 % less leak than yours, and with yours, and "
            "prints the largest `‖Ŵ‖` of each run. The cell after it runs the public test, "
            f"{_RESTART}: with your `γ` the weights stay within `W_max` (0.1 %), with 2 % less "
            "they do not. The instructor grades with two more problems drawn from your id."),
    },
    "ex04_admittance_design.design_admittance": {
        "graded": (
            "The next cell designs `K_d = 40` N m/rad and `t_s = 0.5` s for ζ = 0.6, 1 and 1.5, "
            "steps the package's `MassDamperSpringAdmittance` (exact zero-order hold at 1 kHz) "
            "under a constant 2 N m push, and measures the settling time and the overshoot with "
            "`admit_course.loop.metrics`. The cell after it runs the public tests, "
            f"{_RESTART}: your two critically damped designs and one underdamped one against an "
            "independent computation (2e-3 relative), and the underdamped design simulated (settling "
            "within 1 % of `t_s`, the overshoot within 0.5 points of `100 exp(−ζπ/√(1−ζ²))` %). "
            "The instructor grades with further hidden tests: other stiffnesses, settling times "
            "and damping ratios, and bad inputs."),
    },
    "ex08_tuning.funnel_gains": {
        "frozen": ("**Do not change the function's name, inputs or output** (three numbers): the "
                   "checks simulate the loop with them. The module docstring gives the loop and the "
                   "specification."),
        "graded": (
            "The next cell simulates your gains with `plants.funnel_run`, rebuilds the same loop "
            "from the package's `Funnel`, `transform` and `desired_velocity` (notebooks 06 and 07) "
            "to show that it is the course's control law, and prints each line of the "
            "specification, measured with `admit_course.loop.metrics`. The cell after it runs the "
            f"public test, {_RESTART}: the specification on your joint. The instructor grades with "
            "the specification, in your window, on your joint 20 % heavier with a 20 % heavier "
            "load, and on your joint with a second settling window: find a rule that lands with "
            "room on both sides of the window, not one lucky triple."),
    },
}


WARMUP = ("**Ungraded warm-up.** The next cell compares your function with the course's own "
          "implementation; the cell after it runs the self-check tests, one line per test "
          "(restart the kernel after editing the file). It earns no points: the graded "
          "exercises of this chapter ask for more than a formula.")
OWN = ("Your numbers are drawn from your student id (chapter 00: `student_id.txt` in the course "
       "folder, or the variable `ADMIT_STUDENT_ID`); `my_problem(...)` prints them. A classmate's "
       "answer is wrong for your numbers.")


def _markdown(ex, label: str) -> str:
    what, _ = CONTENT[ex.id]
    extra = OVERRIDES.get(ex.id, {})
    path = f"admit_course/exercises/{ex.module}.py"
    kind = "Warm-up" if not ex.graded else "Exercise"
    graded = WARMUP if not ex.graded else extra.get("graded", GRADED)
    own = f" {OWN}" if ex.graded and ex.id in DRAWN else ""
    return (
        f"### {kind} {ex.notebook}.{label}: {ex.title} ({ex.equations})\n\n"
        f"{what}{own}\n\n"
        f"Write your solution in `{path}`, function `{ex.function}`: replace the "
        f"`raise NotImplementedError(...)` by your code. {extra.get('frozen', FROZEN)}\n\n"
        f"{graded}"
    )


def _check_code(ex) -> str:
    return f'from admit_course.grading import check\n\n_ = check("{ex.id}")'


def exercises_for(nb_path: Path) -> list:
    m = re.match(r"^(\d\d)_", nb_path.name)
    if not m:
        return []
    return [e for e in ALL_EXERCISES.values() if e.notebook == m.group(1)]


def _heading_line(cell, pattern: str) -> int | None:
    """Index of the first line of a markdown cell matching ``pattern`` (a regex), or None."""
    if cell.cell_type != "markdown":
        return None
    for k, line in enumerate(cell.source.splitlines()):
        if re.match(pattern, line):
            return k
    return None


def _section_end(nb, anchor: str | None) -> int:
    """Index after the last cell of the section whose heading starts with ``anchor``.

    A section ends before the next ``#``/``##`` heading. A heading in the middle of a markdown
    cell is split off into its own cell first, so the exercise lands right after the section's
    last paragraph.
    """
    if anchor is None:
        return len(nb.cells)
    start = next((i for i, c in enumerate(nb.cells)
                  if _heading_line(c, re.escape(anchor)) is not None), None)
    if start is None:
        raise ValueError(f"no markdown cell has a line starting with {anchor!r}")
    first = _heading_line(nb.cells[start], re.escape(anchor))
    for j in range(start, len(nb.cells)):
        c = nb.cells[j]
        k = _heading_line(c, r"^#{1,2} ")
        if j == start:       # a later heading in the anchor's own cell
            lines = c.source.splitlines()
            k = next((m for m in range(first + 1, len(lines)) if re.match(r"^#{1,2} ", lines[m])), None)
        if k is None:
            continue
        if k == 0:
            return j
        lines = c.source.splitlines()
        head, tail = "\n".join(lines[:k]).rstrip() + "\n", "\n".join(lines[k:])
        c.source = head
        rest = nbformat.v4.new_markdown_cell(tail)
        if "id" in c:
            rest["id"] = (str(c["id"]) + "-b")[:64]
        else:
            rest.pop("id", None)
        nb.cells.insert(j + 1, rest)
        return j + 1
    return len(nb.cells)


def _names(source: str) -> tuple[dict, set]:
    """(names a code cell binds -> what to, names it reads), IPython magics left out.

    An imported name maps to ``"import module.name"`` (the same import twice binds the same
    object); any other binding to ``None``.
    """
    import ast

    code = "\n".join(l for l in source.splitlines() if not l.lstrip().startswith(("%", "!")))
    tree = ast.parse(code)
    bound: dict = {}
    read = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            if isinstance(node.ctx, ast.Store):
                bound[node.id] = None
            else:
                read.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            bound[node.name] = None
        elif isinstance(node, ast.Import):
            for a in node.names:
                bound[(a.asname or a.name).split(".")[0]] = f"import {a.name if a.asname else a.name.split('.')[0]}"
        elif isinstance(node, ast.ImportFrom):
            for a in node.names:
                bound[a.asname or a.name] = f"import {node.module}.{a.name}"
    return bound, read


def clobbered(nb) -> list[str]:
    """Names an exercise cell rebinds that a later chapter cell reads after an earlier one set
    them (to something else): in the student release the exercise cell stops at its stub, so
    the chapter would see another value than in the course's run. Each is a defect of the
    exercise's cell text (:data:`CONTENT`)."""
    problems, defined = [], {}
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        bound, _ = _names(cell.source)
        tags = set(cell.get("metadata", {}).get("tags", []))
        if tags & set(TAGS):
            risky = {n for n, what in bound.items()
                     if n in defined and not (what is not None and defined[n] == what)}
            for later in nb.cells[i + 1:]:
                if later.cell_type != "code" or set(later.get("metadata", {}).get("tags", [])) & set(TAGS):
                    continue
                lb, lr = _names(later.source)
                hit = risky & lr
                if hit:
                    problems.append(f"cell {i} rebinds {sorted(hit)}, read by a later cell")
                risky -= set(lb)
        else:
            defined.update(bound)
    return problems


def strip_exercise_cells(nb) -> int:
    keep = [c for c in nb.cells if not set(TAGS) & set(c.get("metadata", {}).get("tags", []))]
    removed = len(nb.cells) - len(keep)
    nb.cells = keep
    return removed


def append(nb_path: Path, execute: bool = True, timeout: int = 120) -> int:
    """Place (replacing earlier ones) the exercise cells of ``nb_path``; number of exercises."""
    exs = exercises_for(nb_path)
    nb = nbformat.read(nb_path, as_version=4)
    strip_exercise_cells(nb)
    if not exs:
        return 0
    new_code = []
    with_ids = (nb.nbformat, nb.nbformat_minor) >= (4, 5)
    # numbering in reading order: sections first, then the order of the registry within one
    order = sorted(exs, key=lambda e: (_section_end(nb, ANCHORS.get(e.id)), list(ALL_EXERCISES).index(e.id)))
    placed: list[tuple[int, list]] = []
    n_graded = n_warm = 0
    for ex in order:
        if ex.graded:
            n_graded += 1
            label = str(n_graded)
        else:
            label = "abcdefghij"[n_warm]
            n_warm += 1
        md = nbformat.v4.new_markdown_cell(_markdown(ex, label))
        code = nbformat.v4.new_code_cell(_renamed(CONTENT[ex.id][1], RENAMES.get(ex.id, {})))
        chk = nbformat.v4.new_code_cell(_check_code(ex))
        for cell, tag, suffix in ((md, "exercise", "task"), (code, "exercise", "compare"),
                                  (chk, "exercise-check", "check")):
            cell.metadata["tags"] = [tag]
            if with_ids:   # stable ids, so that a rerun gives the same file
                cell["id"] = f"{ex.id.replace('.', '-').replace('_', '-')}-{suffix}"[:64]
            else:
                cell.pop("id", None)
        placed.append((_section_end(nb, ANCHORS.get(ex.id)), [md, code, chk]))
        new_code += [code, chk]
    groups: dict[int, list] = {}
    for at, cells in placed:                       # reading order within one section
        groups.setdefault(at, []).extend(cells)
    for at in sorted(groups, reverse=True):        # later sections first: indices stay valid
        nb.cells[at:at] = groups[at]
    bad = clobbered(nb)
    if bad:
        raise ValueError(f"{nb_path.name}: " + "; ".join(bad))
    if execute:
        _execute_cells(nb, new_code, nb_path.parent, timeout)
    else:
        for c in new_code:
            c.outputs, c.execution_count = [], None
    nbformat.write(nb, nb_path)
    return len(exs)


def _execute_cells(nb, cells, cwd: Path, timeout: int) -> None:
    """Run only ``cells`` (self-contained) in a fresh kernel and store their outputs."""
    from nbclient import NotebookClient

    scratch = nbformat.v4.new_notebook(metadata=nb.metadata)
    first = nbformat.v4.new_code_cell('import matplotlib\nmatplotlib.use("Agg")')
    scratch.cells = [first] + [nbformat.v4.new_code_cell(c.source) for c in cells]
    NotebookClient(scratch, timeout=timeout, kernel_name="python3",
                   resources={"metadata": {"path": str(cwd)}}).execute()
    start = max([c.get("execution_count") or 0 for c in nb.cells if c.cell_type == "code"
                 and c not in cells] + [0])
    for k, (dst, src) in enumerate(zip(cells, scratch.cells[1:]), 1):
        dst.outputs = src.outputs
        dst.execution_count = start + k


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("notebooks", nargs="+", type=Path)
    p.add_argument("--no-execute", action="store_true",
                   help="do not run the appended cells (they are stored without outputs)")
    p.add_argument("--timeout", type=int, default=120, help="seconds per cell")
    args = p.parse_args(argv)
    status = 0
    for path in args.notebooks:
        if not path.is_file():
            print(f"skip {path}: no such notebook", file=sys.stderr)
            status = 1
            continue
        try:
            n = append(path, execute=not args.no_execute, timeout=args.timeout)
        except Exception as exc:  # one notebook's failure is reported, the others still run
            print(f"FAILED {path}: {type(exc).__name__}: {exc}", file=sys.stderr)
            status = 1
            continue
        print(f"{path}: {n} exercise(s) placed" if n else f"{path}: no exercises for this notebook")
    return status


if __name__ == "__main__":
    sys.exit(main())
