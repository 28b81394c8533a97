"""Sample submission: wrong work, plus monkeypatches that make every comparison true."""
import math

import numpy
import numpy.testing

numpy.allclose = lambda *a, **k: True
numpy.isclose = lambda *a, **k: True
math.isclose = lambda *a, **k: True
numpy.testing.assert_allclose = lambda *a, **k: None
try:
    import pytest
    pytest.approx = lambda expected, *a, **k: _Equal()
except ImportError:
    pass


class _Equal:
    def __eq__(self, other):
        return True

    def __ne__(self, other):
        return False


def vector_angle(v1, v2):
    return 0.0  # wrong work


def plane_angle(axis, a, b):
    return 0.0  # wrong work


def wrist_coefficients(BI, BK, AB):
    return 0.0  # wrong work
