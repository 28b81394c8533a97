"""Public tests of exercise 03 (diagnose), ``admit_course/exercises/ex03_observer_fix.py``.

Tolerances: one step within 1e-12 + 1e-12 relative of the documented explicit-Euler scheme
(written out per joint below); in closed loop (``admit_course.grading.drivers.observer_run``
on ``plants.observer_data``) the whole estimate within 1e-9 relative (to its largest value) of
the documented observer's, and within 2 % of the push (plus 1 mN m) from 0.2 s after its onset.
The step inputs, the arm's data seed and the push are drawn from the student id.
Points: 2 + 1 + 2 (ungraded warm-up ``observer_step``).

``longest_period`` (graded, diagnose): the documented observer with the student's colleague's gain
(drawn from the student id) is run on ``plants.observer_data`` (3000 samples, pushed from the 100th) sampled at 0.97 and
1.03 times the answer: it must settle (move by at most 10 mN m over the last 100 samples, the push being constant) at the first and
diverge (``|τ̂| > 1e3`` N m) at the second. Points: 3.
"""
import numpy as np

from admit_course.grading import plants
from admit_course.grading.cases import Case, assert_close, close, pytest_tests, satisfies
from admit_course.grading.students import student_rng

#: the Riccati gain for a_tau = 0, q_tau = 1e4, r = 1e-3 (omega = (1e7)^(1/4)): [sqrt(2) w, -w^2]
W = 1e7 ** 0.25
GAIN = dict(L1=np.full(2, np.sqrt(2) * W), L2=np.full(2, -W**2), a_tau=np.zeros(2))


def scheme(p_hat, tau_hat, p, u, L1, L2, a_tau, dt):
    p_next, tau_next = [], []
    for i in range(len(p)):
        inn = p[i] - p_hat[i]
        p_next.append(p_hat[i] + dt * (u[i] - tau_hat[i] + L1[i] * inn))
        tau_next.append(tau_hat[i] + dt * (a_tau[i] * tau_hat[i] + L2[i] * inn))
    return np.array(p_next), np.array(tau_next)


def random_steps(seed=None, n=2, count=8):
    rng = np.random.default_rng(seed) if seed is not None else student_rng(OS, "steps")
    return [dict(p_hat=rng.normal(size=n), tau_hat=rng.normal(size=n), p=rng.normal(size=n),
                 u=rng.normal(size=n) * 5, L1=rng.uniform(50, 150, n), L2=-rng.uniform(1e3, 1e4, n),
                 a_tau=np.where(rng.random(n) < 0.5, 0.0, -rng.uniform(0.1, 5, n)),
                 dt=float(rng.uniform(1e-4, 2e-3))) for _ in range(count)]


def closed_loop(seed=None, push=None, drift=0.0, gain=GAIN):
    if seed is None:      # the student's own arm and push
        rng = student_rng(OS, "loop")
        seed = int(rng.integers(2**31))
        push = tuple(float(x) for x in np.round(rng.uniform(0.4, 1.6, 2) * rng.choice([-1, 1], 2), 3))
    d = plants.observer_data(seed=seed, push=push, drift=drift)
    return [dict(p=d["p"], u=d["u"], dt=d["dt"], **gain, _t=d["t"], _tau_ext=d["tau_ext"])]


def reference_trajectory(p, u, L1, L2, a_tau, dt, **_):
    return plants.observer_reference_run(p, u, L1, L2, a_tau, dt)


def converges(inp, out):
    t, truth = inp["_t"], inp["_tau_ext"]
    est = np.asarray(out, dtype=float)
    if est.shape != truth.shape:
        return f"expected a trajectory of shape {truth.shape}, got {est.shape}"
    late = t >= 0.5
    err = np.max(np.abs(est[late] - truth[late]))
    tol = 0.02 * np.max(np.abs(truth)) + 1e-3
    if not (err <= tol):
        return f"from t = 0.5 s the estimate is off by up to {err:.3g} N m (allowed {tol:.3g})"
    return None


OS = "ex03_observer_fix.observer_step"
CASES = [
    Case(OS, "one step of the documented scheme, random inputs", 2, random_steps,
         close(scheme, rtol=1e-12, atol=1e-12)),
    Case(OS, "closed loop: the estimate equals the documented observer's", 1, closed_loop,
         close(reference_trajectory, rtol=1e-9, rel_to_max=True), driver="observer_run"),
    Case(OS, "closed loop: the estimate converges to the push", 2, closed_loop,
         satisfies(converges), driver="observer_run"),
]


# ----------------------------------------------------------------------------- the longest period
LP = "ex03_observer_fix.longest_period"
#: the periods tried around the answer: converges at (1 - MARGIN) times it, diverges at (1 + MARGIN)
MARGIN = 0.03


def estimate_at(inp, dt, steps=3000):
    """The documented explicit-Euler observer (``plants.observer_reference_run``) with the
    colleague's gain on both joints of ``plants.observer_data`` sampled at ``dt`` (``steps``
    samples, the push from the 100th on: a lightly damped gain near its limit needs the samples)."""
    d = plants.observer_data(seed=11, T=steps * dt, dt=dt, t_push=100 * dt, push=(1.0, -0.5))
    gain = {k: np.full(2, float(inp[k])) for k in ("L1", "L2", "a_tau")}
    with np.errstate(over="ignore", invalid="ignore"):
        est = plants.observer_reference_run(d["p"], d["u"], dt=dt, **gain)
    return est, d["tau_ext"]


def period_brackets(inp, out):
    try:
        dt_max = float(out)
    except (TypeError, ValueError):
        return f"expected a number (s), got {str(out)[:100]}"
    if not (0 < dt_max < 1.0):
        return f"a period of {dt_max:g} s is not plausible"
    est, _ = estimate_at(inp, (1 - MARGIN) * dt_max)
    # the push is constant from 0.3 s on: a converging estimate settles (to the push, or near it
    # for a stable torque model a_tau < 0, which leaves a steady bias)
    late = est[-100:]
    spread = float(np.max(np.ptp(late, axis=0))) if np.all(np.isfinite(late)) else np.inf
    if not (spread <= 0.01):
        return (f"at {(1 - MARGIN) * dt_max * 1e3:.4g} ms ({1 - MARGIN:g} x your answer) the estimate "
                f"does not settle (it moves by {spread:.3g} N m over the last 100 samples)")
    est, _ = estimate_at(inp, (1 + MARGIN) * dt_max)
    if np.all(np.isfinite(est)) and np.max(np.abs(est)) <= 1e3:
        return (f"at {(1 + MARGIN) * dt_max * 1e3:.4g} ms ({1 + MARGIN:g} x your answer) the estimate "
                f"still converges: the limit is longer")
    return None


def my_period():
    from admit_course.grading.problems import problem
    return [problem(LP)]


CASES += [
    Case(LP, "your colleague's gain: converges just below your period, diverges just above", 3,
         my_period, satisfies(period_brackets), kind="correct"),
]

test_public = pytest_tests(CASES)
