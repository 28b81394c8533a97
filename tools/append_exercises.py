#!/usr/bin/env python
"""Append the exercise cells to course notebooks (idempotent).

Usage::

    python tools/append_exercises.py notebooks/01_geometry_vector.ipynb [more.ipynb ...]
    python tools/append_exercises.py --no-execute notebooks/0*.ipynb

For each notebook ``NN_*.ipynb`` whose number has exercises (see
``admit_course.grading.registry.EXERCISES``), every earlier exercise cell (any cell tagged
``exercise`` or ``exercise-check``) is removed, then, per exercise, three cells are appended:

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

from admit_course.grading.registry import EXERCISES  # noqa: E402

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

# the Riccati gain of exercise 03.1 (a_tau = 0, q_tau = 1e4, r = 1e-3) on both joints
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
    "ex03_riccati_symbolic.closed_form_gain": (
        "Exercise 03.1 solves the filter ARE (eq. 16) numerically, section 2 by hand for "
        "`A_τ = 0`. Derive it for a stable torque model `A_τ = a < 0`: one joint, "
        "`A = [[0, −1], [0, a]]`, `C = [1, 0]`, `Q = diag(0, q)`, `R = r`. Write "
        "`P = [[p1, p2], [p2, p3]]`, take the three scalar equations of "
        "`A P + P Aᵀ − P Cᵀ R⁻¹ C P + Q = 0`, eliminate `p2`, `p3` and keep the root for which `P` "
        "is positive definite. `closed_form_gain() -> (L1, L2)` returns `L = P Cᵀ R⁻¹` (eq. 15) as "
        "two sympy expressions in the module's symbols `a` (negative), `q` and `r` (positive) "
        "only; any form equal to the solution counts. At `a = 0` they reduce to "
        "`[√2 ω, −ω²]`, `ω = (q/r)^(1/4)`.",
        '''import numpy as np
import scipy.linalg
import sympy as sp
from admit_course.estimation.observer import momentum_state_space, observer_gain, process_noise
from admit_course.exercises.ex03_riccati_symbolic import a, closed_form_gain, q, r

L1, L2 = closed_form_gain()
assert (L1.free_symbols | L2.free_symbols) <= {a, q, r}, "use only the module's symbols a, q, r"
for av, qv, rv in ((-0.5, 1e4, 1e-3), (-5.0, 1e3, 1e-3), (-2.0, 1e8, 1.0)):
    at = {a: sp.Float(av, 30), q: sp.Float(qv, 30), r: sp.Float(rv, 30)}
    mine = np.array([complex(sp.N(L.subs(at), 30)) for L in (L1, L2)])
    assert np.all(np.abs(mine.imag) <= 1e-12 * np.abs(mine.real)), f"complex at {at}: {mine}"
    mine = mine.real
    A, B, C = momentum_state_space(1, A_tau=av)
    L_pkg, _ = observer_gain(A, C, process_noise(qv, 1), np.array([[rv]]))
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, qv]), np.array([[rv]]))
    np.testing.assert_allclose(mine, np.ravel(L_pkg), rtol=1e-8)
    np.testing.assert_allclose(mine, np.ravel(P @ C.T) / rv, rtol=1e-8)
    print(f"a={av:5.1f} q={qv:6.0e} r={rv:6.0e}: L = {np.round(mine, 3)} == observer_gain == scipy's ARE")
omega = (q / r) ** sp.Rational(1, 4)
limit = [sp.simplify(sp.limit(L, a, 0, "-")) for L in (L1, L2)]
assert sp.simplify(limit[0] - sp.sqrt(2) * omega) == 0 and sp.simplify(limit[1] + omega**2) == 0
print("a -> 0: L1 ->", limit[0], ", L2 ->", limit[1], "(sympy): the random walk's [sqrt(2) w, -w^2]")'''),
    "ex04_admittance.admittance_step": (
        "One semi-implicit Euler step of `M_d ë + D_d ė + K_d e = τ_h` (eq. 19 with inertia and "
        "damping, `e = q_r − q_d`, `τ_h = −τ̂_ext`), element-wise per joint, with `ValueError` "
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
        "Implement the Gaussian basis of eq. (21), `s_i(z) = exp(−‖z − u_i‖² / σ_i²)`, for "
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
        "`d` the controller does not know, regulated from `e(0) = 0.2` rad by the course's law: "
        "`ρ(t)` of eq. (26) from `ρ0 = 0.3` rad with σ = 5 (the near bound on the overshoot side, "
        "as in this notebook), `η` of eq. (28), `v^d` of eq. (31) and a velocity loop "
        "`τ = −k2 (q̇ − v^d)`. `funnel_gains() -> (rho_inf, p, k1)` (rad, 1/s, 1/s) returns your "
        "choice. Over the 3 s run it must meet `plants.TUNING_SPEC`: the error never leaves the "
        "funnel, it settles to 5 % of `|e(0)|` within 0.8 s and overshoots by at most 5 %, "
        "`max |τ| ≤ 30` N m, `max |e| ≤ 6` mrad from 1.5 s on, and the funnel guarantees "
        "`max(1, σ) ρ∞ ≤ 10` mrad. `plants.tuning_problems((rho_inf, p, k1))` lists what a choice "
        "fails: explore with it (what does `k1` do to the settling and to the torque? `p`?).",
        '''import numpy as np
from admit_course.control.performance import Funnel, FunnelError, desired_velocity, transform
from admit_course.grading import plants
from admit_course.loop import metrics
from admit_course.exercises.ex08_tuning import funnel_gains

rho_inf, p, k1 = (float(v) for v in funnel_gains())
plant, spec = plants.TUNING_PLANT, plants.TUNING_SPEC
run = plants.funnel_run(rho_inf, p, k1)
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
    print(f"  {key:26s} {measured[key]:9.4g}  (<= {limit:g})  {'met' if measured[key] <= limit else 'NOT MET'}")'''),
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
    "ex03_observer_fix.observer_step": {
        "graded": (
            "The next cell runs the colleague's step and yours through "
            "`admit_course.grading.drivers.observer_run` on `admit_course.grading.plants.observer_data()` "
            "(a two-joint arm pushed with (1, −0.5) N m from 0.3 s), with exercise 03.1's gain from "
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
        "frozen": ("**Do not change the function's name or output, nor the module's symbols `a`, "
                   "`q`, `r`**: the checks evaluate your expressions in these symbols (their "
                   "assumptions, `a` negative, `q` and `r` positive, decide how sympy simplifies). "
                   "The module docstring gives the equations; the function's docstring, what to return."),
        "graded": (
            "The next cell evaluates your expressions (30 digits) at three points and compares "
            "them with the package's `observer_gain` and with scipy's ARE solution, then lets "
            "sympy take the limit `a → 0`. The cell after it runs the public tests, "
            f"{_RESTART}: six points against scipy (1e-8 relative) and the limit `a → 0`. The "
            "instructor grades with further hidden tests: sympy must show your expressions equal "
            "to the closed form, and a wide range of `a, q, r` against scipy."),
    },
    "ex04_admittance_design.design_admittance": {
        "graded": (
            "The next cell designs `K_d = 40` N m/rad and `t_s = 0.5` s for ζ = 0.6, 1 and 1.5, "
            "steps the package's `MassDamperSpringAdmittance` (exact zero-order hold at 1 kHz) "
            "under a constant 2 N m push, and measures the settling time and the overshoot with "
            "`admit_course.loop.metrics`. The cell after it runs the public tests, "
            f"{_RESTART}: two critically damped designs and one with ζ = 0.8 against an "
            "independent computation (2e-3 relative), and the ζ = 0.8 design simulated (settling "
            "within 1 % of `t_s`, the overshoot within 0.5 points of `100 exp(−ζπ/√(1−ζ²))` %). "
            "The instructor grades with further hidden tests: other stiffnesses, settling times "
            "and damping ratios, and bad inputs."),
    },
    "ex08_tuning.funnel_gains": {
        "frozen": ("**Do not change the function's name or output** (three numbers): the checks "
                   "simulate the loop with them. The module docstring gives the loop and the "
                   "specification."),
        "graded": (
            "The next cell simulates your gains with `plants.funnel_run`, rebuilds the same loop "
            "from the package's `Funnel`, `transform` and `desired_velocity` (notebooks 06 and 07) "
            "to show that it is the course's control law, and prints each line of the "
            "specification, measured with `admit_course.loop.metrics`. The cell after it runs the "
            f"public test, {_RESTART}: the specification on this plant. The instructor grades with "
            "the same specification on two other plants, a heavier joint with a heavier load and "
            "a start on the other side: leave some margin."),
    },
}


def _markdown(ex, number: int) -> str:
    what, _ = CONTENT[ex.id]
    extra = OVERRIDES.get(ex.id, {})
    path = f"admit_course/exercises/{ex.module}.py"
    return (
        f"## Exercise {ex.notebook}.{number}: {ex.title} ({ex.equations})\n\n"
        f"{what}\n\n"
        f"Write your solution in `{path}`, function `{ex.function}`: replace the "
        f"`raise NotImplementedError(...)` by your code. {extra.get('frozen', FROZEN)}\n\n"
        f"{extra.get('graded', GRADED)}"
    )


def _check_code(ex) -> str:
    return f'from admit_course.grading import check\n\n_ = check("{ex.id}")'


def exercises_for(nb_path: Path) -> list:
    m = re.match(r"^(\d\d)_", nb_path.name)
    if not m:
        return []
    return [e for e in EXERCISES.values() if e.notebook == m.group(1)]


def strip_exercise_cells(nb) -> int:
    keep = [c for c in nb.cells if not set(TAGS) & set(c.get("metadata", {}).get("tags", []))]
    removed = len(nb.cells) - len(keep)
    nb.cells = keep
    return removed


def append(nb_path: Path, execute: bool = True, timeout: int = 120) -> int:
    """Append (replacing earlier ones) the exercise cells of ``nb_path``; number of exercises."""
    exs = exercises_for(nb_path)
    nb = nbformat.read(nb_path, as_version=4)
    strip_exercise_cells(nb)
    if not exs:
        return 0
    new_code = []
    with_ids = (nb.nbformat, nb.nbformat_minor) >= (4, 5)
    for i, ex in enumerate(exs, 1):
        md = nbformat.v4.new_markdown_cell(_markdown(ex, i))
        code = nbformat.v4.new_code_cell(CONTENT[ex.id][1])
        chk = nbformat.v4.new_code_cell(_check_code(ex))
        for cell, tag, suffix in ((md, "exercise", "task"), (code, "exercise", "compare"),
                                  (chk, "exercise-check", "check")):
            cell.metadata["tags"] = [tag]
            if with_ids:   # stable ids, so that a rerun gives the same file
                cell["id"] = f"{ex.id.replace('.', '-').replace('_', '-')}-{suffix}"[:64]
            else:
                cell.pop("id", None)
        nb.cells += [md, code, chk]
        new_code += [code, chk]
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
        print(f"{path}: {n} exercise(s) appended" if n else f"{path}: no exercises for this notebook")
    return status


if __name__ == "__main__":
    sys.exit(main())
