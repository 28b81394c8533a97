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
- the student release stubs those in :data:`RELEASE_STUBS` in its source too (none: no graded
  exercise is a package function nothing else calls).

:data:`WARMUP_REFERENCES` does the same for the ungraded warm-ups, during their notebook
self-check only.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Exercise", "EXERCISES", "ALL_EXERCISES", "WARMUPS", "KINDS", "THINKING_KINDS", "MODULES", "PACKAGE_REFERENCES", "WARMUP_REFERENCES",
           "RELEASE_STUBS",
           "points_table"]


#: what a graded exercise asks a student to do beyond transcribing a formula
THINKING_KINDS = ("tune", "diagnose", "derive", "design", "identify", "predict")
#: every kind: a thinking kind, ``"implement"`` (a graded implementation of a formula that is
#: not a function of the package) or ``"warm-up"`` (ungraded: a formula transcription whose
#: notebook cell checks it against the package's own function)
KINDS = THINKING_KINDS + ("implement", "warm-up")


@dataclass(frozen=True)
class Exercise:
    id: str          # "<module>.<function>"
    notebook: str    # the notebook whose cells hold it
    title: str
    equations: str
    kind: str = "warm-up"
    home: str = ""   # the notebook it belongs to (default: ``notebook``)

    def __post_init__(self):
        if not self.home:
            object.__setattr__(self, "home", self.notebook)
        if self.kind not in KINDS:
            raise ValueError(f"{self.id}: kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def module(self) -> str:
        return self.id.split(".")[0]

    @property
    def function(self) -> str:
        return self.id.split(".")[1]

    @property
    def graded(self) -> bool:
        return self.kind != "warm-up"

    @property
    def thinking(self) -> bool:
        return self.kind in THINKING_KINDS


#: the exercises, one a row: ``id | notebook | kind | title | equations`` (read by :func:`_table`)
_TABLE = """
ex01_angles.vector_angle                 | 01 | warm-up   | Angle between two vectors | eq. (2)
ex01_angles.plane_angle                  | 01 | warm-up   | Signed angle between two planes | eq. (2) on plane normals, signed
ex01_angles.wrist_coefficients           | 01 | warm-up   | Wrist coefficients k1, k2 | eqs. (3b)-(3d)
ex01_noise.angle_jitter                  | 01 | predict   | Predict: how much a Kinect's jitter shakes an angle | eq. (2) under noise
ex02_momentum.momentum_input             | 02 | warm-up   | Input of the momentum dynamics | eq. (12)
ex02_payload.payload_mass                | 02 | identify  | Identify: the payload from a run | eqs. (4)-(5), a pendulum's momentum
ex03_observer.riccati_gain               | 03 | warm-up   | Per-joint Riccati observer gain | eqs. (15)-(17)
ex03_weights.riccati_weights             | 03 | tune      | Tune: the Riccati weight for a rise time | eqs. (15)-(17), step response
ex03_observer_fix.observer_step          | 03 | warm-up   | Fix a momentum observer's step | eqs. (13)-(14), explicit Euler
ex03_observer_fix.longest_period         | 03 | diagnose  | Diagnose: the control period at which an observer diverges | eqs. (13)-(15), explicit Euler's stability
ex03_riccati_symbolic.closed_form_gain   | 03 | derive    | Derive: the closed-form Riccati gain | eqs. (15)-(17) with A_tau = a != 0, sympy
ex04_admittance.admittance_step          | 04 | warm-up   | One admittance step | eq. (19), mass-damper-spring
ex04_admittance_design.design_admittance | 04 | design    | Design: an admittance's feel | eq. (19), stiffness and settling time
ex04_push.peak_bend                      | 04 | predict   | Predict: the largest bend a short push causes | eq. (19), a pulse response
ex05_rbfnn.gaussian_basis                | 05 | warm-up   | Gaussian RBF basis | eq. (21)
ex05_rbfnn.weight_update                 | 05 | warm-up   | One sigma-modification weight update | eq. (40)
ex05_rbfnn.smallest_leak                 | 05 | design    | Design: the leak that bounds a drifting network | eq. (40) under a persistent error
ex05_centres.fewest_centres              | 05 | design    | Design: the fewest RBF centres for an accuracy | eqs. (20)-(21), least squares
ex06_performance.performance_bound       | 06 | warm-up   | Performance function rho(t) | eq. (26)
ex06_performance.transformed_error       | 06 | warm-up   | Transformed error eta = P(e/rho) | eqs. (28), (30)
ex06_funnel.funnel_rate                  | 06 | design    | Design: the funnel's decay rate for a deadline | eq. (26)
ex07_controller.desired_velocity         | 07 | warm-up   | Desired joint velocity v^d | eq. (31)
ex07_diagnose.first_violation            | 07 | diagnose  | Diagnose: where a logged run left its funnel | eqs. (26)-(29)
ex08_metrics.error_metrics               | 08 | warm-up   | Overshoot and settling time | section IV-B
ex08_push.steady_error                   | 08 | predict   | Predict: the error a steady push leaves in the funnel | eqs. (26)-(31), the funnel's inverse
ex08_tuning.funnel_gains                 | 08 | tune      | Tune: rho_inf, p and k1 for a 3 s spec | eqs. (26)-(31)
ex09_friction.fit_friction               | 09 | identify  | Identify: the joint friction behind the observer's lag | eqs. (13), (18) on a no-contact run
ex10_armature.predict_torque             | 10 | identify  | Identify: an arm's torque, rotors the regressor lacks included | eq. (4) linear in its parameters, least squares
"""


def _table(text: str) -> tuple[Exercise, ...]:
    """The rows of a ``|``-separated table of exercises (:data:`_TABLE`), in order; a row
    without its five fields is a ValueError naming it."""
    rows = []
    for k, line in enumerate(text.strip().splitlines(), 1):
        cells = [c.strip() for c in line.split("|")]
        if len(cells) != 5 or not all(cells):
            raise ValueError(f"exercise table, row {k}: expected id | notebook | kind | title | "
                             f"equations, got {line!r}")
        eid, notebook, kind, title, equations = cells
        rows.append(Exercise(eid, notebook, title, equations, kind))
    return tuple(rows)


_ALL = _table(_TABLE)

#: every exercise of the course, graded or warm-up, in notebook order
ALL_EXERCISES: dict[str, Exercise] = {e.id: e for e in _ALL}
#: the graded exercises (the grader runs these; a warm-up is checked in its notebook only)
EXERCISES: dict[str, Exercise] = {e.id: e for e in _ALL if e.graded}
#: the ungraded warm-ups
WARMUPS: dict[str, Exercise] = {e.id: e for e in _ALL if not e.graded}

#: modules of the graded exercises, in notebook order (what the grader takes from a submission)
MODULES: tuple[str, ...] = tuple(dict.fromkeys(e.module for e in EXERCISES.values()))

#: the package's own implementation of each exercise ("module:qualname"); see the module docstring
PACKAGE_REFERENCES: dict[str, tuple[str, ...]] = {
    "ex03_observer_fix.longest_period": (),
    "ex03_riccati_symbolic.closed_form_gain": (),
    "ex04_admittance_design.design_admittance": (),
    "ex05_rbfnn.smallest_leak": (),
    "ex08_tuning.funnel_gains": (),
    "ex01_noise.angle_jitter": (),
    "ex02_payload.payload_mass": (),
    "ex03_weights.riccati_weights": (),
    "ex04_push.peak_bend": (),
    "ex05_centres.fewest_centres": (),
    "ex06_funnel.funnel_rate": (),
    "ex07_diagnose.first_violation": (),
    "ex08_push.steady_error": (),
    "ex09_friction.fit_friction": (),
    "ex10_armature.predict_torque": (),
}

#: the same for the warm-ups: stubbed while their notebook self-check runs (so it says whether
#: the student's own version is right), not in the grader's copy (they earn nothing)
WARMUP_REFERENCES: dict[str, tuple[str, ...]] = {
    "ex01_angles.vector_angle": ("admit_course.teleop.geometry:vector_angle",
                                 "admit_course.teleop.geometry:_angle"),
    "ex01_angles.plane_angle": ("admit_course.teleop.geometry:plane_angle",
                                "admit_course.teleop.geometry:_plane_angle"),
    "ex01_angles.wrist_coefficients": ("admit_course.teleop.geometry:wrist_k",
                                       "admit_course.teleop.geometry:_wrist_k"),
    "ex02_momentum.momentum_input": ("admit_course.estimation.observer:momentum_input",),
    "ex03_observer.riccati_gain": ("admit_course.estimation.observer:observer_gain",),
    "ex03_observer_fix.observer_step": ("admit_course.estimation.observer:observer_step",),
    "ex04_admittance.admittance_step": ("admit_course.admittance.models:MassDamperSpringAdmittance.step",),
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
}

#: references stubbed in the student release's source as well. None: no graded exercise is a
#: function of the package (the graded ones are problems drawn per student, or an
#: implementation the package does not ship), so the release runs every notebook whole; the
#: warm-ups' package functions stay, their notebook cells check a student's version against them.
RELEASE_STUBS: tuple[str, ...] = ()


def points_table(cases) -> dict[str, dict[str, int]]:
    """``{exercise: {"public": pts, "hidden": pts}}`` for the given cases."""
    table = {eid: {"public": 0, "hidden": 0} for eid in EXERCISES}
    for c in cases:
        if c.exercise in WARMUPS:
            continue
        table.setdefault(c.exercise, {"public": 0, "hidden": 0})
        table[c.exercise]["hidden" if c.hidden else "public"] += c.points
    return table
