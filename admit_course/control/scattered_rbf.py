"""RBF networks for the whole arm: centres placed along the operator's recorded motion.

The controller's networks (eqs. 20–24, 36–40) are Gaussian layers ``s(Z) ∈ ℝ^l``; on a regular
grid (:func:`admit_course.control.rbfnn.grid_centres`) ``l = k^dim`` nodes, which at seven
joints is out of reach: 5 nodes per axis is ``5⁷ = 78 125`` nodes for ``s_M(q)`` (and ``s_G``)
and ``5⁷·3⁷ ≈ 1.7·10⁸`` for ``s_C(q, q̇)`` on its 14-D input, i.e. ``Ŵ_M ∈ ℝ^{546 875×7}``.

**The approximator.** The same Gaussian layers, with the centres where the arm goes: a k-means
(:func:`scipy.cluster.vq.kmeans2`, seeded) of the operator's recorded targets ``q_d(t)`` (for
``s_M``, ``s_G``) and of ``(q_d, q̇_d)(t)`` (for ``s_C``), and one width per layer, a stated angle
(rad; for ``s_C`` on the joint-space-and-velocity input, rad ⊕ rad/s as the grid's ``s_C`` has it).
Nothing else changes (:func:`trajectory_bases` returns :class:`~admit_course.control.rbfnn.RBFBasis`
objects without ``axes``, which the controller evaluates through its general, non-grid feature
path :class:`~admit_course.control.rbfnn.FusedFeatures`):

* the structure of eq. (37) with the dimensions of errata E5.2, for ``n`` joints:
  ``s_M(q) ∈ ℝ^{l_M}``, ``S_M = I_n ⊗ s_M ∈ ℝ^{n l_M × n}``, ``Ŵ_M ∈ ℝ^{n l_M × n}``,
  ``M̂ = Ŵ_Mᵀ S_M`` (n × n), ``M̂ v̇^d = Ŵ_Mᵀ (v̇^d ⊗ s_M)``; ``s_C(q, q̇) ∈ ℝ^{l_C}`` on the 2n-D
  input, ``Ŵ_C ∈ ℝ^{n l_C × n}``; ``s_G = s_M``, ``Ŵ_G ∈ ℝ^{l_G × n}`` (:func:`weight_dimensions`);
* the laws of eq. (40) and the Lyapunov argument (eqs. 41–44): the proof uses only (i) that on a
  compact set ``Ω_Z`` the ideal weights ``W*`` of eq. (23) exist with ``|ε(Z)| ≤ ε̄`` and (ii)
  that the features are bounded, ``‖s(Z)‖² ≤ l`` (each Gaussian ≤ 1). Where the centres lie enters
  neither: it decides only how large ``ε̄`` is on which ``Ω_Z``. Gaussian networks with scattered
  centres are universal approximators on a compact set (Park & Sandberg 1991) as grid ones are,
  given centres dense enough at the width used; here ``Ω_Z`` is the tube the arm stays in
  — the recorded motion widened by the funnel (``|e| < ρ``) and the admittance's bend — instead
  of a box. Outside the tube ``s(Z) → 0``, the networks' output falls to 0 and ``ε`` grows to
  the whole of ``M v̇^d + C v^d + G``: still bounded on any compact set, so the ultimate bound of
  eq. (44) still holds with that larger ``ε̄`` (the σ-modification keeps ``Ŵ`` bounded whatever
  ``ε`` is). :func:`activation` reports how deep inside the tube a run stayed.

The price is the one of any data-placed basis: the networks are accurate only near the operator's
motion, which is all the controller needs (notebook 05: "it needs ``M̂ v̇^d + Ĉ v^d + Ĝ`` to be
right where the arm is"); notebook 10 compares the offline least-squares error with the 2-DOF grid's.
"""
from __future__ import annotations

import numpy as np

from admit_course.control.rbfnn import RBFBasis

__all__ = ["trajectory_centres", "scattered_basis", "trajectory_bases", "weight_dimensions", "grid_dimensions",
           "activation", "nearest_spacing", "tube_samples"]


def _samples(Z, name: str = "Z") -> np.ndarray:
    Z = np.asarray(Z, float)
    if Z.ndim != 2 or Z.shape[0] < 1 or Z.shape[1] < 1:
        raise ValueError(f"{name} must be a (N, m) array of samples, got shape {Z.shape}")
    if not np.all(np.isfinite(Z)):
        raise ValueError(f"{name} contains non-finite values")
    return Z


def trajectory_centres(Z, count: int, seed: int = 0, max_samples: int = 2000) -> np.ndarray:
    """``count`` centres ``(count, m)`` placed along the samples ``Z`` (N, m) by k-means.

    ``Z`` is thinned to at most ``max_samples`` evenly spaced rows (a 1 kHz recording repeats
    itself), then :func:`scipy.cluster.vq.kmeans2` (``minit="++"``, seeded by ``seed``: the same
    centres every run). A cluster left empty keeps its k-means++ seed, a sample. Each centre is
    the mean of the samples nearest to it, so it lies inside their convex hull, i.e. on or near
    the recorded motion.

    Raises ``ValueError`` for ``count < 1`` or fewer distinct samples than ``count``.
    """
    from scipy.cluster.vq import kmeans2

    Z = _samples(Z)
    if not (isinstance(count, (int, np.integer)) and count >= 1):
        raise ValueError(f"count must be an integer >= 1, got {count!r}")
    if max_samples < 1:
        raise ValueError(f"max_samples must be >= 1, got {max_samples}")
    step = max(1, -(-Z.shape[0] // int(max_samples)))
    X = Z[::step]
    distinct = np.unique(X, axis=0).shape[0]
    if distinct < count:
        raise ValueError(f"{count} centres need at least {count} distinct samples, got {distinct}")
    if count == 1:
        return X.mean(axis=0, keepdims=True)
    centres, _ = kmeans2(X, int(count), minit="++", seed=np.random.default_rng(seed), iter=50)
    return np.ascontiguousarray(centres, dtype=float)


def nearest_spacing(centres) -> np.ndarray:
    """Distance from each centre to its nearest other centre, ``(l,)`` (``inf`` for one centre)."""
    c = _samples(centres, "centres")
    if c.shape[0] == 1:
        return np.array([np.inf])
    d = np.sqrt(((c[:, None, :] - c[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def scattered_basis(Z, count: int, width: float, seed: int = 0) -> RBFBasis:
    """A Gaussian layer of ``count`` nodes centred by :func:`trajectory_centres` on ``Z``, all of
    width ``width`` (> 0, the unit of ``Z``)."""
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"width must be finite and > 0, got {width}")
    return RBFBasis(trajectory_centres(Z, count, seed), float(width))


def trajectory_bases(q, qd, nodes_q: int, nodes_C: int, width_q: float, width_C: float, seed: int = 0):
    """Bases ``(s_M, s_C, s_G)`` of the controller on the operator's recorded motion.

    ``q``, ``qd`` : (N, n) the targets ``q_d(t)``, ``q̇_d(t)`` (rad, rad/s). ``s_M`` (and
    ``s_G``, the same object, evaluated once per step as with the grid bases) has ``nodes_q``
    centres on ``q``; ``s_C`` has ``nodes_C`` centres on ``(q, q̇)``, the 2n-D input of C.
    """
    q, qd = _samples(q, "q"), _samples(qd, "qd")
    if q.shape != qd.shape:
        raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}")
    sq = scattered_basis(q, nodes_q, width_q, seed)
    sc = scattered_basis(np.hstack([q, qd]), nodes_C, width_C, seed + 1)
    return sq, sc, sq


def weight_dimensions(n: int, l_M: int, l_C: int, l_G: int | None = None) -> dict:
    """Shapes of eq. (37) with errata E5.2 for ``n`` joints and layers of ``l_M``, ``l_C``, ``l_G``
    nodes (``l_G = l_M`` by default, ``s_G = s_M``): ``{"W_M": (n l_M, n), "W_C": (n l_C, n),
    "W_G": (l_G, n), "S_M": (n l_M, n), "S_C": (n l_C, n), "weights": total count,
    "regressor": n l_M + n l_C + l_G}`` (the stacked ``[v̇^d ⊗ s_M; v^d ⊗ s_C; s_G]``)."""
    l_G = l_M if l_G is None else l_G
    for name, v in (("n", n), ("l_M", l_M), ("l_C", l_C), ("l_G", l_G)):
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    n, l_M, l_C, l_G = int(n), int(l_M), int(l_C), int(l_G)
    return {"n": n, "l_M": l_M, "l_C": l_C, "l_G": l_G,
            "W_M": (n * l_M, n), "W_C": (n * l_C, n), "W_G": (l_G, n),
            "S_M": (n * l_M, n), "S_C": (n * l_C, n),
            "regressor": n * l_M + n * l_C + l_G,
            "weights": n * (n * l_M + n * l_C + l_G)}


def grid_dimensions(n: int, nodes_q: int, nodes_qd: int) -> dict:
    """:func:`weight_dimensions` of the grid bases (:func:`admit_course.control.adaptive.default_bases`):
    ``l_M = l_G = nodes_q^n``, ``l_C = nodes_q^n nodes_qd^n``."""
    l_M = int(nodes_q) ** int(n)
    return weight_dimensions(n, l_M, l_M * int(nodes_qd) ** int(n), l_M)


def activation(basis: RBFBasis, Z) -> np.ndarray:
    """The largest node value ``max_i s_i(z)`` for each row of ``Z`` (N,): 1 on a centre,
    ``exp(−d²/b²)`` at distance ``d`` from the nearest one; how deep inside the networks' tube
    a sample lies (0: outside, the networks output ≈ 0 there)."""
    Z = _samples(Z)
    if Z.shape[1] != basis.dim:
        raise ValueError(f"Z must have {basis.dim} columns (the basis' input), got {Z.shape[1]}")
    out = np.empty(Z.shape[0])
    for start in range(0, Z.shape[0], 4096):           # (chunk, l) at a time
        out[start:start + 4096] = basis(Z[start:start + 4096]).max(axis=1)
    return out


def tube_samples(path, radius: float, count: int, rng) -> np.ndarray:
    """``count`` samples (count, m) of the tube of ``radius`` around ``path`` (N, m): a random row
    of the path plus an offset uniform in the m-D ball of that radius (the set of points within
    ``radius`` of the path, sampled about evenly along it)."""
    path = _samples(path, "path")
    if not (np.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be finite and >= 0, got {radius}")
    count, m = int(count), path.shape[1]
    rows = rng.integers(0, path.shape[0], count)
    d = rng.normal(size=(count, m))
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    return path[rows] + d * (radius * rng.uniform(size=(count, 1)) ** (1.0 / m))
