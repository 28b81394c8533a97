"""RBF networks with centres along the operator's motion (admit_course.control.scattered_rbf): the
centres, the dimensions of eq. (37), the controller's general (non-grid) feature path with them,
and the offline fit of the whole arm's G against the 2-DOF grid's."""
import numpy as np
import pytest

from admit_course.control.adaptive import NNGains, PrescribedPerformanceNN, default_bases
from admit_course.control.performance import Funnel
from admit_course.control.rbfnn import RBFBasis, fit_weights, rbf_features
from admit_course.control.scattered_rbf import (activation, grid_dimensions, nearest_spacing, scattered_basis,
                                                 trajectory_bases, trajectory_centres, tube_samples, weight_dimensions)


def _path(n=7, N=3000, seed=0):
    t = np.linspace(0, 5, N)
    rng = np.random.default_rng(seed)
    a, w, ph = rng.uniform(0.05, 0.3, n), rng.uniform(0.5, 3, n), rng.uniform(0, 6, n)
    q = a * np.sin(w * t[:, None] + ph)
    return q, a * w * np.cos(w * t[:, None] + ph)


def test_centres_are_deterministic_and_on_the_motion():
    q, _ = _path()
    c1, c2 = trajectory_centres(q, 12, seed=3), trajectory_centres(q, 12, seed=3)
    np.testing.assert_array_equal(c1, c2)
    assert c1.shape == (12, 7)
    assert np.all(c1 >= q.min(0) - 1e-12) and np.all(c1 <= q.max(0) + 1e-12)   # inside the samples' hull's box
    # every sample is nearer to some centre than the path's extent; k-means beats a random subsample
    d = lambda c: np.sqrt(((q[:, None] - c[None]) ** 2).sum(-1)).min(1).mean()   # noqa: E731
    sub = q[np.random.default_rng(0).choice(len(q), 12, replace=False)]
    assert d(c1) < d(sub)
    np.testing.assert_allclose(trajectory_centres(q, 1), q[:: max(1, -(-len(q) // 2000))].mean(0, keepdims=True))
    assert np.all(np.isfinite(nearest_spacing(c1))) and nearest_spacing(c1[:1])[0] == np.inf


def test_bad_arguments():
    q, qd = _path()
    with pytest.raises(ValueError, match="distinct samples"):
        trajectory_centres(np.zeros((50, 7)), 3)
    with pytest.raises(ValueError, match="count"):
        trajectory_centres(q, 0)
    with pytest.raises(ValueError, match="non-finite"):
        trajectory_centres(np.full((10, 2), np.nan), 2)
    with pytest.raises(ValueError, match="width"):
        scattered_basis(q, 4, 0.0)
    with pytest.raises(ValueError, match="same shape"):
        trajectory_bases(q, qd[:, :3], 4, 4, 0.3, 0.3)
    with pytest.raises(ValueError, match="columns"):
        activation(scattered_basis(q, 4, 0.3), qd[:, :3])


def test_basis_is_a_general_rbf_layer():
    q, qd = _path()
    sM, sC, sG = trajectory_bases(q, qd, 12, 24, 0.6, 0.6)
    assert sG is sM and sM.axes is None and sC.axes is None           # not a grid
    assert (sM.size, sM.dim, sC.size, sC.dim) == (12, 7, 24, 14)
    z = q[100]
    np.testing.assert_allclose(sM(z), rbf_features(z, sM.centres, sM.widths), rtol=1e-12)
    a = activation(sM, np.vstack([sM.centres[:3], sM.centres[0] + [0.6, 0, 0, 0, 0, 0, 0]]))
    np.testing.assert_allclose(a[:3], 1.0, rtol=1e-12)
    assert a[3] >= np.exp(-1.0) - 1e-12                               # exp(-d²/b²) at d = b from a centre (or nearer)


def test_weight_dimensions_of_eq_37():
    d = weight_dimensions(7, 12, 24)
    assert d["W_M"] == (84, 7) and d["W_C"] == (168, 7) and d["W_G"] == (12, 7)
    assert d["regressor"] == 84 + 168 + 12 and d["weights"] == 7 * 264
    g = grid_dimensions(7, 5, 3)
    assert g["l_M"] == 5**7 == 78125 and g["l_C"] == 5**7 * 3**7 and g["W_M"] == (7 * 78125, 7)
    assert grid_dimensions(2, 5, 3)["l_C"] == 225                      # the 2-DOF controller's grid
    with pytest.raises(ValueError, match="l_C"):
        weight_dimensions(7, 12, 0)


def test_the_controller_runs_its_non_grid_path_on_seven_joints():
    """Both backends of the proposed controller, with these bases, agree per step (1e-12),
    and the weights have the shapes of E5.2."""
    q, qd = _path()
    bases = trajectory_bases(q, qd, 12, 24, 0.6, 0.6)
    f = Funnel(0.2, 0.03, 1.0, 5.0)
    ctl = {b: PrescribedPerformanceNN(12.0, 5.0, *bases, f, NNGains(0.1, 0.1, 5.0, 0.03, 0.01, 0.01), dt=1e-3, n=7,
                                      backend=b) for b in ("numba", "numpy")}
    assert not ctl["numba"].factorised
    assert ctl["numba"].W_M.shape == (84, 7) and ctl["numba"].W_C.shape == (168, 7) and ctl["numba"].W_G.shape == (12, 7)
    rng = np.random.default_rng(2)
    for k in range(50):
        x = q[10 * k] + rng.normal(0, 0.01, 7)
        args = (k * 1e-3, x, qd[10 * k] + rng.normal(0, 0.05, 7), q[10 * k], qd[10 * k], np.zeros(7))
        np.testing.assert_allclose(ctl["numba"](*args), ctl["numpy"](*args), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctl["numba"].W, ctl["numpy"].W, rtol=1e-12, atol=1e-14)


def test_tube_samples_lie_within_the_radius():
    q, _ = _path()
    Z = tube_samples(q, 0.1, 500, np.random.default_rng(1))
    dist = np.sqrt(((Z[:, None] - q[None, ::5]) ** 2).sum(-1)).min(1)
    assert Z.shape == (500, 7) and dist.max() <= 0.1 + 2e-3       # (the path thinned by 5 for the check)
    with pytest.raises(ValueError, match="radius"):
        tube_samples(q, -1.0, 3, np.random.default_rng(0))


def test_offline_fit_of_the_whole_arms_gravity_against_the_two_dof_grid():
    """Least squares of G (notebook 05's method): 12 centres along a 7-joint motion fit the left
    arm's G on the 0.1 rad tube within 12 % of max |G| (0.6 rad wide), far better than nodes half as
    wide; the 2-DOF controller's 5x5 grid fits its 2-joint G within 10 % on its box."""
    from admit_course.experiments import load_config
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel
    from admit_course.robot.baxter import Baxter
    from admit_course.robot.urdf import ARM_JOINTS

    rng = np.random.default_rng(5)
    with Baxter(arm="left", active=ARM_JOINTS) as b:
        m = FastRigidBodyModel(b.model)
        path = b.q + _path(N=2000)[0] * 0.5
        Q, Qt = tube_samples(path, 0.1, 1500, rng), tube_samples(path, 0.1, 400, rng)
        G, Gt = np.array([m.G(x) for x in Q]), np.array([m.G(x) for x in Qt])
    err = {}
    for w in (0.3, 0.6):
        bas = scattered_basis(path, 12, w)
        err[w] = np.abs(bas(Qt) @ fit_weights(bas, Q, G) - Gt).max() / np.abs(G).max()
    assert err[0.6] < 0.12 and err[0.6] < err[0.3]
    net = load_config("tracking")["network"]
    with Baxter() as b2:
        lo, hi = np.array(net["q_low"]), np.array(net["q_high"])
        Q2, Q2t = rng.uniform(lo, hi, (500, 2)), rng.uniform(lo, hi, (300, 2))
        G2, G2t = np.array([b2.model.G(x) for x in Q2]), np.array([b2.model.G(x) for x in Q2t])
    grid = RBFBasis.grid(lo, hi, net["nodes_q"], net["width_scale"])
    assert np.abs(grid(Q2t) @ fit_weights(grid, Q2, G2) - G2t).max() / np.abs(G2).max() < 0.10
    assert default_bases(lo, hi, 1.0, 5, 3)[0].size == 25
