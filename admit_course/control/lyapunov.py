"""Lyapunov analysis of the closed loop (§III-C of [1], eqs. 32, 39, 41–50), evaluated on data.

* :func:`ideal_weights`: the unknown ``W*`` of eq. (36), taken as the least-squares fit of the
  true ``M``, ``C``, ``G`` on the controller's own bases (so ``W̃ = W* − Ŵ`` is computable);
* :class:`WeightRecorder`: wraps a controller and keeps Ŵ and the controller's internals every
  ``every`` steps;
* :func:`lyapunov_along_run`: ``V = V1 + V2 + V_W`` (eq. 41) with ``V1 = ½ηᵀη``,
  ``V2 = ½e_vᵀMe_v``, ``V_W = ½ Σ tr(W̃ diag(Θ)⁻¹ W̃ᵀ)``, its time derivative (finite
  differences), the bound of eq. (44) (corrected) and membership of Ω_b (eq. 49).

Corrected bound (errata E5.6): with ``d = ε + e_f`` (approximation and estimation errors)::

    V̇ <= −(2 k1/(1+σ)) ‖η‖² − (k2 − ½) ‖e_v‖² − Σ (γ/2) ‖W̃‖² + κ,
    κ = ½ ‖d‖² + Σ (γ/2) ‖W*‖²        (the paper prints −½γ‖W*‖² in eqs. 44–45)

so ``V̇ < 0`` outside ``Ω_b = {(2k1/(1+σ))‖η‖² + (k2 − ½)‖e_v‖² + Σ(γ/2)‖W̃‖² <= κ}``.
"""
from __future__ import annotations

import numpy as np

from admit_course.control.rbfnn import fit_weights

__all__ = ["ideal_weights", "WeightRecorder", "lyapunov_along_run"]


def ideal_weights(controller, model, q_samples, qd_samples, ridge: float = 1e-8) -> dict:
    """Least-squares ``W*`` (eq. 23) of the true model on the controller's bases.

    ``q_samples``, ``qd_samples``: (N, n) points of the operating region. Returns
    ``{"M": (n l_M, n), "C": (n l_C, n), "G": (l_G, n)}`` matching ``controller.W_*``.
    """
    q_samples, qd_samples = np.asarray(q_samples, float), np.asarray(qd_samples, float)
    n = controller.n
    Ms = np.array([model.M(q) for q in q_samples])
    Cs = np.array([model.C(q, qd) for q, qd in zip(q_samples, qd_samples)])
    Gs = np.array([model.G(q) for q in q_samples])
    Z = np.c_[q_samples, qd_samples]
    # column j of M (resp. C) is W_{·,j}ᵀ s: one LS fit per column, stacked in l-row blocks
    WM = np.vstack([fit_weights(controller.basis_M, q_samples, Ms[:, :, j], ridge) for j in range(n)])
    WC = np.vstack([fit_weights(controller.basis_C, Z, Cs[:, :, j], ridge) for j in range(n)])
    WG = fit_weights(controller.basis_G, q_samples, Gs, ridge)
    return {"M": WM, "C": WC, "G": WG}


class WeightRecorder:
    """Controller wrapper that records Ŵ and the controller's ``last`` internals every ``every`` steps."""

    def __init__(self, controller, every: int = 10):
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.c, self.every, self.k = controller, int(every), 0
        self.records: list[dict] = []

    def reset(self, q, qd):
        self.k = 0
        self.records = []
        self.c.reset(q, qd)

    def signals(self):
        return self.c.signals()

    def __call__(self, t, q, qd, q_r, qd_r, qdd_r):
        tau = self.c(t, q, qd, q_r, qd_r, qdd_r)
        if self.k % self.every == 0:
            rec = {k: np.array(v, copy=True) for k, v in self.c.last.items()}
            rec.update(t=t, q=np.array(q, float), qd=np.array(qd, float),
                       W_M=self.c.W_M.copy(), W_C=self.c.W_C.copy(), W_G=self.c.W_G.copy())
            self.records.append(rec)
        self.k += 1
        return tau


def lyapunov_along_run(recorder: WeightRecorder, model, W_star: dict, tau_ext=None) -> dict:
    """V(t), V̇(t) and the Ω_b test along a recorded run of a PrescribedPerformanceNN.

    Returns a dict of arrays over the recorded samples: ``t``, ``V``, ``V1``, ``V2``, ``VW``,
    ``Vdot`` (finite differences), ``Vdot_exact`` (the continuous-time expression with the
    true model), ``bound`` (the quadratic form of eq. 49), ``kappa`` (scalar) and ``outside``
    (bool: the state is outside Ω_b), plus ``decreasing_outside`` (fraction of the outside
    samples with V̇ < 0).
    """
    c = recorder.c
    if not getattr(c, "transform", False):
        raise ValueError(f"lyapunov_along_run needs a PrescribedPerformanceNN (V1 = ½ηᵀη), got {type(c).__name__}")
    if not recorder.records:
        raise ValueError("the recorder holds no samples: run the closed loop with it first")
    if tau_ext is not None and len(tau_ext) != len(recorder.records):
        raise ValueError(f"tau_ext must have one row per recorded sample ({len(recorder.records)}), got {len(tau_ext)}")
    g, f = c.gains, c.funnel
    th = {k: np.broadcast_to(np.asarray(getattr(g, f"theta_{k}"), float), (c.n,)) for k in "MCG"}
    gam = {k: getattr(g, f"gamma_{k}") for k in "MCG"}
    R = recorder.records
    t = np.array([r["t"] for r in R])
    out = {k: np.empty(len(R)) for k in ("V", "V1", "V2", "VW", "Vdot_exact", "quad", "dnorm2")}
    for i, r in enumerate(R):
        q, qd, ev, eta, Pd = r["q"], r["qd"], r["e_v"], r["eta"], r["Pd"]
        v, vdot = r["v_d"], r["vdot_d"]
        M, C, G = model.terms(q, qd)
        Wt = {"M": W_star["M"] - r["W_M"], "C": W_star["C"] - r["W_C"], "G": W_star["G"] - r["W_G"]}
        Wh = {"M": r["W_M"], "C": r["W_C"], "G": r["W_G"]}
        V1 = 0.5 * eta @ eta                                   # eq. (32)'s V1
        V2 = 0.5 * ev @ M @ ev                                  # V2 of eq. (39)
        VW = 0.5 * sum(((Wt[k] ** 2).sum(0) / th[k]).sum() for k in "MCG")   # eq. (41)
        sM, sC, sG = c.basis_M(q), c.basis_C(np.r_[q, qd]), c.basis_G(q)
        fit = np.kron(vdot, sM) @ W_star["M"] + np.kron(v, sC) @ W_star["C"] + sG @ W_star["G"]
        te = np.zeros(c.n) if tau_ext is None else tau_ext[i]
        d = (M @ vdot + C @ v + G) - fit + te                   # ε + e_f (τ̂_ext = 0 here)
        # exact V̇ with the corrected law: cross terms cancel, eq. (42) corrected
        out["Vdot_exact"][i] = (-(eta * Pd * c.k1) @ eta - ev @ (c.k2 * ev) - ev @ d
                                + sum(gam[k] * (Wt[k] * Wh[k]).sum() for k in "MCG"))
        # eq. (49), corrected (errata E5.6): the quadratic form bounded by κ on Ω_b
        out["quad"][i] = (2 * c.k1.min() / (1 + f.sigma) * (eta @ eta) + (c.k2.min() - 0.5) * (ev @ ev)
                          + sum(gam[k] / 2 * (Wt[k] ** 2).sum() for k in "MCG"))
        out["dnorm2"][i] = d @ d
        out["V"][i], out["V1"][i], out["V2"][i], out["VW"][i] = V1 + V2 + VW, V1, V2, VW
    # κ of eq. (45), corrected (errata E5.6): ½ max‖d‖² + Σ (γ/2)‖W*‖²
    kappa = 0.5 * out["dnorm2"].max() + sum(gam[k] / 2 * (W_star[k] ** 2).sum() for k in "MCG")
    outside = out["quad"] > kappa
    Vdot = np.gradient(out["V"], t)
    dec = float(np.mean(Vdot[outside] < 0)) if np.any(outside) else float("nan")
    return dict(t=t, V=out["V"], V1=out["V1"], V2=out["V2"], VW=out["VW"], Vdot=Vdot, Vdot_exact=out["Vdot_exact"],
                bound=out["quad"], kappa=kappa, outside=outside, decreasing_outside=dec)
