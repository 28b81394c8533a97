"""Student exercises, one or more modules per notebook 01–09.

Each module holds functions with a **frozen signature** (do not change the name, the inputs or
the shape of the output: the checks and the grader call them by keyword) whose reference
solution sits between ``# BEGIN SOLUTION`` and ``# END SOLUTION``. The student release
(``python -m admit_course.grading release DEST``) replaces each such block by
``raise NotImplementedError(...)``.

Nothing else in :mod:`admit_course` imports this package, so the course keeps working in a
student release; the notebooks import an exercise and compare it with the package.

==============================  ===========================================  ==================
module                          exercises                                    notebook
==============================  ===========================================  ==================
``ex01_angles``                 ``vector_angle``, ``plane_angle``,           01 (eqs. 2, 3)
                                ``wrist_coefficients``
``ex02_momentum``               ``momentum_input``                           02 (eq. 12)
``ex03_observer``               ``riccati_gain``                             03 (eqs. 15–17)
``ex03_observer_fix``           ``observer_step`` (diagnose)                 03 (eqs. 13–14)
``ex03_riccati_symbolic``       ``closed_form_gain`` (derive, sympy)         03 (eqs. 15–17)
``ex04_admittance``             ``admittance_step``                          04 (eq. 19)
``ex04_admittance_design``      ``design_admittance`` (design)               04 (eq. 19)
``ex05_rbfnn``                  ``gaussian_basis``, ``weight_update``        05 (eqs. 21, 40)
``ex06_performance``            ``performance_bound``, ``transformed_error``  06 (eqs. 26–30)
``ex07_controller``             ``desired_velocity``                         07 (eq. 31)
``ex08_metrics``                ``error_metrics``                            08 (§IV-B)
``ex08_tuning``                 ``funnel_gains`` (tune)                      08 (eqs. 26–31)
``ex09_friction``               ``fit_friction`` (identify)                  09 (section 3)
==============================  ===========================================  ==================
"""
