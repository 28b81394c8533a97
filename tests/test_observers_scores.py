"""Tests of admit_course.estimation.scores: each metric on signals whose value is known in closed form."""
import numpy as np
import pytest

from admit_course.estimation import scores

DT = 1e-3
T = np.arange(0, 1.0, DT)


def _step(t0=0.2, size=(2.0, -1.0)):
    return np.where(T[:, None] >= t0, np.asarray(size), 0.0)


def test_rms_error_is_the_root_mean_square_of_the_difference():
    tau = _step()
    est = tau + np.array([0.3, -0.4])                    # a constant offset: RMS = |offset|
    np.testing.assert_allclose(scores.rms_error(T, est, tau), [0.3, 0.4], rtol=1e-12)
    np.testing.assert_allclose(scores.rms_error(T, est, tau, 0.0, 0.5), [0.3, 0.4], rtol=1e-12)
    with pytest.raises(ValueError, match="holds no sample"):
        scores.rms_error(T, est, tau, 2.0, 3.0)


def test_rise_time_of_a_first_order_response_is_ln10_over_k():
    k, t0 = 50.0, 0.2
    tau = _step(t0)
    est = tau * (1.0 - np.exp(-k * np.clip(T - t0, 0.0, None)))[:, None]
    rise = scores.rise_time(T, est, tau, t0, min_torque=0.1)
    np.testing.assert_allclose(rise, np.log(10.0) / k, atol=DT)          # 46.05 ms, to one sample
    assert scores.rise_time(T, 0.5 * est, tau, t0, 0.1) == [None, None]   # never reaches 90 %
    assert scores.rise_time(T, est, tau * np.array([1.0, 0.01]), t0, 0.1)[1] is None   # too small a step


def test_steady_error_is_the_mean_error_relative_to_the_mean_torque():
    tau = _step()
    est = tau * np.array([1.03, 0.99])
    np.testing.assert_allclose(scores.steady_error(T, est, tau, (0.7, 1.0), 0.1), [3.0, 1.0], rtol=1e-9)
    chatter = tau + 0.05 * np.where(np.arange(T.size) % 2, 1.0, -1.0)[:, None]   # zero mean: no steady error
    np.testing.assert_allclose(scores.steady_error(T, chatter, tau, (0.7, 1.0), 0.1), [0.0, 0.0], atol=1e-9)
    assert scores.steady_error(T, est, np.zeros_like(tau), (0.7, 1.0), 0.1) == [None, None]


def test_detection_threshold_gives_its_false_alarm_rate_on_the_run_it_was_set_on():
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.1, (T.size, 2))
    h = scores.detection_threshold(T, noise, 0.01, t0=0.1)
    stat = np.max(np.abs(noise[T >= 0.1]), axis=1)
    assert h == pytest.approx(np.quantile(stat, 0.99))
    assert scores.alarm_rate(T, noise, h, 0.1) == pytest.approx(0.01, abs=1.5 / stat.size)
    assert scores.alarm_rate(T, noise + 10.0, h, 0.1) == 1.0
    with pytest.raises(ValueError, match="false_alarm must be a fraction"):
        scores.detection_threshold(T, noise, 1.0, 0.1)


def test_smallest_detected_is_the_smallest_from_which_every_larger_push_is_detected():
    assert scores.smallest_detected([4.0, 1.0, 2.0, 8.0], [1.0, 0.2, 0.6, 1.0]) == 2.0
    assert scores.smallest_detected([1.0, 2.0, 4.0], [0.6, 0.4, 0.9]) == 4.0   # a miss above 1 N: not from 1 N
    assert scores.smallest_detected([1.0, 2.0], [0.1, 0.3]) is None
