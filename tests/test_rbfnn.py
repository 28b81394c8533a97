import numpy as np
import pytest

from admit_course.rbfnn import RBFBasis, RBFNetwork, fit_weights, grid_centres, rbf_features


def test_features_eq21_against_loop():
    rng = np.random.default_rng(0)
    c = rng.normal(size=(7, 3))
    w = rng.uniform(0.5, 2, 7)
    z = rng.normal(size=3)
    expect = [np.exp(-np.sum((z - c[i]) ** 2) / w[i] ** 2) for i in range(7)]
    np.testing.assert_allclose(rbf_features(z, c, w), expect)
    b = RBFBasis(c, w)
    np.testing.assert_allclose(b(z), expect)
    np.testing.assert_allclose(b(np.stack([z, z])), [expect, expect])


def test_grid_size_grows_as_power():
    assert grid_centres([0, 0], [1, 1], 5).shape == (25, 2)
    assert grid_centres([0] * 4, [1] * 4, [5, 5, 3, 3]).shape == (225, 4)
    np.testing.assert_allclose(grid_centres([0], [2], 1), [[1.0]])
    b = RBFBasis.grid([0, 0], [1, 1], 5, width_scale=2.0)
    assert b.size == 25 and b.dim == 2 and np.allclose(b.widths, 0.5)


def test_least_squares_fit_of_smooth_function():
    b = RBFBasis.grid([-1, -1], [1, 1], 9, width_scale=3.0)
    rng = np.random.default_rng(1)
    Z = rng.uniform(-1, 1, (600, 2))
    f = lambda Z: np.c_[np.sin(Z[:, 0]) * np.cos(Z[:, 1]), Z[:, 0] ** 2]  # noqa: E731
    W = fit_weights(b, Z, f(Z))
    net = RBFNetwork(b, W)
    Zt = rng.uniform(-0.9, 0.9, (200, 2))
    assert np.max(np.abs(net(Zt) - f(Zt))) < 1e-2


@pytest.mark.parametrize("call, match", [
    (lambda: RBFBasis(np.zeros((3, 2)), 0.0), "widths must be > 0"),
    (lambda: RBFBasis(np.full((3, 2), np.nan), 1.0), "must be finite"),
    (lambda: RBFBasis(np.zeros((3, 2)), 1.0)(np.zeros(3)), "Incompatible dimensions of z"),
    (lambda: grid_centres([0], [1], 0), "counts must be >= 1"),
    (lambda: grid_centres([1], [0], 3), "highs must be >= lows"),
    (lambda: RBFNetwork(RBFBasis(np.zeros((3, 2)), 1.0), np.zeros((4, 1))), "Incompatible dimensions of W"),
    (lambda: fit_weights(RBFBasis(np.zeros((3, 1)), 1.0), np.zeros((5, 1)), np.zeros(4)), "same number of samples"),
    (lambda: RBFBasis.grid([0], [1], 3, width_scale=0), "width_scale must be > 0"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
