"""Joint-torque controllers for the runner (:func:`admit_course.loop.simulate.simulate`).

A controller is any object with ``__call__(t, q, qd, q_r, qd_r, qdd_r) -> tau`` (``(n,)``
arrays, rad, rad/s, rad/s², N m), optionally ``reset(q, qd)`` (called once at t = 0) and
``signals() -> dict[str, array]`` (extra signals the runner logs every step).

Modules (import from the submodule):

- :mod:`.adaptive`: the paper's adaptive neural controllers, ``AdaptiveNN`` and
  ``PrescribedPerformanceNN`` (eqs. 20–40);
- :mod:`.law`: one step of their control law written beside the paper (plain numpy), and
  ``_fast_law``, its compiled fast path (the controllers' default backend);
- :mod:`.rbfnn`: the RBF networks (eqs. 20–24): Gaussian basis, grids, least squares;
- :mod:`.performance`: the funnel ρ(t) and the error transformation (eqs. 25–30);
- :mod:`.lyapunov`: the Lyapunov function and its derivative along a run (eqs. 32, 39, 41–50);
- :mod:`.classic`: model-based PD + gravity compensation and computed torque, controllers that
  know the model (the demo's, and Experiment C's labelled comparison);
- :mod:`.pid`: an independent-joint PID, the model-free comparison;
- :mod:`.plots`: the figures of Experiment B and of notebooks 05–06.
"""
