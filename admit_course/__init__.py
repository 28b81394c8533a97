"""admit-course: force-sensorless admittance control of Baxter with RBF neural networks.

A course and validation suite around C. Yang, G. Peng, L. Cheng, J. Na, Z. Li, "Force
Sensorless Admittance Control for Teleoperation of Uncertain Robot Manipulator Using Neural
Networks", IEEE Trans. SMC: Systems [1]. Each module implements one concept of the paper and
names the equations it implements.
"""
__version__ = "0.1.0"


def _interrupted_while_starting() -> None:
    """Called in the ``except KeyboardInterrupt`` of an import the package starts with:
    ``python -m admit_course…`` starting gets one line and exit status 130; a library user's
    import gets their Ctrl-C back."""
    import sys

    if sys.argv[:1] != ["-m"]:
        raise   # the KeyboardInterrupt being handled
    import os

    print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    os._exit(130)


# numba's cache folder ($ADMIT_COURSE_CACHE/numba) set before any module of the package, or numba
# itself, is imported (this imports no numba): see admit_course.cache
try:
    from admit_course import cache as _cache  # noqa: E402,F401
except KeyboardInterrupt:
    _interrupted_while_starting()
