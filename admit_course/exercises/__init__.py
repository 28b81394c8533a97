"""Student exercises, one or more modules per notebook 01–10.

Each module holds functions with a **frozen signature** (do not change the name, the inputs or
the shape of the output: the checks and the grader call them by keyword) whose reference
solution sits between ``# BEGIN SOLUTION`` and ``# END SOLUTION``. The student release
(``python -m admit_course.grading release DEST``) replaces each such block by
``raise NotImplementedError(...)``.

Nothing else in :mod:`admit_course` imports this package, so the course keeps working in a
student release; the notebooks import an exercise and compare it with the package.

The graded exercises draw their numbers from the student's id
(:mod:`admit_course.grading.problems`); the formula transcriptions are ungraded warm-ups.
``python -m admit_course.grading --list`` prints every exercise with its notebook, cell, kind and
points.

==============================  ===========================================  ==================
module                          exercises (kind)                             notebook
==============================  ===========================================  ==================
``ex01_angles``                 ``vector_angle``, ``plane_angle``,           01 (eqs. 2, 3)
                                ``wrist_coefficients`` (warm-ups)
``ex01_noise``                  ``angle_jitter`` (predict)                   01 (eq. 2)
``ex02_momentum``               ``momentum_input`` (warm-up)                 02 (eq. 12)
``ex02_payload``                ``payload_mass`` (identify)                  02 (eqs. 4–5)
``ex03_observer``               ``riccati_gain`` (warm-up)                   03 (eqs. 15–17)
``ex03_riccati_symbolic``       ``closed_form_gain`` (derive, sympy)         03 (eqs. 15–17)
``ex03_weights``                ``riccati_weights`` (tune)                   03 (eqs. 15–17)
``ex03_observer_fix``           ``observer_step`` (diagnose)                 03 (eqs. 13–14)
``ex04_admittance``             ``admittance_step`` (warm-up)                04 (eq. 19)
``ex04_admittance_design``      ``design_admittance`` (design)               04 (eq. 19)
``ex04_push``                   ``peak_bend`` (predict)                      04 (eq. 19)
``ex05_rbfnn``                  ``gaussian_basis`` (warm-up),                05 (eqs. 21, 40)
                                ``weight_update`` (implement)
``ex05_centres``                ``fewest_centres`` (design)                  05 (eqs. 20–21)
``ex06_performance``            ``performance_bound``, ``transformed_error``  06 (eqs. 26–30)
                                (warm-ups)
``ex06_funnel``                 ``funnel_rate`` (design)                     06 (eq. 26)
``ex07_controller``             ``desired_velocity`` (warm-up)               07 (eq. 31)
``ex07_diagnose``               ``first_violation`` (diagnose)               07 (eqs. 26–29)
``ex08_metrics``                ``error_metrics`` (warm-up)                  08 (§IV-B)
``ex08_push``                   ``steady_error`` (predict)                   08 (eqs. 26–31)
``ex08_tuning``                 ``funnel_gains`` (tune)                      08 (eqs. 26–31)
``ex09_friction``               ``fit_friction`` (identify)                  09 (section 3)
``ex10_armature``               ``predict_torque`` (identify)                10 (section 6)
==============================  ===========================================  ==================
"""
