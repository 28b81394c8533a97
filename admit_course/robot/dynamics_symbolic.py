"""Closed-form dynamics of the active joints with sympy, lambdified for speed.

The numeric :class:`admit_course.robot.dynamics.RigidBodyModel` computes ``M``, ``C`` and ``G``
with vector algebra at every call. Here the same chain (its fixed transforms, axes, composite
masses, centres of mass and inertias, as numbers) is written symbolically in ``q``:

    M(q)   = Σ_b m_b Jv_bᵀ Jv_b + Jw_bᵀ I_b Jw_b                    eq. (4)
    G(q)   = ∂V/∂q,   V = −Σ_b m_b gᵀ c_b(q)                       eq. (4)
    C_ij   = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k      eq. (8) (Christoffel)

so ``G`` comes from differentiating the potential energy and ``C`` from differentiating
``M`` symbolically — an independent route to the numeric model's closed-form derivatives,
and the tests compare the two. :func:`compile_dynamics` lambdifies the expressions (with
common-subexpression elimination) into :class:`CompiledDynamics`, which has the same ``M``,
``C``, ``G``, ``terms`` interface and is several times faster for the paper's two active
joints; it is what the runner's controllers use in their inner loop.

Symbolic cost grows quickly with the number of joints: meant for n ≤ 3.
"""
from __future__ import annotations

import hashlib
import inspect
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from admit_course.cache import _temp_dir, _warn, cache_dir, configure_numba_cache, import_source, writable_cache_dir
from admit_course.checks import finite_vectors, vector
from admit_course.robot.dynamics import RigidBodyModel

__all__ = ["SymbolicDynamics", "symbolic_dynamics", "CompiledDynamics", "compile_dynamics", "generated_source",
           "generated_module", "model_key", "cache_dir", "writable_cache_dir", "configure_numba_cache"]


@dataclass(frozen=True)
class SymbolicDynamics:
    """Symbolic ``M`` (n×n), ``C`` (n×n), ``G`` (n×1) and the potential energy ``V`` (J) as
    polynomials in ``s_k = sin q_k``, ``c_k = cos q_k`` (and ``qd``); :meth:`in_q` turns them
    into functions of ``q``."""

    q: tuple
    qd: tuple
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    V: sp.Expr
    s: tuple  #: symbols standing for sin(q_k)
    c: tuple  #: symbols standing for cos(q_k)
    trig: dict  #: substitution s_k -> sin(q_k), c_k -> cos(q_k)

    def in_q(self, expr):
        """``expr`` with ``s_k, c_k`` replaced by ``sin q_k, cos q_k``."""
        return expr.subs(self.trig)


def _reduce(p: sp.Poly, n: int) -> sp.Poly:
    """Reduce ``p`` modulo ``s_k² + c_k² = 1`` (every ``c_k`` to degree ≤ 1): a canonical,
    compact form of a trigonometric polynomial. Generators are ``(s_0.., c_0..)``."""
    terms: dict[tuple, float] = {}
    todo = list(p.terms())
    while todo:
        mono, coef = todo.pop()
        for k in range(n):
            if mono[n + k] >= 2:  # c^e = c^(e-2) (1 - s^2)
                base = list(mono)
                base[n + k] -= 2
                todo.append((tuple(base), coef))
                base2 = list(base)
                base2[k] += 2
                todo.append((tuple(base2), -coef))
                break
        else:
            terms[mono] = terms.get(mono, 0.0) + float(coef)
    return sp.Poly.from_dict({m: c for m, c in terms.items() if c != 0.0} or {(0,) * (2 * n): 0.0},
                             *p.gens, domain="RR")


def symbolic_dynamics(model: RigidBodyModel, max_joints: int = 3) -> SymbolicDynamics:
    """Build the symbolic dynamics of ``model`` (see module docstring).

    Everything is a polynomial in ``s_k = sin q_k``, ``c_k = cos q_k`` with floating-point
    coefficients (sympy ``Poly`` over RR, reduced with ``s² + c² = 1``); derivatives use the
    chain rule ``d/dq_k = c_k ∂/∂s_k − s_k ∂/∂c_k``.
    """
    n = model.n
    if n > max_joints:
        raise ValueError(f"symbolic dynamics of {n} joints is too large (max_joints = {max_joints})")
    q = sp.symbols(f"q0:{n}", real=True)
    qd = sp.symbols(f"qd0:{n}", real=True)
    sn = sp.symbols(f"s0:{n}", real=True)
    cs = sp.symbols(f"c0:{n}", real=True)
    gens = list(sn) + list(cs)
    P = lambda x: sp.Poly(float(x), *gens, domain="RR")  # noqa: E731
    zero = P(0.0)
    red = lambda p: _reduce(p, n)  # noqa: E731

    def const(a):
        a = np.asarray(a, float)
        return [[P(v) for v in row] for row in a] if a.ndim == 2 else [P(v) for v in a]

    def mm(A, B):
        return [[red(sum((A[i][k] * B[k][j] for k in range(len(B))), zero)) for j in range(len(B[0]))]
                for i in range(len(A))]

    def mv(A, v):
        return [red(sum((A[i][k] * v[k] for k in range(len(v))), zero)) for i in range(len(A))]

    def cross(a, b):
        return [red(a[1] * b[2] - a[2] * b[1]), red(a[2] * b[0] - a[0] * b[2]), red(a[0] * b[1] - a[1] * b[0])]

    def d_dq(p, k):  # chain rule
        return red(sp.Poly(cs[k], *gens, domain="RR") * p.diff(sn[k]) - sp.Poly(sn[k], *gens, domain="RR") * p.diff(cs[k]))

    Rp = const(np.eye(3))
    op = const(np.zeros(3))
    Rs, os_, zs = [], [], []
    for k in range(n):
        a = model.axes[k]
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        K2 = K @ K
        # Rodrigues: Rot(a, q) = I + s K + (1 − c) K²
        s_k, c_k = sp.Poly(sn[k], *gens, domain="RR"), sp.Poly(cs[k], *gens, domain="RR")
        Rq = [[P(np.eye(3)[i, j] + K2[i, j]) + s_k * float(K[i, j]) - c_k * float(K2[i, j]) for j in range(3)]
              for i in range(3)]
        Rj = mm(Rp, const(model.fixed[k, :3, :3]))
        ok = [red(x + y) for x, y in zip(mv(Rp, const(model.fixed[k, :3, 3])), op)]
        zs.append(mv(Rj, const(a)))  # the axis is invariant under its own rotation
        Rk = mm(Rj, Rq)
        Rs.append(Rk)
        os_.append(ok)
        Rp, op = Rk, ok
    g = model.gravity
    Mp = [[zero for _ in range(n)] for _ in range(n)]
    Vp = zero
    for b in range(n):
        c = [red(x + y) for x, y in zip(os_[b], mv(Rs[b], const(model.com[b])))]
        Vp = Vp - sum((c[i] * float(model.mass[b] * g[i]) for i in range(3)), zero)
        Jv = [cross(zs[k], [ci - oi for ci, oi in zip(c, os_[k])]) for k in range(b + 1)]  # columns
        RT = [[Rs[b][j][i] for j in range(3)] for i in range(3)]
        Iw = mm(mm(Rs[b], const(model.inertia[b])), RT)
        for i in range(b + 1):
            for j in range(b + 1):
                lin = sum((Jv[i][r] * Jv[j][r] for r in range(3)), zero) * float(model.mass[b])
                IJ = [sum((Iw[r][t] * zs[j][t] for t in range(3)), zero) for r in range(3)]
                ang = sum((zs[i][r] * IJ[r] for r in range(3)), zero)
                Mp[i][j] = red(Mp[i][j] + lin + ang)
    Vp = red(Vp)
    Gp = [d_dq(Vp, k) for k in range(n)]
    dM = [[[d_dq(Mp[i][j], k) for j in range(n)] for i in range(n)] for k in range(n)]
    ex = lambda p: p.as_expr()  # noqa: E731
    M = sp.Matrix(n, n, lambda i, j: ex(Mp[i][j]))
    G = sp.Matrix([ex(x) for x in Gp])
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            # C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k      eq. (8)
            C[i, j] = sum(ex(red(dM[k][i][j] + dM[j][i][k] - dM[i][j][k])) * sp.Rational(1, 2) * qd[k]
                          for k in range(n))
    trig = {sn[k]: sp.sin(q[k]) for k in range(n)} | {cs[k]: sp.cos(q[k]) for k in range(n)}
    return SymbolicDynamics(q=q, qd=qd, M=M, C=C, G=G, V=ex(Vp), s=sn, c=cs, trig=trig)


class CompiledDynamics:
    """``M(q)``, ``C(q, q̇)``, ``G(q)`` of the symbolic model, compiled to machine code, with the
    interface of :class:`~admit_course.robot.dynamics.RigidBodyModel` (``n``, ``M``, ``C``, ``G``,
    ``terms``).

    The lambdified expressions (sympy ``lambdify`` with common-subexpression elimination) are
    written once to a generated module (:func:`generated_module`) and compiled with numba;
    ``kernel`` is that module, whose ``terms(q, qd)``, ``mass(q)`` and ``gravity(q)`` (float64
    arrays in and out) and ``terms_into(q, qd, out)`` (``out = [M, C (row-major), G]``, no
    allocation) other code calls directly (e.g. the momentum observer).
    """

    def __init__(self, kernel, n: int, joint_names=()):
        self.kernel, self.n = kernel, int(n)
        self.joint_names = tuple(joint_names)

    def _vec(self, x, name: str) -> np.ndarray:
        """``x`` as a contiguous finite (n,) float vector, or the shared checker's error naming it."""
        if finite_vectors((x,), self.n) and x.flags.c_contiguous:
            return x
        return np.ascontiguousarray(vector(x, self.n, name))

    def G(self, q) -> np.ndarray:
        """Gravity torque (n,), N m."""
        return self.kernel.gravity(self._vec(q, "q"))

    def M(self, q) -> np.ndarray:
        """Inertia matrix (n, n), kg m²."""
        return self.kernel.mass(self._vec(q, "q"))

    def C(self, q, qd) -> np.ndarray:
        """Coriolis matrix (n, n), N m s (Christoffel form, ``Ṁ = C + Cᵀ``)."""
        return self.terms(q, qd)[1]

    def terms(self, q, qd):
        """``(M, C, G)`` in one call."""
        return self.kernel.terms(self._vec(q, "q"), self._vec(qd, "qd"))


def _source(name: str, args, exprs) -> str:
    """Python source of ``name(*args) -> tuple`` evaluating ``exprs`` (sympy lambdify, cse)."""
    exprs = [sp.Float(float(e)) if e.is_number else e for e in exprs]  # a 0 prints as 0.0: one float type
    f = sp.lambdify(args, exprs, modules="math", cse=True)
    src = inspect.getsource(f)
    head, body = src.split(":", 1)
    body = body.rstrip()
    i = body.rindex("return [")
    body = body[:i] + "return (" + body[i + len("return ["):].rstrip()[:-1] + ")"  # a tuple, not a list
    return f"@njit(cache=True)\ndef {name}({', '.join(map(str, args))}):{body}\n"


def generated_source(sym: SymbolicDynamics) -> str:
    """Source of the compiled module of :class:`CompiledDynamics` for ``sym`` (numba ``njit``).

    ``_mcg``, ``_mg``, ``_g`` are the lambdified expressions of (M, C, G), (M, G), G in
    ``s_k, c_k`` (and q̇); ``terms``, ``terms_into``, ``mass``, ``gravity`` wrap them for arrays of q, q̇.
    """
    n = len(sym.q)
    sc = list(sym.s) + list(sym.c)
    trig = ", ".join([f"math.sin(q[{k}])" for k in range(n)] + [f"math.cos(q[{k}])" for k in range(n)])
    vel = ", ".join(f"qd[{k}]" for k in range(n))
    n2 = n * n
    return "\n".join([
        '"""Generated by admit_course.robot.dynamics_symbolic from the symbolic model; do not edit."""',
        "import math", "", "import numpy as np", "from numba import njit", "", "",
        _source("_mcg", sc + list(sym.qd), list(sym.M) + list(sym.C) + list(sym.G)), "",
        _source("_mg", sc, list(sym.M) + list(sym.G)), "",
        _source("_g", sc, list(sym.G)), "",
        "@njit(cache=True)",
        "def terms(q, qd):",
        f"    r = np.array(_mcg({trig}, {vel}))",
        f"    return r[:{n2}].reshape(({n}, {n})), r[{n2}:{2 * n2}].reshape(({n}, {n})), r[{2 * n2}:]",
        "", "",
        "@njit(cache=True)",
        "def terms_into(q, qd, out):",
        f"    r = _mcg({trig}, {vel})",
        "    for i in range(len(r)):",
        "        out[i] = r[i]",
        "", "",
        "@njit(cache=True)",
        "def mass(q):",
        f"    return np.array(_mg({trig}))[:{n2}].reshape(({n}, {n}))",
        "", "",
        "@njit(cache=True)",
        "def gravity(q):",
        f"    return np.array(_g({trig}))",
        "",
    ])


# ----------------------------------------------------------------------------- generated modules
_HEADER = "# admit-course cache entry: key={key} sha256={digest}\n"


def _entry_digest(key: str, body: str) -> str:
    return hashlib.sha256(f"{key}\n{body}".encode()).hexdigest()


def _entry_text(key: str, src: str) -> str:
    """The cached file: a header with the model key and the SHA-256 of key and source, then the source."""
    return _HEADER.format(key=key, digest=_entry_digest(key, src)) + src


def _check_entry(path: Path, key: str) -> str | None:
    """``None`` if ``path`` holds the entry of ``key`` intact, else what is wrong with it."""
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        return "not UTF-8 text"
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    head, sep, body = text.partition("\n")
    prefix = "# admit-course cache entry: key="
    if not sep or not head.startswith(prefix) or " sha256=" not in head:
        return "no checksum header (truncated or not written by this version)"
    k, _, digest = head[len(prefix):].partition(" sha256=")
    if k != key:
        return f"written for key {k!r}"
    if digest != _entry_digest(key, body):
        return "SHA-256 mismatch: altered or truncated"
    return None


def model_key(model: RigidBodyModel) -> str:
    """Digest of everything the generated module depends on: the model's numbers and joint
    names, this module's own source, and the sympy and numba versions."""
    import numba

    h = hashlib.sha256()
    for a in (model.fixed, model.axes, model.mass, model.com, model.inertia, model.gravity):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    h.update(repr((model.joint_names, sp.__version__, numba.__version__)).encode())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()[:24]


def generated_module(model: RigidBodyModel, directory: Path | None = None):
    """The compiled module of ``model`` (:func:`generated_source`), generated on first use.

    The source is written to ``directory`` (default :func:`cache_dir`) as ``dyn_<key>.py``
    (:func:`model_key`; atomically, so concurrent processes are safe), with a first line holding
    the key and the SHA-256 of key and source, and imported; numba keeps the machine code in its
    cache (:func:`configure_numba_cache`), so a later process skips both the sympy derivation
    (about a second) and the compilation (a few seconds). A cached file that fails its check
    (truncated, garbage, one flipped digit, another key) is discarded and rebuilt, with a
    one-line warning on stderr. If the directory cannot be written, this process's temporary
    folder is used (removed at exit; compiled again by every process).
    """
    key = model_key(model)
    name = f"admit_course_dyn_{key}"
    if name in sys.modules:
        return sys.modules[name]
    directory = writable_cache_dir(directory)
    path = directory / f"dyn_{key}.py"
    if path.exists():
        why = _check_entry(path, key)
        if why is not None:
            _warn(f"cached dynamics module {path} is corrupt ({why}): discarded and rebuilt")
            try:
                path.unlink()
            except OSError:
                pass
    if not path.is_file():
        text = _entry_text(key, generated_source(symbolic_dynamics(model)))
        try:
            with tempfile.NamedTemporaryFile("w", dir=directory, prefix=f".dyn_{key}.", suffix=".tmp",
                                             delete=False, encoding="utf-8") as f:
                f.write(text)
            os.replace(f.name, path)
        except OSError:
            path = _temp_dir() / f"dyn_{key}.py"
            path.write_text(text, encoding="utf-8")
    return import_source(name, path)   # from the checksummed source: no bytecode beside it to go stale


def compile_dynamics(model: RigidBodyModel, directory: Path | None = None) -> CompiledDynamics:
    """:class:`CompiledDynamics` of ``model`` (:func:`generated_module`)."""
    if model.n > 3:
        symbolic_dynamics(model)  # raises: too large
    return CompiledDynamics(generated_module(model, directory), model.n, model.joint_names)
