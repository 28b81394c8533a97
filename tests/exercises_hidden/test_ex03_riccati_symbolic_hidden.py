"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 03 (derive).

For the student's handle, ``L1`` and ``L2`` must be *symbolically* equal to the closed form
(sympy shows the difference is 0, possibly after the change of variables ``q = r w⁴``; asked in
a separate process with a 20 s limit, ``admit_course.grading.symbolic.equal``, after a 30-digit
numeric test at two points); for a second handle drawn from the same id (salt ``hidden-1``),
agree with scipy's ARE gain over a wide range (1e-8 relative). Points: 3 + 1.
"""
import sys
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex03_riccati_symbolic import SYMBOLS, matches, scipy_gain  # noqa: E402

from admit_course.grading.cases import Case, pytest_tests, satisfies  # noqa: E402
from admit_course.grading.codec import SympyTree  # noqa: E402
from admit_course.grading.problems import problem  # noqa: E402
from admit_course.grading.symbolic import equal  # noqa: E402

_a = sp.Symbol("a", negative=True)
_q, _r = sp.symbols("q r", positive=True)


def reference(lever_cm, direction):
    """The closed form for a handle, written independently of the solution's form: with
    ``l = lever_cm/100`` and ``b = direction l``, ``L1 = a + sqrt(a² + 2 l sqrt(q)/sqrt(r))`` and
    ``L2 = p2/r = (l sqrt(q/r) + a L1) / b`` (the (1,1) and (2,2) equations combined)."""
    ell = sp.Rational(int(lever_cm), 100)
    b = int(direction) * ell
    L1 = _a + sp.sqrt(_a**2 + 2 * ell * sp.sqrt(_q) / sp.sqrt(_r))
    return L1, (ell * sp.sqrt(_q / _r) + _a * L1) / b
CHECK_POINTS = [dict(a=-0.7, q=3.0, r=0.2), dict(a=-3.0, q=50.0, r=0.01)]
#: q = r w^4 turns sqrt(q/r) into w^2: sympy then shows the usual equivalent forms equal
_w = sp.Symbol("w", positive=True)
SUBSTITUTIONS = {"q": _r * _w**4}
CHECK_SYMBOLS = dict(SYMBOLS, w={"positive": True})


def symbolically_equal(inp, out):
    if not (isinstance(out, tuple) and len(out) == 2 and all(isinstance(x, SympyTree) for x in out)):
        return f"expected two sympy expressions (L1, L2), got {str(out)[:120]}"
    for name, expr, ref in zip(("L1", "L2"), out, reference(inp["lever_cm"], inp["direction"])):
        ok, msg = equal(expr.tree, ref, CHECK_SYMBOLS, CHECK_POINTS, SUBSTITUTIONS)
        if not ok:
            return f"{name}: {msg}"
    return None


def wide_points():
    rng = np.random.default_rng(1331)
    return [dict(a=float(-10 ** rng.uniform(-3, 2)), q=float(10 ** rng.uniform(-1, 8)),
                 r=float(10 ** rng.uniform(-5, 0))) for _ in range(10)]


CG = "ex03_riccati_symbolic.closed_form_gain"
CASES = [
    Case(CG, "your handle: symbolically equal to the closed form", 3, lambda: [problem(CG)],
         satisfies(symbolically_equal, allow_nonfinite=True), kind="correct"),
    Case(CG, "another handle: a wide range of a, q, r against scipy", 1,
         lambda: [problem(CG, salt="hidden-1")],
         satisfies(matches(wide_points(), scipy_gain), allow_nonfinite=True), kind="correct"),
]

test_hidden = pytest_tests(CASES)


def test_the_reference_forms_agree():
    for lever_cm, direction in ((100, -1), (35, 1), (47, -1)):
        L1, L2 = reference(lever_cm, direction)
        b = direction * sp.Rational(lever_cm, 100)
        assert sp.simplify(L2 - L1**2 / (2 * b)) == 0
