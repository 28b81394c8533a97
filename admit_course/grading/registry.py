"""The exercises of the course: which function, which notebook, which title.

Points live with the test cases (``tests/exercises/test_exNN_*.py`` public,
``tests/exercises_hidden/test_exNN_*_hidden.py`` instructor-only); :func:`points_table`
sums them per exercise.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Exercise", "EXERCISES", "MODULES", "points_table"]


@dataclass(frozen=True)
class Exercise:
    id: str          # "<module>.<function>"
    notebook: str    # notebook file name prefix, e.g. "01"
    title: str
    equations: str

    @property
    def module(self) -> str:
        return self.id.split(".")[0]

    @property
    def function(self) -> str:
        return self.id.split(".")[1]


EXERCISES: dict[str, Exercise] = {
    e.id: e
    for e in (
        Exercise("ex01_angles.vector_angle", "01", "Angle between two vectors", "eq. (2)"),
        Exercise("ex01_angles.plane_angle", "01", "Signed angle between two planes",
                 "eq. (2) on plane normals, signed"),
        Exercise("ex01_angles.wrist_coefficients", "01", "Wrist coefficients k1, k2",
                 "eqs. (3b)-(3d)"),
        Exercise("ex02_momentum.momentum_input", "02", "Input of the momentum dynamics",
                 "eq. (12)"),
        Exercise("ex03_observer.riccati_gain", "03", "Per-joint Riccati observer gain",
                 "eqs. (15)-(17)"),
        Exercise("ex04_admittance.admittance_step", "04", "One admittance step",
                 "eq. (19), mass-damper-spring"),
        Exercise("ex05_rbfnn.gaussian_basis", "05", "Gaussian RBF basis", "eq. (21)"),
        Exercise("ex05_rbfnn.weight_update", "05", "One sigma-modification weight update",
                 "eq. (40)"),
        Exercise("ex06_performance.performance_bound", "06", "Performance function rho(t)",
                 "eq. (26)"),
        Exercise("ex06_performance.transformed_error", "06", "Transformed error eta = P(e/rho)",
                 "eqs. (28), (30)"),
        Exercise("ex07_controller.desired_velocity", "07", "Desired joint velocity v^d",
                 "eq. (31)"),
        Exercise("ex08_metrics.error_metrics", "08", "Overshoot and settling time",
                 "section IV-B"),
    )
}

#: exercise modules, in notebook order
MODULES: tuple[str, ...] = tuple(dict.fromkeys(e.module for e in EXERCISES.values()))


def points_table(cases) -> dict[str, dict[str, int]]:
    """``{exercise: {"public": pts, "hidden": pts}}`` for the given cases."""
    table = {eid: {"public": 0, "hidden": 0} for eid in EXERCISES}
    for c in cases:
        table.setdefault(c.exercise, {"public": 0, "hidden": 0})
        table[c.exercise]["hidden" if c.hidden else "public"] += c.points
    return table
