import numpy as np
import pytest

from admit_course.control.rbfnn import (FusedFeatures, RBFBasis, RBFNetwork, fit_weights, grid_centres, grid_features, grid_plan,
                                 rbf_features)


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
    (lambda: RBFBasis(np.zeros((2, 2)), 1e-200), r"widths must be large enough that 1/b\^2 is a finite float64, got min 1e-200"),
    (lambda: rbf_features([0.0, 0.0], np.zeros((1, 2)), 0.0), r"widths must be finite and > 0, got 0.0"),
    (lambda: rbf_features([0.0], np.zeros(3), 1.0), r"centres must be an \(l, m\) array, got shape \(3,\)"),
    (lambda: RBFBasis(np.full((3, 2), np.nan), 1.0), "must be finite"),
    (lambda: RBFBasis(np.zeros((3, 2)), 1.0)(np.zeros(3)), "Incompatible dimensions of z"),
    (lambda: grid_centres([0], [1], 0), "counts must be an integer >= 1, got 0"),
    (lambda: grid_centres([0], [1], 1.5), "counts must be an integer >= 1, got 1.5"),
    (lambda: grid_centres([1], [0], 3), "highs must be >= lows"),
    (lambda: grid_centres([0, 0], [1, 0], 3), r"axis 1 has 3 nodes on the empty interval \[0.0, 0.0\] \(identical nodes\)"),
    (lambda: RBFNetwork(RBFBasis(np.zeros((3, 2)), 1.0), np.zeros((4, 1))), "Incompatible dimensions of W"),
    (lambda: fit_weights(RBFBasis(np.zeros((3, 1)), 1.0), np.zeros((5, 1)), np.zeros(4)), "same number of samples"),
    (lambda: RBFBasis.grid([0], [1], 3, width_scale=0), "width_scale must be a finite number > 0, got 0.0"),
    (lambda: RBFBasis.grid([1e16], [1e16 + 4], 5), r"axis 0's 5 nodes on \[1e\+16, 1.0000000000000004e\+16\] repeat in "
                                                    r"float64 \(identical nodes\)"),
    # NaN in, NaN out is refused: the input is named
    (lambda: RBFBasis.grid([0], [1], 3)([np.nan]), r"z contains non-finite values: \[nan\]"),
    (lambda: RBFBasis.grid([0], [1], 3)([[0.5], [np.nan]]), r"z contains non-finite values \(first at row 1\)"),
    (lambda: fit_weights(RBFBasis.grid([0], [1], 3), np.linspace(0, 1, 20)[:, None], np.r_[np.zeros(19), np.nan]),
     r"Y contains non-finite values \(1 of 20, the first at index \(19, 0\): nan\)"),
    (lambda: fit_weights(RBFBasis.grid([0], [1], 3), np.r_[np.zeros((19, 1)), [[np.inf]]], np.zeros(20)),
     r"Z contains non-finite values \(1 of 20, the first at index \(19, 0\): inf\)"),
    (lambda: fit_weights(RBFBasis.grid([0], [1], 3), np.zeros((5, 1)), np.zeros(5), ridge=np.nan),
     "ridge must be a finite number >= 0, got nan"),
    (lambda: fit_weights(RBFBasis.grid([0], [1], 3), np.zeros((5, 1)), np.zeros(5), ridge="1e-8"),
     r"ridge must be a finite number >= 0, got '1e-8' \(str\)"),
    # without a ridge, samples at one point cannot decide three weights
    (lambda: fit_weights(RBFBasis.grid([0], [1], 3), np.zeros((5, 1)), np.ones(5), ridge=0),
     r"the least-squares weights are not unique: the features of the 5 samples have rank 1 < 3 nodes"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_fast_path_matches_the_direct_formula_near_and_far():
    # the per-step path expands ‖z − u‖²; check it against eq. (21) as written, close to a centre
    # (cancellation) and far from all of them (underflow), on the experiment's 4-D grid
    b = RBFBasis.grid([0.0, -0.45, -1.0, -1.0], [1.3, 0.35, 1.0, 1.0], [5, 5, 3, 3])
    rng = np.random.default_rng(2)
    for z in [b.centres[17] + 1e-9, np.array([0.6, -0.1, 0.2, -0.3]), *rng.uniform(-3, 3, (20, 4))]:
        direct = rbf_features(z, b.centres, b.widths)
        np.testing.assert_allclose(b(z), direct, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(b.features(z), direct, rtol=1e-12, atol=1e-300)
    assert b(b.centres[17])[17] == pytest.approx(1.0, abs=1e-15)


def test_fused_features_equal_each_layer_on_its_columns():
    from admit_course.control.rbfnn import FusedFeatures
    bq = RBFBasis.grid([0.0, -0.45], [1.3, 0.35], 5)
    bc = RBFBasis.grid([0.0, -0.45, -1.0, -1.0], [1.3, 0.35, 1.0, 1.0], [5, 5, 3, 3])
    bw = RBFBasis(np.array([[0.3], [0.5]]), [0.2, 0.4])            # 1-D layer on column 3, own widths
    f = FusedFeatures([(bq, [0, 1]), (bc, [0, 1, 2, 3]), (bw, [3])], 4)
    for z in np.random.default_rng(3).uniform(-2, 2, (10, 4)):
        S = f(z)
        np.testing.assert_allclose(S[f.blocks[0]], rbf_features(z[:2], bq.centres, bq.widths), rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(S[f.blocks[1]], rbf_features(z, bc.centres, bc.widths), rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(S[f.blocks[2]], rbf_features(z[3:], bw.centres, bw.widths), rtol=1e-12, atol=1e-300)
    with pytest.raises(ValueError, match="needs 2 columns of z"):
        FusedFeatures([(bq, [0])], 4)
    with pytest.raises(ValueError, match=r"in \[0, 4\)"):
        FusedFeatures([(bq, [0, 4])], 4)


def test_grid_features_factorised_equal_eq21_on_every_layer():
    # Σ l_k one-axis exponentials and their C-order products against eq. (21) node by node
    rng = np.random.default_rng(3)
    b1 = RBFBasis.grid([0.0, -0.45], [1.3, 0.35], [5, 4])
    b2 = RBFBasis.grid([0.0, -0.45, -1.0, -1.0], [1.3, 0.35, 1.0, 1.0], [3, 1, 3, 2], width_scale=1.7)
    layers = [(b1, [0, 1]), (b2, [0, 1, 2, 3]), (b1, [2, 3])]
    plan_i, plan_f = grid_plan(layers, 4)
    S = np.empty(b1.size * 2 + b2.size)
    for _ in range(20):
        z = rng.uniform(-1.5, 1.5, 4)
        assert grid_features(z, plan_i, plan_f, S) == S.size
        expect = np.concatenate([rbf_features(z[:2], b1.centres, b1.widths), rbf_features(z, b2.centres, b2.widths),
                                 rbf_features(z[2:], b1.centres, b1.widths)])
        np.testing.assert_allclose(S, expect, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(S, FusedFeatures(layers, 4)(z), rtol=1e-12, atol=1e-300)


def test_grid_plan_needs_grids_and_axes_must_match_the_centres():
    b = RBFBasis.grid([0.0, 0.0], [1.0, 1.0], 3)
    assert grid_plan([(b, [0, 1]), (RBFBasis(b.centres, b.widths), [0, 1])], 2) is None   # no axes: general path
    with pytest.raises(ValueError, match="needs 2 columns"):
        grid_plan([(b, [0])], 2)
    with pytest.raises(ValueError, match="axes must be the grid of the centres"):
        RBFBasis(b.centres, b.widths, axes=(np.linspace(0, 1, 3), np.linspace(0, 2, 3)))
    with pytest.raises(ValueError, match="one common width"):
        RBFBasis(b.centres, np.linspace(0.4, 0.6, b.size), axes=b.axes)


def test_ridge_zero_on_samples_that_cover_the_nodes_is_the_plain_least_squares_fit():
    b = RBFBasis.grid([0], [1], 5)
    Z = np.linspace(0, 1, 40)[:, None]
    Y = np.sin(3 * Z[:, 0])
    W = fit_weights(b, Z, Y, ridge=0)
    np.testing.assert_allclose(W, np.linalg.lstsq(b(Z), Y, rcond=None)[0], rtol=1e-8, atol=1e-10)
