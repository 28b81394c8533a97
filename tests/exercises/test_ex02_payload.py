"""Public test of exercise 02 (identify), ``admit_course/exercises/ex02_payload.py``.

On the student's own run: the pendulum is simulated again with the identified payload under the
same torque (scipy DOP853, ``admit_course.grading.problems.pendulum_run``) and its motion
compared with the run: the RMS of ``q_sim − q`` within 1 % of the RMS of ``q``. Points: 4.
"""
import numpy as np

from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import pendulum_run, problem

EX = "ex02_payload.payload_mass"
PLANT = ("link_mass", "link_com", "link_inertia", "length")


def replays(amplitude_scale=1.0, period_scale=1.0, rtol=0.01):
    """The run simulated with the student's mass matches the plant's (same or another torque)."""
    def prop(inp, out):
        m = float(np.asarray(out, dtype=float).ravel()[0])
        if not (0.0 <= m <= 20.0):
            return f"payload {m:g} kg is outside [0, 20] kg"
        args = [inp[k] for k in PLANT]
        A, P = inp["_amplitude"] * amplitude_scale, inp["_period"] * period_scale
        _, q_true, _, _ = pendulum_run(inp["_payload"], *args, A, P, inp["damping"])
        _, q_sim, _, _ = pendulum_run(m, *args, A, P, inp["damping"])
        err = float(np.sqrt(np.mean((q_sim - q_true) ** 2)))
        scale = float(np.sqrt(np.mean(q_true**2)))
        if not (err <= rtol * scale):
            return (f"with {m:.4g} kg the simulated swing differs from the run by {err:.3g} rad RMS "
                    f"(allowed {rtol * scale:.3g})")
        return None
    return prop


CASES = [
    Case(EX, "your run: the identified payload replays the run", 4,
         lambda: [problem(EX, private=True)], satisfies(replays()), kind="correct"),
]

test_public = pytest_tests(CASES)
