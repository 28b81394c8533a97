import numpy as np
import pytest

from admit_course.teleop.reference import SampledReference, SinusoidReference


def test_sinusoid_derivatives_by_finite_differences():
    r = SinusoidReference(offset=[0.8, 0.1], amplitude=[0.3, 0.2], period=[4.0, 5.0], phase=[0.0, 1.0])
    t, h = 1.3, 1e-5
    q, qd, qdd = r(t)
    assert np.allclose((r(t + h)[0] - r(t - h)[0]) / (2 * h), qd, atol=1e-8)
    assert np.allclose((r(t + h)[1] - r(t - h)[1]) / (2 * h), qdd, atol=1e-7)


@pytest.mark.parametrize("ref", [
    SinusoidReference(offset=[0.8, 0.1], amplitude=[0.3, 0.2], period=[4.0, 5.0]),
    SampledReference(t=np.linspace(0.5, 2.0, 7), q=np.random.default_rng(0).normal(size=(7, 2)),
                     qd=np.ones((7, 2)), qdd=np.ones((7, 2))),
])
def test_sample_equals_pointwise_calls(ref):
    t = np.arange(0, 2.5, 0.013)
    batch = ref.sample(t)
    for k in range(t.size):
        for a, b in zip(ref(t[k]), batch):
            assert np.allclose(a, b[k], atol=1e-12)


def test_sampled_reference_keeps_its_own_velocity_at_the_ends():
    r = SampledReference(t=[0.0, 1.0], q=[[0.0], [1.0]], qd=[[2.0], [3.0]], qdd=[[4.0], [5.0]])
    assert r(0.0)[1] == [2.0] and r(1.0)[1] == [3.0] and r(1.0)[2] == [5.0]
    assert r(-0.1)[1] == [0.0] and r(1.1)[1] == [0.0] and r(1.1)[0] == [1.0]


def test_bad_references():
    with pytest.raises(ValueError, match="finite, strictly increasing"):
        SampledReference(t=[0.0, np.nan], q=np.zeros((2, 1)), qd=np.zeros((2, 1)), qdd=np.zeros((2, 1)))
    with pytest.raises(ValueError, match="period must be > 0"):
        SinusoidReference(offset=[0.0], amplitude=[1.0], period=[0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        SampledReference(t=[0.0, 0.0], q=np.zeros((2, 1)), qd=np.zeros((2, 1)), qdd=np.zeros((2, 1)))
    with pytest.raises(ValueError, match="non-finite"):
        SampledReference(t=[0.0, 1.0], q=[[0.0], [np.nan]], qd=np.zeros((2, 1)), qdd=np.zeros((2, 1)))


def test_a_time_that_is_not_a_finite_number_is_refused():
    sin = SinusoidReference([0.1, 0.2], [0.3, 0.1], [2.0, 3.0])
    t = np.linspace(0.0, 1.0, 11)
    grid = SampledReference(t, *(np.column_stack([t, -t]) for _ in range(3)))
    for ref in (sin, grid):
        name = type(ref).__name__
        for bad in (np.nan, np.inf, "0.5", None):
            with pytest.raises(ValueError, match=rf"{name}: t \(s\) must be a finite number"):
                ref(bad)
        with pytest.raises(ValueError, match=rf"{name}.sample: t contains non-finite values: \[ 0. nan\]"):
            ref.sample(np.array([0.0, np.nan]))
        with pytest.raises(ValueError, match=rf"{name}.sample: t must be a 1-D array of times"):
            ref.sample(0.5)
        ref(np.float64(0.5))    # numpy scalars are times too
