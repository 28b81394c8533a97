"""Public tests of exercise 08 (``admit_course/exercises/ex08_metrics.py``).

Tolerances (sampling at dt = 1 ms): settling time within one sample (1e-3 s) of the analytic
value; overshoot within 0.01 percentage points of ``100·exp(−ζπ/√(1−ζ²))``. Points: 2 + 2.
"""
import math

import numpy as np

from admit_course.grading.cases import Case, close, pytest_tests

DT = 1e-3


def first_order():
    t = np.arange(0.0, 5.0, DT)
    return [dict(t=t, e=e0 * np.exp(-a * t)) for e0, a in ((0.1, 2.0), (-0.2, 3.0))]


def first_order_oracle(t, e, band=0.05):
    a = -math.log(abs(e[1] / e[0])) / (t[1] - t[0])
    return 0.0, math.log(1.0 / 0.05) / a


def second_order():
    t = np.arange(0.0, 10.0, DT)
    out = []
    for zeta, wn in ((0.3, 4.0), (0.6, 3.0)):
        wd = wn * math.sqrt(1 - zeta**2)
        # error of a unit step response, decays from 1 and crosses zero once per half period
        e = np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
        out.append(dict(t=t, e=0.1 * e, _zeta=zeta))
    return out


def strip(fn):
    return lambda: [{k: v for k, v in d.items() if not k.startswith("_")} for d in fn()]


def overshoot_only(inputs, outputs):
    from admit_course.grading.cases import assert_close

    for k, (full, out) in enumerate(zip(second_order(), outputs)):
        z = full["_zeta"]
        expected = 100 * math.exp(-z * math.pi / math.sqrt(1 - z**2))
        if not isinstance(out, tuple) or len(out) != 2:
            raise AssertionError(f"call {k}: expected (overshoot_pct, settling_time_s), got {out!r}")
        assert_close(out[0], expected, rtol=0.0, atol=0.01, what=f"call {k}, overshoot")


EM = "ex08_metrics.error_metrics"
CASES = [
    Case(EM, "first-order decay: no overshoot, settling ln(20)/a", 2, first_order,
         close(first_order_oracle, rtol=0.0, atol=DT)),
    Case(EM, "second order: overshoot exp(-zeta pi / sqrt(1 - zeta^2))", 2, strip(second_order),
         overshoot_only),
]

test_public = pytest_tests(CASES)
