"""Public tests of exercise 09 (identify), ``admit_course/exercises/ex09_friction.py``.

Data: no-contact runs of ``admit_course.grading.plants.friction_run`` (a two-joint arm with
friction and a load, tracking a two-tone motion, its observer's lagging residual), the arm
(friction, load, the observer's rate) and its run drawn from the student id. Tolerances: each
coefficient within 3 % of the largest of its kind (+ 0.01) of the plant's own ``F_v``, ``F_c``, ``b``;
the fitted model, on another run of the same arm, predicts the plant's friction torque and load
within 5 % RMS per joint. A fit of the residual itself, ignoring the lag, misses the first line on
every drawn arm. Points: 3 + 1.
"""
import numpy as np

from admit_course.grading import plants
from admit_course.grading.cases import Case, pytest_tests, satisfies
from admit_course.grading.problems import problem

FF = "ex09_friction.fit_friction"


def plants_friction(inp, out):
    """The coefficients are the plant's (not the lagging copy's)."""
    got = [np.asarray(x, dtype=float) for x in out]
    for name, g, true in zip(("F_v", "F_c", "b"), got, (inp["_viscous"], inp["_coulomb"], inp["_bias"])):
        true = np.asarray(true, dtype=float)
        if g.shape != true.shape:
            return f"{name} has shape {g.shape}, expected {true.shape}"
        tol = 0.03 * np.abs(true).max() + 0.01
        if not np.all(np.abs(g - true) <= tol):
            return f"{name} = {np.round(g, 4).tolist()}, the plant's {np.round(true, 4).tolist()} (tolerance {tol:.3g})"
    return None


def predicts_friction(inp, out):
    """On another run of the same arm, the fitted model gives the plant's friction and load."""
    F_v, F_c, b = (np.asarray(x, dtype=float) for x in out)
    plant = {k: tuple(float(x) for x in inp[f"_{k}"]) for k in ("viscous", "coulomb", "bias")}
    val = plants.friction_run(seed=int(inp["_seed"]) + 100, observer_rate=float(inp["observer_rate"]),
                              v_s=float(inp["v_s"]), **plant)
    for j in range(val["qd"].shape[1]):
        v = val["qd"][:, j]
        true = plants.friction_torque(v, inp["_viscous"][j], inp["_coulomb"][j], inp["v_s"]) + inp["_bias"][j]
        mine = plants.friction_torque(v, F_v[j], F_c[j], inp["v_s"]) + b[j]
        ratio = np.sqrt(np.mean((mine - true) ** 2)) / np.sqrt(np.mean(true**2))
        if not (ratio <= 0.05):
            return f"joint {j}: the fitted model misses the plant's friction by {100 * ratio:.1f} % RMS"
    return None


CASES = [
    Case(FF, "your arm's run: the plant's own F_v, F_c, b (3 % + 0.01)", 3,
         lambda: [problem(FF, private=True)], satisfies(plants_friction), kind="correct"),
    Case(FF, "the fitted model predicts the friction of another run (5 % RMS)", 1,
         lambda: [problem(FF, private=True)], satisfies(predicts_friction)),
]

test_public = pytest_tests(CASES)
