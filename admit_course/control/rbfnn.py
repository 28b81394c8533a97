"""Radial basis function networks (§II-E of [1], eqs. 20–24).

``φ(Z) ≈ Wᵀ S(Z)`` with Gaussian nodes ``s_i(Z) = exp(−‖Z − u_i‖² / b_i²)`` (eq. 21; the paper
calls the width σ_i, we call it ``b`` to keep σ for the funnel). :func:`rbf_features` is the
plain function, :class:`RBFBasis` holds centres and widths, :func:`grid_centres` lays the
centres on a regular grid (``l = Π counts`` nodes, so ``l`` grows as ``count^dim``),
:func:`fit_weights` is the offline least-squares weight (the ``W*`` of eq. 23 in the L2 sense),
and :class:`RBFNetwork` pairs a basis with a weight matrix.

References
----------
[1] Yang et al., IEEE Trans. SMC: Systems (see :mod:`admit_course.control.performance`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernels below are decorated)

from admit_course.checks import array, integer, number

__all__ = ["rbf_features", "grid_centres", "RBFBasis", "FusedFeatures", "grid_plan", "grid_features", "fit_weights",
           "RBFNetwork"]


def rbf_features(z, centres, widths) -> np.ndarray:
    """Gaussian features (eq. 21).

    Parameters
    ----------
    z : (m,) or (N, m) array_like
        Network input(s).
    centres : (l, m) ndarray
        Node centres ``u_i``.
    widths : float or (l,) ndarray
        Node widths ``b_i`` (> 0), same unit as ``z``.

    Returns
    -------
    S : (l,) or (N, l) ndarray
        ``S_i = exp(−‖z − u_i‖² / b_i²)``.
    """
    z = np.asarray(z, float)
    c = np.asarray(centres, float)
    b = np.asarray(widths, float)
    if c.ndim != 2:
        raise ValueError(f"centres must be an (l, m) array, got shape {c.shape}")
    if not (np.all(np.isfinite(b)) and np.all(b > 0)):
        raise ValueError(f"widths must be finite and > 0, got {b}")
    if z.shape[-1] != c.shape[1]:
        raise ValueError(f"Incompatible dimensions of z; expected (..., {c.shape[1]}) but found {z.shape}")
    d = z[..., None, :] - c
    # eq. (21)
    return np.exp(-np.einsum("...ij,...ij->...i", d, d) / np.asarray(widths, float) ** 2)


def grid_centres(lows, highs, counts) -> np.ndarray:
    """Centres on a regular grid over the box ``[lows, highs]`` (m-D): ``(Π counts, m)``.

    A count of 1 puts the single centre at the middle of its interval.
    """
    lows, highs, counts = _grid_arguments(lows, highs, counts)
    axes = [np.linspace(a, b, k) if k > 1 else np.array([(a + b) / 2]) for a, b, k in zip(lows, highs, counts)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lows.size)


def _grid_arguments(lows, highs, counts):
    """``lows``, ``highs`` (m,) finite floats and ``counts`` (m,) ints >= 1, checked: a count is
    a whole number (``1.5`` is refused, not truncated), and an axis with more than one node
    spans an interval (``highs > lows``; equal bounds would stack identical nodes)."""
    lows, highs = np.atleast_1d(np.asarray(lows, float)), np.atleast_1d(np.asarray(highs, float))
    if lows.shape != highs.shape or lows.ndim != 1:
        raise ValueError(f"lows and highs must be 1-D of equal length, got {lows.shape} and {highs.shape}")
    if not (np.all(np.isfinite(lows)) and np.all(np.isfinite(highs))):
        raise ValueError(f"lows and highs must be finite, got lows={lows}, highs={highs}")
    raw = np.broadcast_to(np.asarray(counts, dtype=object), lows.shape)
    counts = np.array([integer(c, "counts", minimum=1) for c in raw.tolist()], dtype=int)
    if np.any(highs < lows):
        raise ValueError(f"highs must be >= lows, got lows={lows}, highs={highs}")
    flat = (counts > 1) & (highs == lows)
    if np.any(flat):
        k = int(np.flatnonzero(flat)[0])
        raise ValueError(f"axis {k} has {counts[k]} nodes on the empty interval [{lows[k]}, {highs[k]}] "
                         f"(identical nodes): give highs > lows or one node")
    return lows, highs, counts


def _min_width(centre: np.ndarray) -> float:
    """The smallest width whose expanded eq. (21) terms stay below 1e300 at ``centre``."""
    scale = max(1.0, 2.0 * float(np.abs(centre).max(initial=0.0)), float(centre @ centre))
    return float(np.sqrt(scale / 1e300)) * 10.0


@dataclass(frozen=True)
class RBFBasis:
    """Centres ``(l, m)`` and widths (scalar or ``(l,)``, > 0) of a Gaussian RBF layer.

    ``axes`` (set by :meth:`grid`): the per-axis centre values of a regular grid whose
    C-order product is ``centres``, with one common width. A Gaussian with one width
    factorises over the axes, ``exp(−‖z − u‖²/b²) = Π_k exp(−(z_k − u_k)²/b²)``, so a grid
    layer of ``Π l_k`` nodes needs only ``Σ l_k`` exponentials (:func:`grid_features`).
    """

    centres: np.ndarray
    widths: np.ndarray
    axes: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        c = np.atleast_2d(np.asarray(self.centres, float))
        w = np.broadcast_to(np.asarray(self.widths, float), (c.shape[0],)).copy()
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(w))):
            raise ValueError("RBFBasis centres and widths must be finite")
        if np.any(w <= 0):
            raise ValueError(f"RBFBasis widths must be > 0, got min {w.min()}")
        with np.errstate(over="ignore", divide="ignore", under="ignore"):
            tiny = ~np.isfinite(1.0 / w**2)
        if np.any(tiny):   # 1/b² overflows: every feature would be 0·inf = NaN
            raise ValueError(f"RBFBasis widths must be large enough that 1/b^2 is a finite float64, got min {w.min()}")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "widths", w)
        object.__setattr__(self, "_inv_w2", 1.0 / w**2)
        # eq. (21) expanded, −‖z − u_i‖²/b_i² = (2u_i/b_i²)·z − ‖u_i‖²/b_i² − ‖z‖²/b_i²: one
        # matrix-vector product per call (the per-step fast path, :meth:`features`)
        with np.errstate(over="ignore", invalid="ignore"):
            A = 2.0 * c * self._inv_w2[:, None]
            c0 = -np.einsum("ij,ij->i", c, c) * self._inv_w2
        # the expanded terms must leave room for the input's own (‖z‖²/b²): a width whose terms
        # overflow (or come within 1e8 of doing so) would give inf − inf = NaN at the centre
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(c0))
                and max(np.abs(A).max(initial=0.0), np.abs(c0).max(initial=0.0), self._inv_w2.max()) < 1e300):
            k = int(np.argmax(~(np.isfinite(c0) & np.all(np.isfinite(A), axis=1)) | (self._inv_w2 >= 1e300)))
            raise ValueError(f"RBFBasis widths too small for their centres: node {k} (centre {c[k].tolist()}, width "
                             f"{w[k]:g}) makes 2 u/b^2 or |u|^2/b^2 of eq. (21)'s expanded form overflow float64 "
                             f"(NaN at the centre); give widths of at least about {_min_width(c[k]):.3g}")
        object.__setattr__(self, "_A", A)
        object.__setattr__(self, "_c0", c0)
        if self.axes is not None:
            axes = tuple(np.atleast_1d(np.asarray(a, float)) for a in self.axes)
            full = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
            if full.shape != c.shape or not np.array_equal(full, c) or np.ptp(w) != 0:
                raise ValueError("RBFBasis axes must be the grid of the centres (C order) with one common width")
            object.__setattr__(self, "axes", axes)

    @classmethod
    def grid(cls, lows, highs, counts, width_scale: float = 1.0) -> "RBFBasis":
        """Grid centres with a common width ``width_scale × (largest grid spacing)``; with one
        node on every axis there is no spacing and the width is ``width_scale`` (the unit of z).
        An axis whose nodes repeat in float64 is refused."""
        c = grid_centres(lows, highs, counts)
        lows, highs, counts = _grid_arguments(lows, highs, counts)
        spacing = np.where(counts > 1, (np.asarray(highs, float) - lows) / np.maximum(counts - 1, 1), 0.0)
        h = float(spacing.max()) if spacing.max() > 0 else 1.0
        width_scale = number(width_scale, "width_scale", minimum=0.0, exclusive=True, error=ValueError)
        axes = [np.linspace(a, b, k) if k > 1 else np.array([(a + b) / 2]) for a, b, k in zip(lows, highs, counts)]
        for k, a in enumerate(axes):
            if a.size > 1 and not np.all(np.diff(a) > 0):
                raise ValueError(f"axis {k}'s {a.size} nodes on [{float(lows[k])!r}, {float(highs[k])!r}] repeat in float64 "
                                 f"(identical nodes): widen the interval or give fewer nodes")
        return cls(c, width_scale * h, axes=tuple(axes))

    @property
    def size(self) -> int:
        """Number of nodes l."""
        return self.centres.shape[0]

    @property
    def dim(self) -> int:
        """Input dimension m."""
        return self.centres.shape[1]

    def __call__(self, z) -> np.ndarray:
        """Features ``S(z)`` (l,) for ``z`` (m,), or (N, l) for (N, m)."""
        z = np.asarray(z, float)
        if z.ndim == 1:
            if z.shape[0] != self.dim:
                raise ValueError(f"Incompatible dimensions of z; expected ({self.dim},) but found {z.shape}")
            if not np.all(np.isfinite(z)):
                raise ValueError(f"z contains non-finite values: {z}")
            return self.features(z)
        if not np.all(np.isfinite(z)):
            raise ValueError(f"z contains non-finite values (first at row {int(np.argmin(np.isfinite(z).all(axis=-1)))})")
        return rbf_features(z, self.centres, self.widths)

    def features(self, z: np.ndarray) -> np.ndarray:
        """``S(z)`` (l,) for a float ``z`` of shape (m,), unchecked (the controller's hot path).

        Eq. (21) with the square expanded (precomputed in the constructor); equal to
        :func:`rbf_features` to rounding (a few ulp of the exponent).
        """
        # eq. (21)
        return np.exp(self._A @ z + (self._c0 - self._inv_w2 * (z @ z)))


class FusedFeatures:
    """Several Gaussian layers on parts of one input, evaluated in one pass (eq. 21).

    For the controller's networks: ``s_M(q)``, ``s_C(q, q̇)`` (and ``s_G(q)``) all read
    ``z = (q, q̇)``. With the square of eq. (21) expanded, every layer's exponent is linear in
    ``x = (z, z∘z)``: ``−‖z_I − u_i‖²/b_i² = (2u_i/b_i²)·z_I − Σ_{k∈I} z_k²/b_i² − ‖u_i‖²/b_i²``
    (``I`` the layer's input columns), so all features are ``exp(A x + c)``: one
    matrix-vector product and one ``exp`` per step instead of one chain per layer.

    Parameters
    ----------
    layers : sequence of (RBFBasis, sequence of int)
        Each basis with the columns of ``z`` it takes (as many as ``basis.dim``).
    m : int
        Length of ``z``.

    Attributes
    ----------
    blocks : list of slice
        Where layer k's ``l_k`` features sit in the output.
    """

    def __init__(self, layers, m: int):
        rows, consts, self.blocks, start = [], [], [], 0
        for basis, cols in layers:
            cols = np.asarray(cols, int)
            if cols.shape != (basis.dim,) or np.any(cols < 0) or np.any(cols >= m):
                raise ValueError(f"a layer of input dimension {basis.dim} needs {basis.dim} columns of z in "
                                 f"[0, {m}), got {cols.tolist()}")
            A = np.zeros((basis.size, 2 * m))
            A[:, cols] = basis._A
            A[:, m + cols] = -basis._inv_w2[:, None]
            rows.append(A)
            consts.append(basis._c0)
            self.blocks.append(slice(start, start + basis.size))
            start += basis.size
        self.m = int(m)
        self._A, self._c = np.vstack(rows), np.concatenate(consts)
        self._x = np.empty(2 * m)

    def __call__(self, z: np.ndarray) -> np.ndarray:
        """All features (Σ l_k,) for a float ``z`` (m,), unchecked (the per-step path)."""
        x, m = self._x, self.m
        x[:m] = z
        np.multiply(z, z, out=x[m:])
        # eq. (21), every layer at once
        return np.exp(self._A @ x + self._c)


def grid_plan(layers, m: int):
    """The layers of :class:`FusedFeatures` as a plan for :func:`grid_features`, or ``None`` if
    a layer is not a grid (no ``axes``).

    Returns ``(plan_i, plan_f)``: ints ``[n_layers, n_axes, layer_axes (n_layers + 1),
    cols (n_axes), start (n_axes + 1)]`` and floats ``[inv_b2 (n_axes), points]``.
    """
    lay, cols, start, inv, pts = [0], [], [0], [], []
    for basis, c in layers:
        if basis.axes is None:
            return None
        c = np.asarray(c, int)
        if c.shape != (basis.dim,) or np.any(c < 0) or np.any(c >= m):
            raise ValueError(f"a layer of input dimension {basis.dim} needs {basis.dim} columns of z in [0, {m}), got {c.tolist()}")
        for k, a in enumerate(basis.axes):
            cols.append(int(c[k]))
            inv.append(float(basis._inv_w2[0]))
            pts.extend(a.tolist())
            start.append(len(pts))
        lay.append(len(cols))
    plan_i = np.array([len(layers), len(cols)] + lay + cols + start, dtype=np.int64)
    return plan_i, np.array(inv + pts, dtype=float)


@njit(cache=True)
def grid_features(z, plan_i, plan_f, S):  # pragma: no cover (compiled)
    """Eq. (21) for grid layers, factorised (:class:`RBFBasis`): writes the features of every
    layer of the plan (:func:`grid_plan`) for the input ``z`` into ``S``, layer after layer,
    each in the C order of its grid."""
    nl, na = plan_i[0], plan_i[1]
    lay = plan_i[2:3 + nl]
    cols = plan_i[3 + nl:3 + nl + na]
    start = plan_i[3 + nl + na:4 + nl + 2 * na]
    inv = plan_f[:na]
    pts = plan_f[na:]
    f = np.empty(pts.shape[0])
    for k in range(na):                       # the Σ l_k one-axis factors exp(−(z_k − u)²/b²)
        zk = z[cols[k]]
        for j in range(start[k], start[k + 1]):
            d = zk - pts[j]
            f[j] = math.exp(-d * d * inv[k])
    o = 0
    for L in range(nl):                       # each layer: the C-order outer product of its factors
        S[o] = 1.0
        size = 1
        for k in range(lay[L], lay[L + 1]):
            lk = start[k + 1] - start[k]
            for i in range(size - 1, -1, -1):  # in place, from the end: S[o + i lk + j] = S[o + i] f_k[j]
                v = S[o + i]
                for j in range(lk - 1, -1, -1):
                    S[o + i * lk + j] = v * f[start[k] + j]
            size *= lk
        o += size
    return o


def fit_weights(basis: RBFBasis, Z, Y, ridge: float = 1e-8) -> np.ndarray:
    """Least-squares weights ``W`` (l, k) with ``Y ≈ S(Z) W`` (eq. 23 in the L2 sense).

    Parameters
    ----------
    Z : (N, m) inputs; Y : (N, k) or (N,) targets; ridge : Tikhonov term (relative to the
    mean diagonal of ``SᵀS``), >= 0.
    """
    ridge = number(ridge, "ridge", minimum=0.0, error=ValueError)
    Z = np.asarray(Z, float)
    Y = np.asarray(Y, float)
    if Z.size == 0 or Y.size == 0:
        raise ValueError(f"fit_weights needs at least one sample, got Z of shape {Z.shape} and Y of shape {Y.shape}")
    Z = np.atleast_2d(Z)
    Y2 = Y[:, None] if Y.ndim == 1 else Y
    if Y2.ndim != 2 or Y2.shape[0] != Z.shape[0]:
        raise ValueError(f"Z and Y must have the same number of samples, got Z {Z.shape} and Y {Y.shape}")
    array(Z, Z.shape, "Z", error=ValueError)
    array(Y2, Y2.shape, "Y", error=ValueError)
    S = basis(Z)
    if ridge == 0:
        # without a ridge the normal equations have one solution only if S has full column rank
        # (numpy's tolerance); else solve() returns huge weights or fails
        rank = int(np.linalg.matrix_rank(S))
        if rank < basis.size:
            raise ValueError(f"the least-squares weights are not unique: the features of the {Z.shape[0]} samples "
                             f"have rank {rank} < {basis.size} nodes (the samples do not reach every node); give "
                             f"ridge > 0 or samples that cover the nodes")
    A = S.T @ S
    A[np.diag_indices_from(A)] += ridge * np.trace(A) / A.shape[0]
    W = np.linalg.solve(A, S.T @ Y2)
    return W[:, 0] if Y.ndim == 1 else W


@dataclass
class RBFNetwork:
    """``φ̂(z) = Wᵀ S(z)`` (eq. 24): a basis and a weight matrix ``W`` (l, k)."""

    basis: RBFBasis
    W: np.ndarray

    def __post_init__(self):
        self.W = np.asarray(self.W, float)
        if self.W.ndim != 2 or self.W.shape[0] != self.basis.size:
            raise ValueError(f"Incompatible dimensions of W; expected ({self.basis.size}, k) but found {self.W.shape}")

    def __call__(self, z) -> np.ndarray:
        return self.basis(z) @ self.W
