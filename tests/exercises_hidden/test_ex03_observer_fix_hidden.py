"""INSTRUCTOR-ONLY-HIDDEN-TESTS for exercise 03 (diagnose).

Tolerances as the public tests: one step 1e-12 relative; in closed loop (another arm, another
push, a slow drift, a stable torque model a_tau < 0 and a faster gain) the estimate within 1e-9
(relative to its largest value) of the documented observer's; with the random-walk model
(a_tau = 0, which has no steady bias on a constant push) within 2 % of the largest external
torque (plus 1 mN m) from 0.5 s on. Points: 2 + 1 + 2 + 2 (ungraded warm-up ``observer_step``).

``longest_period`` (graded): the same bracket as the public test for two more colleagues' gains
drawn from the student id (salts ``hidden-1``, ``hidden-2``). Points: 2 + 1.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "exercises"))
from test_ex03_observer_fix import (LP, closed_loop, converges, period_brackets,  # noqa: E402
                                    random_steps, reference_trajectory, scheme)

from admit_course.grading.cases import Case, close, pytest_tests, raises, satisfies  # noqa: E402


def _gain(a, q, r, n=2):
    w2 = np.sqrt(q / r)
    L1 = a + np.sqrt(a * a + 2 * w2)
    return dict(L1=np.full(n, L1), L2=np.full(n, -L1 * L1 / 2), a_tau=np.full(n, a))


def other_loops():
    return (closed_loop(seed=11, push=(-0.8, 1.2), drift=0.3, gain=_gain(-2.0, 1e4, 1e-3))
            + closed_loop(seed=12, push=(2.0, 0.4), drift=0.0, gain=_gain(0.0, 1e5, 1e-3)))


def converging_loops():
    return (closed_loop(seed=13, push=(-0.8, 1.2), drift=0.3, gain=_gain(0.0, 1e4, 1e-3))
            + closed_loop(seed=12, push=(2.0, 0.4), drift=0.0, gain=_gain(0.0, 1e5, 1e-3)))


def bad():
    ok = dict(p_hat=np.zeros(2), tau_hat=np.zeros(2), p=np.ones(2), u=np.ones(2),
              L1=np.full(2, 80.0), L2=np.full(2, -3000.0), a_tau=np.zeros(2), dt=1e-3)
    return [dict(ok, dt=0.0), dict(ok, p=np.ones(3)), dict(ok, u=np.array([np.nan, 0.0])),
            dict(ok, a_tau=np.array([0.5, 0.0])), dict(ok, L1=np.full((2, 2), 80.0))]


OS = "ex03_observer_fix.observer_step"
CASES = [
    Case(OS, "7 joints, random inputs, stable and random-walk torque models", 2,
         lambda: random_steps(seed=13031, n=7, count=6), close(scheme, rtol=1e-12, atol=1e-12)),
    Case(OS, "closed loop, other arms and gains: equals the documented observer", 1, other_loops,
         close(reference_trajectory, rtol=1e-9, rel_to_max=True), driver="observer_run"),
    Case(OS, "closed loop, other arms and gains: converges to the external torque", 2,
         converging_loops, satisfies(converges), driver="observer_run"),
    Case(OS, "dt <= 0, shapes, NaN, a_tau > 0 raise ValueError", 2, bad, raises("ValueError")),
]

from admit_course.grading.problems import problem  # noqa: E402

CASES += [
    Case(LP, "another colleague's gain: converges below, diverges above", 2,
         lambda: [problem(LP, salt="hidden-1")], satisfies(period_brackets), kind="correct"),
    Case(LP, "a third colleague's gain: converges below, diverges above", 1,
         lambda: [problem(LP, salt="hidden-2")], satisfies(period_brackets), kind="correct"),
]

test_hidden = pytest_tests(CASES)


def test_the_given_step_diverges_and_each_fix_alone_is_not_enough():
    from admit_course.exercises import ex03_observer_fix as ex
    from admit_course.grading.drivers import observer_run

    inp = {k: v for k, v in closed_loop()[0].items() if not k.startswith("_")}
    with np.errstate(all="ignore"):
        given = observer_run(ex._observer_step_as_given, **inp)
    assert not np.all(np.isfinite(given)) or np.abs(given).max() > 1e6
    fixed = observer_run(ex.observer_step, **inp)
    assert converges(closed_loop()[0], fixed) is None
