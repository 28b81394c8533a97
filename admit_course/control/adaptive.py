"""The paper's neural adaptive controller (§III of [1]) and the same without the funnel.

Both controllers know **no model**: RBF networks learn ``M(q) v̇^d``, ``C(q, q̇) v^d`` and
``G(q)`` online. With ``e = q − q_r`` and ``e_v = q̇ − v^d`` (eq. 25):

* :class:`PrescribedPerformanceNN` (the proposed controller): η = P(e/ρ) (eq. 30),
  ``v^d = −k1 ρ η + q̇_r + (ρ̇/ρ) e`` (eq. 31) and the cross term ``Ṗ η / ρ``;
* :class:`AdaptiveNN` (comparison 1, "no transformation"): ``v^d = q̇_r − k1 e`` and the cross
  term ``e`` (the same design with ``V1 = ½ eᵀe``).

Torque (eq. 35, **corrected**, errata E5.4)::

    τ = −k2 e_v + M̂ v̇^d + Ĉ v^d + Ĝ + τ̂_ext − c,     c = Ṗη/ρ  (or e)

and weight laws (eq. 40, **corrected** sign of the regressor term, errata E5.5)::

    dŴ_M/dt = −Θ_M (S_M v̇^d e_vᵀ + γ_M Ŵ_M)      (likewise C with v^d, G with S_G)

These are the signs for which every cross term of V̇ (eq. 42) cancels; the printed ones are
consistent only if the networks learn −M, −C and −G (the notebook 07 derivation).

Weight dimensions (eq. 37 made consistent, errata E5.2): with ``s_M(q) ∈ ℝ^{l_M}`` the node
vector and ``S_M(q) = I_n ⊗ s_M(q) ∈ ℝ^{n l_M × n}``, ``Ŵ_M ∈ ℝ^{n l_M × n}`` and
``M̂ = Ŵ_Mᵀ S_M`` is ``n × n``; its j-th column is ``Ŵ_{M,j}ᵀ s_M`` with ``Ŵ_{M,j}`` the j-th
``l_M``-row block. ``M̂ v̇^d = Ŵ_Mᵀ (v̇^d ⊗ s_M)``. Likewise ``Ŵ_C ∈ ℝ^{n l_C × n}`` with
``s_C(q, q̇)`` on the 2n-D input, and ``Ŵ_G ∈ ℝ^{l_G × n}``. The weights are integrated with
explicit Euler at the controller's ``dt``; all ``Ŵ(0) = 0`` unless given.

Funnel exit (a documented safe behaviour). If ``e/ρ`` leaves the open domain of P (e.g.
under torque saturation), with ``on_exit="clip"`` (default) the normalised error is clipped to
``exit_margin`` inside the domain, η and Ṗ stay finite, the controller pushes back as hard as
it can, and the joint is flagged in ``signals()["outside"]`` and counted in ``exit_count``;
with ``on_exit="raise"`` a :class:`~admit_course.control.performance.FunnelExit` is raised.

Two implementations of one step (``backend``). ``"numpy"``: :func:`admit_course.control.law.law_step`,
the law written out beside the paper (one small function per equation; read it there).
``"numba"`` (the default): the same step compiled on packed buffers
(``admit_course.control._fast_law``), several times faster per step. Both keep the same state
(the weights, the signals, ``last``), flag and clip a funnel exit the same way and raise the same
errors; the tests hold them equal to 1e-12 per step and to 1e-9 along a closed-loop run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from admit_course.checks import FLOAT64, array, integer, number, numbers, per_joint, vector
from admit_course.control import law
from admit_course.control._fast_law import (_BAD_INPUT, _BAD_TORQUE, _EXIT, _NOT_WRITTEN, _OK, _R, _ROWS, _TAU, _law_packed,
                                           _law_step_packed, _pack)
from admit_course.control.performance import Funnel, FunnelError, FunnelExit, error_signs
from admit_course.control.rbfnn import FusedFeatures, RBFBasis, grid_plan

__all__ = ["NNGains", "AdaptiveNN", "PrescribedPerformanceNN", "default_bases", "check_grid", "BACKENDS"]

#: implementations of the controller step (module docstring): compiled (the default) or readable
BACKENDS = ("numba", "numpy")
_F64 = FLOAT64

# row-wise dot product of an (n, L) array: a ufunc in numpy >= 2 (np.vecdot), einsum otherwise
_rowdot = (lambda A: np.vecdot(A, A)) if hasattr(np, "vecdot") else (lambda A: np.einsum("ij,ij->i", A, A))


def _pos(x, n: int, name: str, strict_half: bool = False) -> np.ndarray:
    g = per_joint(x, n, name, error=ValueError)
    if strict_half and np.any(g <= 0.5):
        raise ValueError(f"{name} must be > 1/2 (condition of eq. 44), got {g}")
    if np.any(g <= 0):
        raise ValueError(f"{name} must be > 0, got {g}")
    return g


@dataclass(frozen=True)
class NNGains:
    """Adaptation gains Θ (> 0) and σ-modification γ (> 0) of eq. (40) for M, C and G.

    Each Θ is a scalar (the paper) or a per-joint ``(n,)`` vector acting on the columns of Ŵ
    (``dŴ/dt = −(S e_vᵀ + γ Ŵ) diag(Θ)``, Lyapunov term ``½ tr(W̃ diag(Θ)⁻¹ W̃ᵀ)``: the same
    cancellation as eq. (42)). γ is a scalar per network.
    """

    theta_M: object = 1.0
    theta_C: object = 1.0
    theta_G: object = 20.0
    gamma_M: float = 0.01
    gamma_C: float = 0.01
    gamma_G: float = 0.01

    def __post_init__(self):
        for name in ("theta_M", "theta_C", "theta_G", "gamma_M", "gamma_C", "gamma_G"):
            what = "Theta" if name.startswith("theta") else "gamma"
            raw = getattr(self, name)
            if isinstance(raw, (str, bytes, bool)):
                raise ValueError(f"{name} ({what}) must be a number > 0, got {raw!r} ({type(raw).__name__})")
            try:
                v = np.asarray(raw, float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} ({what}) must be numbers > 0, got {raw!r}") from None
            if v.ndim > (1 if what == "Theta" else 0) or v.size == 0:
                raise ValueError(f"{name} ({what}) must be a scalar{' or (n,)' if what == 'Theta' else ''}, got shape {v.shape}")
            if not (np.all(np.isfinite(v)) and np.all(v > 0)):
                raise ValueError(f"{name} ({what}) must be > 0, got {v}")
            object.__setattr__(self, name, v.copy() if v.ndim else float(v))


#: most centres :func:`default_bases` lays (the C network's grid has ``nodes_q^n * nodes_qd^n``):
#: each centre holds 2n floats and its weights n more per output, so 200,000 centres of a 4-joint
#: arm already take about 0.04 GiB; beyond it the grid, not the run, fills the memory
MAX_GRID_NODES = 200_000
#: smallest ``spacing / width`` of a grid axis: below it ``exp(-(spacing/width)^2)`` rounds to 1
#: in float64, so neighbouring nodes' features are the same number (identical nodes)
MIN_SPACING_PER_WIDTH = 1e-8


def check_grid(q_low, q_high, qd_max, nodes_q: int = 5, nodes_qd: int = 3, width_scale: float = 1.0):
    """The arguments of :func:`default_bases`, checked (its docstring lists what is refused) without
    laying a grid; returns them converted, ``(q_low, q_high, qd_max, nodes_q, nodes_qd,
    width_scale)``, or raises ``ValueError`` naming the argument. A configuration's network is
    checked with it before any run."""
    q_low = numbers(q_low, "q_low", "a list of numbers (rad), one per joint", error=ValueError)
    q_high = numbers(q_high, "q_high", "a list of numbers (rad), one per joint", error=ValueError)
    q_low, q_high = np.atleast_1d(q_low), np.atleast_1d(q_high)
    if q_low.ndim != 1 or q_low.size == 0:
        raise ValueError(f"q_low must be a list of numbers (rad), one per joint, got shape {q_low.shape}")
    n = q_low.size
    q_high = vector(q_high, n, "q_high", error=ValueError)
    q_low = vector(q_low, n, "q_low", error=ValueError)
    qd_max = per_joint(qd_max, n, "qd_max", error=ValueError)
    if not (np.all(np.isfinite(qd_max)) and np.all(qd_max > 0)):
        raise ValueError(f"qd_max must be finite and > 0, got {qd_max}")
    nodes_q = integer(nodes_q, "nodes_q", minimum=1, error=ValueError)
    nodes_qd = integer(nodes_qd, "nodes_qd", minimum=1, error=ValueError)
    width_scale = number(width_scale, "width_scale", minimum=0.0, exclusive=True, error=ValueError)
    if np.any(q_high < q_low):
        j = int(np.argmax(q_high < q_low))
        raise ValueError(f"q_high must be >= q_low on every joint (the bounds are reversed on joint {j}: "
                         f"q_low = {q_low[j]:g}, q_high = {q_high[j]:g} rad)")
    if nodes_q > 1 and np.any(q_high == q_low):
        raise ValueError(f"q_high must be > q_low on every joint for {nodes_q} nodes per axis (equal bounds stack "
                         f"identical nodes), got q_low = {q_low}, q_high = {q_high}")
    centres = float(nodes_q) ** n * float(nodes_qd) ** n
    if centres > MAX_GRID_NODES:
        raise ValueError(f"nodes_q = {nodes_q}, nodes_qd = {nodes_qd} on {n} joints lay {nodes_q}^{n} x {nodes_qd}^{n} "
                         f"= {centres:.3g} centres in the C network, more than {MAX_GRID_NODES:,}: lower nodes_q "
                         f"or nodes_qd")
    # the grid spacings and the common width of each basis, checked before a grid is laid
    with np.errstate(over="ignore", invalid="ignore"):
        span_q, span_qd = q_high - q_low, 2.0 * qd_max
        h_q = span_q / max(nodes_q - 1, 1) if nodes_q > 1 else np.zeros(n)
        h_qd = span_qd / max(nodes_qd - 1, 1) if nodes_qd > 1 else np.zeros(n)
    for name, span, what in (("q_high - q_low", span_q, "rad"), ("2 qd_max", span_qd, "rad/s")):
        if not np.all(np.isfinite(span)):
            raise ValueError(f"{name} must be a finite float64 on every joint (the grid's span), got {span} {what}: "
                             f"give bounds of the operating region")
    for basis, h, names in (("s_M", h_q, ["q"] * n), ("s_C", np.r_[h_q, h_qd], ["q"] * n + ["qd"] * n)):
        largest = float(h.max())
        with np.errstate(over="ignore", under="ignore", divide="ignore"):
            width = np.float64(width_scale) * (largest if largest > 0 else 1.0)
            inv_w2 = 1.0 / (width * width)
        if not (np.isfinite(width) and width > 0 and np.isfinite(inv_w2)):
            raise ValueError(f"width_scale = {width_scale:g} gives {basis} the width {width:g}, which is not a usable "
                             f"float64 (1/width^2 must be finite): give a width_scale near 1")
        for k, hk in enumerate(h.tolist()):
            if hk > 0 and hk / width < MIN_SPACING_PER_WIDTH:
                j = k % n
                key = ("nodes_q" if names[k] == "q" else "nodes_qd")
                span_key = ("q_high - q_low" if names[k] == "q" else "2 qd_max")
                raise ValueError(f"{basis}'s nodes on the {names[k]} axis of joint {j} are {hk:.3g} apart for its width "
                                 f"{width:.3g} (spacing/width < {MIN_SPACING_PER_WIDTH:g}): their features are equal in "
                                 f"float64 (identical nodes); widen {span_key}, lower {key} or width_scale")
    for j in range(n):   # the nodes as the grid lays them: far from 0, float64 may round neighbours together
        for name, lo, hi, k in (("q", q_low[j], q_high[j], nodes_q), ("qd", -qd_max[j], qd_max[j], nodes_qd)):
            if k > 1 and not np.all(np.diff(np.linspace(lo, hi, k)) > 0):
                raise ValueError(f"the {k} nodes of the {name} axis of joint {j} on [{lo:.17g}, {hi:.17g}] repeat in "
                                 f"float64 (identical nodes): widen the interval or lower "
                                 f"{'nodes_q' if name == 'q' else 'nodes_qd'}")
    return q_low, q_high, qd_max, nodes_q, nodes_qd, width_scale


def default_bases(q_low, q_high, qd_max, nodes_q: int = 5, nodes_qd: int = 3, width_scale: float = 1.0):
    """Bases ``(s_M, s_C, s_G)`` on grids over the operating region.

    ``s_M``, ``s_G`` take q (n-D, ``nodes_q`` per axis); ``s_C`` takes (q, q̇) (2n-D,
    ``nodes_q`` per q axis, ``nodes_qd`` per q̇ axis over ``[−qd_max, qd_max]``). Each basis has
    one width, ``width_scale`` × its largest grid spacing (:meth:`RBFBasis.grid`); ``s_G`` is
    ``s_M`` (the same object, evaluated once per step).

    Degenerate grids are refused naming the argument: reversed bounds, equal bounds with more
    than one node, a span or a width that is not a finite float64, an axis whose nodes are so
    close for the common width that neighbouring features are equal in float64
    (``spacing/width < 1e-8``, :data:`MIN_SPACING_PER_WIDTH`; this also refuses a
    ``width_scale`` so large that every feature is 1), and more than :data:`MAX_GRID_NODES`
    centres. One node per axis is allowed (its centre is the middle of the interval); a basis
    with one node on every axis has no spacing, and its width is then ``width_scale`` itself
    (in rad for ``s_M``, rad and rad/s for ``s_C``).
    """
    q_low, q_high, qd_max, nodes_q, nodes_qd, width_scale = check_grid(q_low, q_high, qd_max, nodes_q, nodes_qd,
                                                                       width_scale)
    n = q_low.size
    sq = RBFBasis.grid(q_low, q_high, nodes_q, width_scale)
    # C's input is (q, q̇); one common width = the largest grid spacing (here the q̇ axes')
    sc = RBFBasis.grid(np.r_[q_low, -qd_max], np.r_[q_high, qd_max], [nodes_q] * n + [nodes_qd] * n, width_scale)
    return sq, sc, sq


class AdaptiveNN:
    """RBFNN adaptive tracking controller without the error transformation (comparison 1).

    Parameters
    ----------
    k1, k2 : float or (n,)
        Gains of v^d (1/s) and of the velocity error (N m s/rad); ``k2 > 1/2`` (eq. 44).
    basis_M, basis_C, basis_G : RBFBasis
        Node layers of the three networks; ``basis_C`` has input dimension 2n.
    gains : NNGains
    dt : float
        Controller period, s (weight integration step).
    n : int
        Number of joints.
    tau_ext_hat : callable, optional
        ``tau_ext_hat() -> (n,)``, the current external-torque estimate (e.g. the observer's
        latest output); default 0 (no external force in Experiment B).
    backend : {"numba", "numpy"}
        ``"numba"``: the compiled step (default); ``"numpy"``: the readable
        :func:`admit_course.control.law.law_step` (module docstring).
    """

    transform = False

    def __init__(self, k1, k2, basis_M: RBFBasis, basis_C: RBFBasis, basis_G: RBFBasis,
                 gains: NNGains = NNGains(), dt: float = 1e-3, n: int = 2,
                 tau_ext_hat: Callable[[], np.ndarray] | None = None, backend: str = "numba"):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"n must be a positive integer, got {n}")
        dt = number(dt, "dt", minimum=0.0, exclusive=True, error=ValueError)
        self.n, self.dt = int(n), float(dt)
        for name, b in (("basis_M", basis_M), ("basis_C", basis_C), ("basis_G", basis_G)):
            if not isinstance(b, RBFBasis):
                raise TypeError(f"{name} must be an RBFBasis, got {type(b).__name__}")
        self.k1 = _pos(k1, n, "k1")
        self.k2 = _pos(k2, n, "k2", strict_half=True)
        for name, b, m in (("basis_M", basis_M, n), ("basis_C", basis_C, 2 * n), ("basis_G", basis_G, n)):
            if b.dim != m:
                raise ValueError(f"{name} must take a {m}-D input, got {b.dim}-D")
        self.basis_M, self.basis_C, self.basis_G = basis_M, basis_C, basis_G
        if not isinstance(gains, NNGains):
            raise TypeError(f"gains must be NNGains, got {type(gains).__name__}")
        for name in ("theta_M", "theta_C", "theta_G"):
            th = np.asarray(getattr(gains, name))
            if th.ndim and th.shape != (n,):
                raise ValueError(f"gains.{name} must be a scalar or shape ({n},), got {th.shape}")
        for net in ("M", "C", "G"):
            # the explicit-Euler step of eq. (40) multiplies Ŵ by 1 − dtΘγ each step (the
            # σ-modification's leak): stable only for dtΘγ < 2, else the weights grow without bound
            step = self.dt * float(np.max(getattr(gains, f"theta_{net}"))) * getattr(gains, f"gamma_{net}")
            if not step < 2.0:
                raise ValueError(
                    f"gains.theta_{net} = {getattr(gains, f'theta_{net}')} with gamma_{net} = "
                    f"{getattr(gains, f'gamma_{net}')} at dt = {self.dt} s: dt*theta*gamma = {step:.3g} >= 2, so the "
                    f"Euler step of the weight law (eq. 40) multiplies the weights by |1 - dt*theta*gamma| >= 1 "
                    f"every step (the sigma-modification no longer bounds them); lower theta_{net} or dt")
        self.gains = gains
        self.tau_ext_hat = tau_ext_hat
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, q=None, qd=None) -> None:
        """Zero the weights (Ŵ(0) = 0) and forget the sign cases (latched at the next call)."""
        n = self.n
        lM, lC, lG = self.basis_M.size, self.basis_C.size, self.basis_G.size
        a, b = n * lM, n * lM + n * lC
        # One weight array, stored transposed (n, L) so that every per-step operation runs over
        # contiguous rows of length L; W (L, n) is its transpose (a view) and W_M, W_C, W_G are
        # views of W's row blocks, so the update is a single pass over all three networks.
        g, dt = self.gains, self.dt
        L = b + lG
        rate = np.empty((n, L))
        for sl, th in ((slice(0, a), g.theta_M), (slice(a, b), g.theta_C), (slice(b, None), g.theta_G)):
            rate[:, sl] = dt * np.broadcast_to(np.asarray(th, float), (n,))[:, None]
        gam = np.empty(L)
        gam[:a], gam[a:b], gam[b:] = g.gamma_M, g.gamma_C, g.gamma_G
        # s_M(q), s_C(q, q̇) (and s_G(q) unless it is s_M) in one evaluation per step
        shared = self.basis_G is self.basis_M
        layers = [(self.basis_M, range(n)), (self.basis_C, range(2 * n))] + ([] if shared else [(self.basis_G, range(n))])
        self._features = FusedFeatures(layers, 2 * n)
        plan = grid_plan(layers, 2 * n)              # grid layers: Σ l_k exponentials, not Π l_k
        plan_i, plan_f = plan if plan is not None else (np.zeros(0, np.int64), np.zeros(0))
        self.factorised = plan is not None           # the features use grid_features (else exp(A x + c))
        b_ = self._features.blocks
        self._blocks = (b_[0], b_[1], b_[0] if shared else b_[2])   # where s_M, s_C, s_G sit
        blk = [x for sl in self._blocks for x in (sl.start, sl.stop)]
        par = np.zeros(11)
        par[7] = float(self.transform)
        A = self._features._A
        self._fw, ws, offsets = _pack({
            "inp": np.zeros((6, n)),                 # q, q̇, q_r, q̇_r, q̈_r, τ̂_ext of the step
            "par": par, "sign": np.ones(n), "k1": self.k1, "k2": self.k2, "A": A, "c": self._features._c,
            "plan_f": plan_f,
            # One weight array, stored transposed (n, L) so that every per-step operation runs over
            # contiguous rows of length L; W (L, n) is its transpose (a view) and W_M, W_C, W_G are
            # views of W's row blocks, so the update is a single pass over all three networks.
            "Wt": np.zeros((n, L)),
            "rate": rate, "leak": 1.0 - rate * gam,  # dtΘ and 1 − dtΘγ, (n, L)
            "z": np.zeros(L),                        # stacked regressor [v̇ ⊗ s_M; v ⊗ s_C; s_G]
            "x": np.zeros(4 * n),
            "out": np.zeros((len(_ROWS), n)),        # what the step computed (rows: _ROWS)
        })
        self._iw = np.array([n, L, A.shape[0], A.shape[1], len(_ROWS), *offsets, *blk, *plan_i], dtype=np.int64)
        self._inp, self._par, self._sign, self._out = ws["inp"], ws["par"], ws["sign"], ws["out"]
        self._Wt, self._rate, self._leak, self._z = ws["Wt"], ws["rate"], ws["leak"], ws["z"]
        self.W = self._Wt.T
        self.W_M, self.W_C, self.W_G = self.W[:a], self.W[a:b], self.W[b:]
        self.sign = None
        self.exit_count = 0
        self._sig = {"e_v": self._out[_R["e_v"]], "v_d": self._out[_R["v_d"]],
                     "weight_norm": self._out[_R["weight_norm"]]}

    def weight_norms(self) -> np.ndarray:
        """Per-joint norm of all weights acting on joint j (column j of Ŵ_M, Ŵ_C, Ŵ_G), (n,)."""
        return np.sqrt(_rowdot(self._Wt))

    def signals(self) -> dict[str, np.ndarray]:
        """The last step's logged signals (views, valid until the next call)."""
        return self._sig

    @property
    def last(self) -> dict[str, np.ndarray]:
        """Internals of the last call (copies): e, e_v, v_d, vdot_d, cross, tau (+ eta, Pd, rho)."""
        out = self._out
        d = {k: out[_R[k]].copy() for k in ("e", "e_v", "v_d", "vdot_d", "cross", "tau")}
        if self.transform:
            d.update(eta=out[_R["eta"]].copy(), Pd=out[_R["Pd"]].copy(), rho=float(self._par[9]))
        return d

    # ----------------------------------------------------------------- law
    def __call__(self, t, q, qd, q_r, qd_r, qdd_r) -> np.ndarray:
        inp = self._inp
        sh = inp.shape[1:]
        if not (type(q) is type(qd) is type(q_r) is type(qd_r) is type(qdd_r) is np.ndarray
                and q.shape == qd.shape == q_r.shape == qd_r.shape == qdd_r.shape == sh):
            q, qd, q_r, qd_r, qdd_r = (vector(x, self.n, name, error=ValueError) for x, name in
                                       zip((q, qd, q_r, qd_r, qdd_r), ("q", "qd", "q_r", "qd_r", "qdd_r")))
        if not math.isfinite(t):
            raise ValueError(f"t must be a finite time, got {t}")
        if self.sign is not None and self.backend == "numba":
            # the hot path: the inputs written and the step taken in one compiled call (the same
            # values as the lines below; an input that is not n float64 values takes them)
            hat = self.tau_ext_hat() if self.tau_ext_hat is not None else self._inp[5]
            status = _NOT_WRITTEN
            if (type(hat) is np.ndarray and hat.shape == sh and type(t) is float and q.dtype == _F64 and qd.dtype == _F64
                    and q_r.dtype == _F64 and qd_r.dtype == _F64 and qdd_r.dtype == _F64 and hat.dtype == _F64):
                status = _law_step_packed(self._fw, self._iw, t, q, qd, q_r, qd_r, qdd_r, hat)
            if status == _NOT_WRITTEN:
                inp[0], inp[1], inp[2], inp[3], inp[4], inp[5] = q, qd, q_r, qd_r, qdd_r, hat
                self._par[0] = t
                status = _law_packed(self._fw, self._iw)
            return self._finish(status, t)
        inp[0], inp[1], inp[2], inp[3], inp[4] = q, qd, q_r, qd_r, qdd_r
        if self.sign is None:
            if self.tau_ext_hat is not None and np.shape(self.tau_ext_hat()) != (self.n,):
                raise ValueError(f"tau_ext_hat() must return shape ({self.n},), got {np.shape(self.tau_ext_hat())}")
            self._start(t, inp[0] - inp[2])
        if self.tau_ext_hat is not None:
            inp[5] = self.tau_ext_hat()
        par = self._par
        par[0] = t
        if self.backend == "numba":
            status = _law_packed(self._fw, self._iw)     # eqs. (25)–(40), one compiled step (_fast_law)
        else:
            status = self._numpy_step()                  # the same step, readable (law.law_step)
        return self._finish(status, t)

    def _finish(self, status: int, t) -> np.ndarray:
        """After a step: raise what stopped it, count a funnel exit, return ``τ`` (a copy)."""
        if status != _OK:
            self._fail(status, t)
        if self._par[10]:
            self.exit_count += 1
        return self._out[_TAU].copy()

    def _numpy_step(self) -> int:
        """One step with :func:`law.law_step` on the controller's own buffers (the inputs in
        ``_inp``, t in ``_par[0]``; the signals into ``_out``, ρ and the exit flag into
        ``_par[9:11]``, the weights in place), with the status codes of the compiled step."""
        q, qd, q_r, qd_r, qdd_r, tau_ext_hat = self._inp
        t, par, out = float(self._par[0]), self._par, self._out
        # non-finite values are reported by the status codes (as in the compiled step), not warned about
        with np.errstate(all="ignore"):
            if self.transform:
                # checked joint by joint as the compiled step does: the first failing joint decides
                e = law.tracking_error(q, q_r)
                rho = self.funnel.derivatives(t)[0]
                _, outside = law.normalised_error(e, rho, self.funnel.sigma, self._sign, self.exit_margin)
                bad = ~np.isfinite(e + (qd - qd_r) + qd_r + qdd_r)      # a NaN is not a funnel exit
                stop = bad | (outside & (self.on_exit == "raise"))
                if stop.any():
                    if bad[np.argmax(stop)]:
                        return _BAD_INPUT
                    par[9] = rho
                    return _EXIT
            s = law.law_step(t, q, qd, q_r, qd_r, qdd_r, self.W_M, self.W_C, self.W_G, k1=self.k1, k2=self.k2,
                             basis_M=self.basis_M, basis_C=self.basis_C, basis_G=self.basis_G, gains=self.gains,
                             dt=self.dt, tau_ext_hat=tau_ext_hat, funnel=self.funnel if self.transform else None,
                             sign=self._sign, exit_margin=self.exit_margin if self.transform else 0.0)
        for name in ("e", "edot", "v_d", "vdot_d", "cross", "e_v", "tau"):
            out[_R[name]] = getattr(s, name)
        if self.transform:
            out[_R["eta"]], out[_R["Pd"]], out[_R["outside"]] = s.eta, s.Pd, s.outside
            par[9], par[10] = s.rho, float(s.outside.any())
        else:
            par[9], par[10] = 1.0, 0.0
        if not np.all(np.isfinite(s.tau)):             # before the update: the weights stay finite
            return _BAD_TORQUE
        self.W_M[...], self.W_C[...], self.W_G[...] = s.W_M, s.W_C, s.W_G
        out[_R["weight_norm"]] = self.weight_norms()
        return _OK

    def _fail(self, status: int, t) -> None:
        """Raise what stopped the step: a funnel exit, a non-finite input (named), or a step that
        overflowed from finite inputs (inputs too large, or weights grown by too large a gain)."""
        inputs = dict(zip(("q", "qd", "q_r", "qd_r", "qdd_r", "tau_ext_hat"), self._inp))
        with np.errstate(all="ignore"):
            e, edot = inputs["q"] - inputs["q_r"], inputs["qd"] - inputs["qd_r"]
            if status == _EXIT:
                raise FunnelExit(f"tracking error e={e} left the funnel at t={t:.4f} s (rho={self._par[9]:.4g})")
            bad = [name for name, x in inputs.items() if not np.all(np.isfinite(x))]
            if bad:
                raise ValueError(f"non-finite input at t={t}: " + ", ".join(f"{k}={inputs[k]}" for k in bad))
            norms = {k: float(np.linalg.norm(W)) for k, W in (("W_M", self.W_M), ("W_C", self.W_C), ("W_G", self.W_G))}
        g = self.gains
        raise ValueError(
            f"the control step overflowed at t={t} with finite inputs (|e| max {np.max(np.abs(e)):.3g} rad, |de/dt| "
            f"max {np.max(np.abs(edot)):.3g} rad/s, |tau_ext_hat| max {np.max(np.abs(inputs['tau_ext_hat'])):.3g} N m) "
            f"and weight norms {', '.join(f'{k}={v:.3g}' for k, v in norms.items())}: the inputs are too large or the "
            f"weights diverged (gains theta_M={g.theta_M}, theta_C={g.theta_C}, theta_G={g.theta_G}, gamma_M="
            f"{g.gamma_M}, gamma_C={g.gamma_C}, gamma_G={g.gamma_G})")

    def _start(self, t, e) -> None:
        self._sign[:] = error_signs(e)
        self.sign = self._sign

    def set_weights(self, W_M=None, W_C=None, W_G=None) -> None:
        """Overwrite (in place) any of the weight blocks, e.g. to warm-start from ``ideal_weights``."""
        for dst, src, name in ((self.W_M, W_M, "W_M"), (self.W_C, W_C, "W_C"), (self.W_G, W_G, "W_G")):
            if src is not None:
                src = np.asarray(src, float)
                if src.shape != dst.shape:
                    raise ValueError(f"Incompatible dimensions of {name}; expected {dst.shape} but found {src.shape}")
                dst[...] = array(src, dst.shape, name, error=ValueError)   # finite, or nothing is written


class PrescribedPerformanceNN(AdaptiveNN):
    """The proposed controller: :class:`AdaptiveNN` with the error transformation (§III-A).

    Extra parameters
    ----------------
    funnel : Funnel
        ρ0, ρ∞, p, σ of eqs. (26)–(28).
    on_exit : {"clip", "raise"}
        Behaviour if the error leaves the funnel (module docstring).
    exit_margin : float
        How far inside the domain of P a clipped normalised error is put (0 < margin < 0.5).

    Raises
    ------
    FunnelError
        At the first call if an initial error is not strictly inside the funnel
        (``e(0)/ρ0`` must lie in ``(−σ, 1)`` or ``(−1, σ)`` by its sign case — i.e. |e(0)| < ρ0
        with ``funnel.near == "initial"``, |e(0)| < σρ0 with ``"opposite"``).
    """

    transform = True

    def __init__(self, k1, k2, basis_M, basis_C, basis_G, funnel: Funnel, gains: NNGains = NNGains(),
                 dt: float = 1e-3, n: int = 2, tau_ext_hat=None, on_exit: str = "clip", exit_margin: float = 1e-3,
                 backend: str = "numba"):
        if not isinstance(funnel, Funnel):
            raise TypeError(f"funnel must be a Funnel, got {type(funnel).__name__}")
        if on_exit not in ("clip", "raise"):
            raise ValueError(f"on_exit must be 'clip' or 'raise', got {on_exit!r}")
        if not 0 < exit_margin < 0.5:
            raise ValueError(f"exit_margin must be in (0, 0.5), got {exit_margin}")
        self.funnel, self.on_exit, self.exit_margin = funnel, on_exit, float(exit_margin)
        super().__init__(k1, k2, basis_M, basis_C, basis_G, gains, dt, n, tau_ext_hat, backend)

    def reset(self, q=None, qd=None) -> None:
        super().reset(q, qd)
        f, par, out = self.funnel, self._par, self._out
        par[1:7] = f.rho0, f.rho_inf, f.p, f.sigma, self.exit_margin, math.log(f.sigma)
        par[8] = float(self.on_exit == "raise")
        self._sig.update(eta=out[_R["eta"]], rho=par[9:10], outside=out[_R["outside"]])

    def _start(self, t, e) -> None:
        s = self.funnel.signs(e)
        rho = float(self.funnel.rho(t))
        y = s * e / rho
        if np.any(y >= 1.0) or np.any(y <= -self.funnel.sigma):
            bound = "rho" if self.funnel.near == "initial" else "sigma*rho"
            raise FunnelError(
                f"initial error e(0)={e} outside the funnel: |e(0)| must be < {bound}({t:g})="
                f"{rho * (1.0 if bound == 'rho' else self.funnel.sigma):g} (sigma={self.funnel.sigma}, "
                f"near={self.funnel.near!r})"
            )
        self._sign[:] = s
        self.sign = self._sign
