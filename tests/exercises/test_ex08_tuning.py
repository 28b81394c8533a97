"""Public test of exercise 08 (tune), ``admit_course/exercises/ex08_tuning.py``.

The gains are simulated on the student's own joint (``J``, ``load``, ``e0`` drawn from the
student id: ``problems.problem("ex08_tuning.funnel_gains")``, otherwise
``admit_course.grading.plants.TUNING_PLANT``) for 3 s and must meet every line of
``plants.TUNING_SPEC`` (``plants.tuning_problems`` returns nothing). Points: 3.
"""
from admit_course.grading import plants
from admit_course.grading.cases import Case, pytest_tests
from admit_course.grading.problems import problem

FG = "ex08_tuning.funnel_gains"


def meets_spec(J_scale=1.0, load_scale=1.0, side=1.0):
    """The specification on the student's joint (scaled, or started from the other side)."""
    def verify(inputs, outputs):
        for k, (inp, out) in enumerate(zip(inputs, outputs)):
            plant = plants.with_plant(J=J_scale * inp["J"], d=load_scale * inp["load"],
                                      e0=side * inp["e0"])
            problems = plants.tuning_problems(out, plant)
            if problems:
                raise AssertionError(f"call {k}: " + "; ".join(problems))
    return verify


CASES = [
    Case(FG, "your joint: the 3 s run meets the specification", 3, lambda: [problem(FG)],
         meets_spec()),
]

test_public = pytest_tests(CASES)
