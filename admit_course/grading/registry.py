"""The exercises of the course: which function, which notebook, which title, and where the
package implements the same thing.

Points live with the test cases (``tests/exercises/test_exNN_*.py`` public,
``tests/exercises_hidden/test_exNN_*_hidden.py`` instructor-only); :func:`points_table`
sums them per exercise.

:data:`PACKAGE_REFERENCES` names, per exercise, the package's own implementation of what the
exercise asks (``"module:qualname"``). Calling it from an exercise earns nothing:

- the grader's copy of the package has every one of them replaced by a stub (the sandbox runs
  nothing else of the package that would need them);
- :func:`admit_course.grading.check` and the public tests run the exercise with them stubbed
  for the duration of each call (:mod:`admit_course.grading.guard`), so a notebook says what the
  grader will say;
- the student release stubs those in :data:`RELEASE_STUBS` in its source too: functions nothing
  else in the package calls, whose notebook cells can fail on their own (the release tags them
  as expected failures). The others stay: the course's simulations run on them.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Exercise", "EXERCISES", "MODULES", "PACKAGE_REFERENCES", "RELEASE_STUBS",
           "points_table"]


@dataclass(frozen=True)
class Exercise:
    id: str          # "<module>.<function>"
    notebook: str    # the notebook whose exercise cells hold it ("" while it has none yet)
    title: str
    equations: str
    home: str = ""   # the notebook it belongs to (default: ``notebook``)

    def __post_init__(self):
        if not self.home:
            object.__setattr__(self, "home", self.notebook)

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
        Exercise("ex03_observer_fix.observer_step", "03", "Diagnose: a momentum observer that diverges",
                 "eqs. (13)-(14), explicit Euler"),
        Exercise("ex03_riccati_symbolic.closed_form_gain", "03", "Derive: the closed-form Riccati gain",
                 "eqs. (15)-(17) with A_tau = a != 0, sympy"),
        Exercise("ex04_admittance.admittance_step", "04", "One admittance step",
                 "eq. (19), mass-damper-spring"),
        Exercise("ex04_admittance_design.design_admittance", "04", "Design: an admittance's feel",
                 "eq. (19), stiffness and settling time"),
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
        Exercise("ex08_tuning.funnel_gains", "08", "Tune: rho_inf, p and k1 for a 3 s spec",
                 "eqs. (26)-(31)"),
        Exercise("ex09_friction.fit_friction", "09", "Identify: joint friction from the observer's residual",
                 "eq. (18) on a no-contact run"),
    )
}

#: exercise modules, in notebook order
MODULES: tuple[str, ...] = tuple(dict.fromkeys(e.module for e in EXERCISES.values()))

#: the package's own implementation of each exercise ("module:qualname"); see the module docstring
PACKAGE_REFERENCES: dict[str, tuple[str, ...]] = {
    "ex01_angles.vector_angle": ("admit_course.teleop.geometry:vector_angle",
                                 "admit_course.teleop.geometry:_angle"),
    "ex01_angles.plane_angle": ("admit_course.teleop.geometry:plane_angle",
                                "admit_course.teleop.geometry:_plane_angle"),
    "ex01_angles.wrist_coefficients": ("admit_course.teleop.geometry:wrist_k",
                                       "admit_course.teleop.geometry:_wrist_k"),
    "ex02_momentum.momentum_input": ("admit_course.estimation.observer:momentum_input",),
    "ex03_observer.riccati_gain": ("admit_course.estimation.observer:observer_gain",),
    "ex03_observer_fix.observer_step": ("admit_course.estimation.observer:observer_step",),
    "ex03_riccati_symbolic.closed_form_gain": (),
    "ex04_admittance.admittance_step": ("admit_course.admittance.models:MassDamperSpringAdmittance.step",),
    "ex04_admittance_design.design_admittance": (),
    "ex05_rbfnn.gaussian_basis": ("admit_course.control.rbfnn:rbf_features",
                                  "admit_course.control.rbfnn:RBFBasis.features"),
    "ex05_rbfnn.weight_update": ("admit_course.control.law:weight_step",),
    "ex06_performance.performance_bound": ("admit_course.control.performance:Funnel.rho",
                                           "admit_course.control.performance:Funnel.derivatives"),
    "ex06_performance.transformed_error": ("admit_course.control.performance:transform",),
    "ex07_controller.desired_velocity": ("admit_course.control.performance:desired_velocity",),
    "ex08_metrics.error_metrics": ("admit_course.loop.metrics:overshoot_strict_pct",
                                   "admit_course.loop.metrics:overshoot_pct",
                                   "admit_course.loop.metrics:settling_time"),
    "ex08_tuning.funnel_gains": (),
    "ex09_friction.fit_friction": ("admit_course.estimation.corrections:identify_friction",
                                   "admit_course.experiments.admittance:identify_plant_friction"),
}

#: references stubbed in the student release's source as well: the public wrappers of the
#: teleoperation geometry. Nothing else in the package calls them (the angle pipeline uses the
#: private helpers, which only the grader's copy stubs); their notebook cells (demonstrations
#: in notebook 01 that end with the call, nothing later reads what they would have defined)
#: become expected failures. The rest are kept for the release: the observer
#: (``observer_gain``; ``momentum_input`` in notebook 02's momentum check), the controller
#: (``rbf_features``, ``Funnel``, and ``transform``, ``desired_velocity`` in its readable
#: ``control.law``), the admittance, the metrics and the friction identification all run the
#: course's experiments.
RELEASE_STUBS: tuple[str, ...] = (
    "admit_course.teleop.geometry:vector_angle",
    "admit_course.teleop.geometry:plane_angle",
    "admit_course.teleop.geometry:wrist_k",
)


def points_table(cases) -> dict[str, dict[str, int]]:
    """``{exercise: {"public": pts, "hidden": pts}}`` for the given cases."""
    table = {eid: {"public": 0, "hidden": 0} for eid in EXERCISES}
    for c in cases:
        table.setdefault(c.exercise, {"public": 0, "hidden": 0})
        table[c.exercise]["hidden" if c.hidden else "public"] += c.points
    return table
