"""The shared argument checker: names, shapes, finiteness, numbers and integers."""
import numpy as np
import pytest

from admit_course.checks import ArgumentError, array, finite_vectors, integer, number, vector


def test_large_finite_vectors_are_finite():
    """One sum of 1e308 + 1e308 overflows; the values are still finite and accepted."""
    big = np.array([1e308, 1e308])
    assert finite_vectors((big,), 2) and finite_vectors((big, -big, big), 2)
    assert vector(big, 2, "tau") is not None
    assert not finite_vectors((np.array([1e308, np.inf]),), 2)
    assert not finite_vectors((np.array([np.inf, -np.inf]),), 2)     # inf − inf: NaN, and not finite
    assert not finite_vectors((np.array([0.0, np.nan]),), 2)


def test_large_torques_pass_the_blocks_that_use_the_quick_check():
    from admit_course.admittance.models import MassDamperSpringAdmittance

    a = MassDamperSpringAdmittance(1.0, 4.0, 10.0, 1e-3, n=2)
    z = np.zeros(2)
    q_r, _, _ = a.step(z, z, z, np.array([1e308, 1e308]))
    assert np.all(np.isfinite(q_r))


@pytest.mark.parametrize("x, kw, match", [
    ("0.2", {}, r"sigma must be a finite number, got '0.2' \(str\)"),
    (None, {}, r"sigma must be a finite number, got None \(NoneType\)"),
    (True, {}, r"sigma must be a finite number, got True \(bool\)"),
    (np.nan, {}, r"sigma must be a finite number, got nan"),
    (0.0, {"minimum": 0.0, "exclusive": True}, r"sigma must be a finite number > 0, got 0.0"),
    (-1, {"minimum": 0.0}, r"sigma must be a finite number >= 0, got -1.0"),
])
def test_number_names_the_argument(x, kw, match):
    with pytest.raises(ArgumentError, match=match):
        number(x, "sigma", **kw)


def test_number_and_integer_accept_what_they_should():
    assert number(np.float32(0.5), "a") == 0.5 and number(3, "a", minimum=3) == 3.0
    assert integer(5.0, "n") == 5 and integer(np.int64(2), "n", minimum=1) == 2 and type(integer(5.0, "n")) is int


@pytest.mark.parametrize("x, match", [
    (1.5, r"nodes must be an integer >= 1, got 1.5"),
    ("3", r"nodes must be an integer >= 1, got '3' \(str\)"),
    (0, r"nodes must be an integer >= 1, got 0"),
    (float("inf"), r"nodes must be an integer >= 1, got inf"),
    (False, r"nodes must be an integer >= 1, got False \(bool\)"),
])
def test_integer_never_truncates(x, match):
    with pytest.raises(ArgumentError, match=match):
        integer(x, "nodes", minimum=1)


def test_a_large_array_message_counts_and_points_at_the_first_bad_value():
    a = np.zeros((50, 2))
    a[7, 1] = a[9, 0] = np.nan
    with pytest.raises(ArgumentError, match=r"^Y contains non-finite values \(2 of 100, the first at index \(7, 1\): nan\)$"):
        array(a, (50, 2), "Y")
