"""Public test of exercise 08 (tune), ``admit_course/exercises/ex08_tuning.py``.

The gains are simulated on ``admit_course.grading.plants.TUNING_PLANT`` for 3 s and must meet
every line of ``plants.TUNING_SPEC`` (``plants.tuning_problems`` returns nothing). Points: 3.
"""
from admit_course.grading import plants
from admit_course.grading.cases import Case, pytest_tests


def meets_spec(plant):
    def verify(inputs, outputs):
        for k, out in enumerate(outputs):
            problems = plants.tuning_problems(out, plant)
            if problems:
                raise AssertionError(f"call {k}: " + "; ".join(problems))
    return verify


FG = "ex08_tuning.funnel_gains"
CASES = [
    Case(FG, "the 3 s run meets the specification", 3, lambda: [{}],
         meets_spec(plants.TUNING_PLANT)),
]

test_public = pytest_tests(CASES)
