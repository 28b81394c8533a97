#!/usr/bin/env python
"""Append the exercise cells to course notebooks (idempotent).

Usage::

    python tools/append_exercises.py notebooks/01_geometry_vector.ipynb [more.ipynb ...]
    python tools/append_exercises.py --no-execute notebooks/0*.ipynb

For each notebook ``NN_*.ipynb`` whose number has exercises (see
``admit_course.grading.registry.EXERCISES``), every earlier exercise cell (any cell tagged
``exercise`` or ``exercise-check``) is removed, then, per exercise, three cells are appended:

1. a markdown cell (tag ``exercise``): the task, the frozen signature, how it is graded;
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
print(f"2 s step response: max |ours - package| = {worst:.2e} rad; final e = {e} ~ K_d^-1 tau_h = {static}")'''),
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
}


def _markdown(ex, number: int) -> str:
    what, _ = CONTENT[ex.id]
    path = f"admit_course/exercises/{ex.module}.py"
    return (
        f"## Exercise {ex.notebook}.{number}: {ex.title} ({ex.equations})\n\n"
        f"{what}\n\n"
        f"Write your solution in `{path}`, function `{ex.function}`: replace the "
        "`raise NotImplementedError(...)` by your code. **Do not change the function's name, "
        "inputs or output**: the checks call it by keyword. Its docstring gives the units, "
        "shapes and the errors to raise.\n\n"
        "The next cell compares your function with the course's own implementation; the cell "
        "after it runs the public tests, one line per test with its points (restart the kernel "
        "after editing the file). The instructor grades with further hidden tests: other "
        "random inputs, edge cases and bad inputs."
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
