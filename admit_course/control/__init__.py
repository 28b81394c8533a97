"""Joint-torque controllers for the runner (:func:`admit_course.loop.simulate.simulate`).

A controller is any object with ``__call__(t, q, qd, q_r, qd_r, qdd_r) -> tau`` (``(n,)``
arrays, rad, rad/s, rad/s², N m), optionally ``reset(q, qd)`` (called once at t = 0) and
``signals() -> dict[str, array]`` (extra signals the runner logs every step).

Modules: :mod:`.classic` (model-based PD + gravity compensation and computed torque, the
foundation's reference controllers); the paper's adaptive neural controllers and the
model-free comparison live in their own modules. Import from the submodule.
"""
