"""Public test of exercise 08 (tune), ``admit_course/exercises/ex08_tuning.py``.

The gains are simulated on the student's own joint and funnel (``J``, ``k2``, ``load``, ``e0``,
``rho0``, ``sigma`` drawn from the student id: ``problems.problem("ex08_tuning.funnel_gains")``) for 3 s and must meet every line of
``plants.TUNING_SPEC`` (``plants.tuning_problems`` returns nothing), with the settling time in
the student's window ``[settling_time − 0.05 s, settling_time]``. Points: 3.
"""
from admit_course.grading import plants
from admit_course.grading.cases import Case, pytest_tests
from admit_course.grading.problems import problem

FG = "ex08_tuning.funnel_gains"


#: the width of a student's settling window, s
WINDOW = 0.05


def meets_spec(J_scale=1.0, load_scale=1.0, side=1.0, window=True):
    """The specification on the student's joint (scaled, or started from the other side); with
    ``window``, the settling time in the student's window, else only below ``TUNING_SPEC``'s."""
    def verify(inputs, outputs):
        for k, (inp, out) in enumerate(zip(inputs, outputs)):
            plant = plants.with_plant(J=J_scale * inp["J"], k2=inp["k2"], d=load_scale * inp["load"],
                                      e0=side * inp["e0"], rho0=inp["rho0"], sigma=inp["sigma"])
            spec = dict(plants.TUNING_SPEC)
            if window:
                spec["settling_time_s"] = inp["settling_time"]
            problems = plants.tuning_problems(out, plant, spec)
            if window and not problems:
                rep = plants.tuning_report(plants.funnel_run(*(float(v) for v in out), plant=plant))
                if not (rep["settling_time_s"] >= inp["settling_time"] - WINDOW):
                    problems.append(f"settles at {rep['settling_time_s']:.3f} s, before your window "
                                    f"[{inp['settling_time'] - WINDOW:.3f}, {inp['settling_time']:.3f}] s")
            if problems:
                raise AssertionError(f"call {k}: " + "; ".join(problems))
    return verify


CASES = [
    Case(FG, "your joint: the 3 s run meets the specification", 3, lambda: [problem(FG)],
         meets_spec()),
]

test_public = pytest_tests(CASES)
