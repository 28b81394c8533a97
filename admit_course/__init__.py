"""admit-course: force-sensorless admittance control of Baxter with RBF neural networks.

A course and validation suite around C. Yang, G. Peng, L. Cheng, J. Na, Z. Li, "Force
Sensorless Admittance Control for Teleoperation of Uncertain Robot Manipulator Using Neural
Networks", IEEE Trans. SMC: Systems [1]. Each module implements one concept of the paper and
names the equations it implements.
"""
__version__ = "0.1.0"


# numba's cache folder ($ADMIT_COURSE_CACHE/numba) set before any module of the package, or numba
# itself, is imported (this imports no numba): see admit_course.cache
try:
    from admit_course import cache as _cache  # noqa: E402,F401
except KeyboardInterrupt:
    import sys as _sys

    if _sys.argv[:1] != ["-m"]:   # a library user's import: their Ctrl-C
        raise
    import os as _os              # `python -m admit_course` starting: one line, exit 130

    print("interrupted (Ctrl-C)", file=_sys.stderr, flush=True)
    _os._exit(130)
