"""The closed-loop runner: plant, controller, reference, observer and admittance in one loop.

:func:`simulate` runs one fixed-step loop that reads top to bottom. At step ``k``
(``t = k dt``)::

    q_m, q̇_m      = measure(q, q̇)                       plant state (+ seeded noise)
    τ̂_ext          = observer.update(q_m, q̇_m, τ_{k−1})  momentum observer, eqs. (13)–(18)
    q_d, q̇_d, q̈_d = reference(t)                         operator's desired trajectory
    q_r, q̇_r, q̈_r = admittance.step(q_d, …, τ̂_ext)      eq. (19)
    τ              = controller(t, q_m, q̇_m, q_r, q̇_r, q̈_r)
    log everything; τ_k = plant.step(τ)                  (clipped to the effort limits)

Without an observer ``τ̂_ext = 0``; without an admittance ``q_r = q_d``. The result is a
:class:`SimResult` that saves to ``stem.npz`` (signals) + ``stem.json`` (metadata).

Protocols (duck-typed, see :mod:`admit_course.control`):

- controller: ``__call__(t, q, qd, q_r, qd_r, qdd_r) -> tau``; optional ``reset(q, qd)`` and
  ``signals() -> dict`` (logged every step under those names);
- observer: ``reset(q, qd)``, ``update(q, qd, tau) -> tau_hat``; optional ``signals()``;
- admittance: ``reset(q_d)``, ``step(q_d, qd_d, qdd_d, tau_hat) -> (q_r, qd_r, qdd_r)``;
  optional ``signals()``.

Bad values stop the run: a controller returning a torque of the wrong length or with NaN
raises ``ValueError`` naming the step and time; a diverging plant raises
:class:`admit_course.robot.baxter.SimulationDiverged`. The log never holds NaN.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MeasurementNoise", "SimResult", "simulate"]


@dataclass(frozen=True)
class MeasurementNoise:
    """White Gaussian noise on the measured joint angles and velocities (seeded).

    q_std : float, rad; qd_std : float, rad/s; seed : int.
    """

    q_std: float = 0.0
    qd_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("q_std", "qd_std"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"MeasurementNoise.{name} must be finite and >= 0, got {v}")

    def sampler(self, n: int):
        rng = np.random.default_rng(self.seed)

        def measure(q: np.ndarray, qd: np.ndarray):
            return q + self.q_std * rng.standard_normal(n), qd + self.qd_std * rng.standard_normal(n)

        return measure


@dataclass
class SimResult:
    """Logged signals of one run: ``t`` (N,) and ``signals[name]`` (N, ...) arrays.

    ``res["q"]`` is a shortcut for ``res.signals["q"]``; ``meta`` is JSON-serialisable.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r} in this result; have {sorted(self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name == "t" or name in self.signals

    @property
    def dt(self) -> float:
        return float(self.meta.get("dt", self.t[1] - self.t[0]))

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of samples with ``t0 <= t < t1``."""
        return (self.t >= t0) & (self.t < t1)

    def save(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``stem.npz`` (all signals) and ``stem.json`` (metadata); returns both paths."""
        stem = Path(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        npz, js = _with_ext(stem, ".npz"), _with_ext(stem, ".json")
        np.savez_compressed(npz, t=self.t, **self.signals)
        js.write_text(json.dumps(self.meta, indent=2, default=_jsonable))
        return npz, js

    @classmethod
    def load(cls, stem: str | Path) -> "SimResult":
        stem = Path(stem)
        with np.load(_with_ext(stem, ".npz")) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(_with_ext(stem, ".json").read_text())
        t = arrays.pop("t")
        return cls(t=t, signals=arrays, meta=meta)


def _with_ext(stem: Path, ext: str) -> Path:
    """``stem`` + ``ext`` (``Path.with_suffix`` would cut a name such as ``run_1.5s`` at its dot)."""
    return stem.parent / (stem.name + ext)


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return str(x)


def _check_vec(x, n: int, what: str, k: int, t: float) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},), got {x.shape} at step {k} (t = {t:.3f} s)")
    if not math.isfinite(sum(x.tolist())):   # NaN, ±inf (or inf − inf) make the sum non-finite
        raise ValueError(f"{what} is not finite at step {k} (t = {t:.3f} s): {x}")
    return x


def _vecs_ok(xs, shape: tuple) -> bool:
    """The hot path's check of several vectors: float ndarrays of ``shape``, all finite (one
    sum). ``False`` sends the caller to :func:`_check_vec`, which converts or raises."""
    total = 0.0
    for x in xs:
        if type(x) is not np.ndarray or x.shape != shape or x.dtype != np.float64:
            return False
        total += sum(x.tolist())
    return math.isfinite(total)


def _limit_contact_report(at_limit, joints, dt: float) -> dict | None:
    """Joint-stop contacts of a run: steps with any joint at a limit, and per joint the steps
    and the first time (s, ``None`` if never)."""
    if at_limit is None:
        return None
    per = {}
    for j, name in enumerate(joints or range(at_limit.shape[1])):
        hit = np.flatnonzero(at_limit[:, j])
        per[str(name)] = {"steps": int(hit.size), "first_time_s": float(hit[0] * dt) if hit.size else None}
    return {"steps": int(np.any(at_limit, axis=1).sum()), "per_joint": per}


def simulate(
    plant,
    controller,
    reference,
    duration: float,
    *,
    observer=None,
    admittance=None,
    forces=(),
    noise: MeasurementNoise | None = None,
    q0=None,
    qd0=None,
    progress: bool = False,
    meta: dict | None = None,
) -> SimResult:
    """Run the closed loop for ``duration`` seconds at the plant's step ``plant.dt``.

    Parameters
    ----------
    plant : admit_course.robot.baxter.Baxter
        Reset to ``q0``, ``qd0`` (default: its posture, at rest) before the run; its external
        forces are replaced by ``forces``.
    controller, observer, admittance
        See the module docstring for their protocols.
    reference : callable
        ``reference(t) -> (q_d, qd_d, qdd_d)``.
    forces : sequence of admit_course.robot.baxter.ExternalForce
    noise : MeasurementNoise, optional
        Noise on what the controller and observer measure (the log keeps both).
    progress : bool
        Show a tqdm progress bar.
    meta : dict, optional
        Extra metadata stored with the result.

    Returns
    -------
    SimResult
        Signals ``q, qd, q_meas, qd_meas, q_d, qd_d, qdd_d, q_r, qd_r, qdd_r, tau,
        tau_applied, clipped, tau_ext, tau_ext_hat`` (N, n), ``at_limit`` (N, n, a joint in
        contact with its stop) and, on a plant with friction, ``tau_friction``, plus the
        controller's and the observer's ``signals()``; ``t`` (N,) with ``N = round(duration / dt)``.
        ``meta["joint_stop_contacts"]`` counts the steps at a stop, per joint with the first time.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0, got {duration}")
    dt = plant.dt
    N = int(round(duration / dt))
    if N < 1:
        raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
    n = plant.n
    plant.reset(q0, qd0)
    plant.clear_forces()
    for f in forces:
        plant.add_force(f)
    measure = noise.sampler(n) if noise is not None else None

    names = ("q", "qd", "q_meas", "qd_meas", "q_d", "qd_d", "qdd_d", "q_r", "qd_r", "qdd_r",
             "tau", "tau_applied", "tau_ext", "tau_ext_hat")
    log = {k: np.empty((N, n)) for k in names}
    log["tau_ext"][:] = 0.0
    extra: dict[str, np.ndarray] = {}
    sources = [s for s in (controller, observer, admittance) if s is not None and hasattr(s, "signals")]
    source_rows: list[list] = [[] for _ in sources]   # per source: (name, log array) of its signals

    pre = None  # a reference that samples a whole grid is evaluated once, before the loop
    if hasattr(reference, "sample"):
        pre = tuple(np.asarray(a, float) for a in reference.sample(np.arange(N) * dt))
        for name, a in zip(("q_d", "qd_d", "qdd_d"), pre):
            if a.shape != (N, n) or not np.all(np.isfinite(a)):
                raise ValueError(f"reference.sample returned a bad {name}: shape {a.shape}, expected ({N}, {n}), finite")
        for name, a in zip(("q_d", "qd_d", "qdd_d"), pre):
            log[name][:] = a
    # Rows that are known before the loop or equal to another row are not written per step
    # (filled after the loop): the pre-sampled reference, q_r = q_d without an admittance,
    # and the measurement without noise.
    L_q, L_qd, L_qm, L_qdm = log["q"], log["qd"], log["q_meas"], log["qd_meas"]
    L_qd_, L_qdd_, L_qddd_ = log["q_d"], log["qd_d"], log["qdd_d"]
    L_qr, L_qdr, L_qddr = log["q_r"], log["qd_r"], log["qdd_r"]
    L_tau, L_hat, L_ext, L_app = log["tau"], log["tau_ext_hat"], log["tau_ext"], log["tau_applied"]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=N, unit="step", desc="simulate", mininterval=0.5)
    tau_prev = np.zeros(n)
    tau_hat = np.zeros(n)
    plant_step = plant.step
    shape = (n,)
    try:
        for k in range(N):
            t = k * dt
            # 1. measure
            q, qd = plant.q, plant.qd
            if measure is not None:
                q_m, qd_m = measure(q, qd)
                L_qm[k], L_qdm[k] = q_m, qd_m
            else:
                q_m, qd_m = q, qd
            # 2. observer: external torque estimate from the torque applied over the last step
            if observer is not None:
                if k == 0:
                    observer.reset(q_m, qd_m)
                else:
                    tau_hat = observer.update(q_m, qd_m, tau_prev)
                    if not (type(tau_hat) is np.ndarray and tau_hat.shape == shape and math.isfinite(sum(tau_hat.tolist()))):
                        tau_hat = _check_vec(tau_hat, n, "observer estimate", k, t)   # converts, or raises naming the step
            # 3. operator's desired trajectory
            if pre is not None:
                q_d, qd_d, qdd_d = pre[0][k], pre[1][k], pre[2][k]
            else:
                q_d, qd_d, qdd_d = (_check_vec(a, n, f"reference {name}", k, t)
                                    for a, name in zip(reference(t), ("q_d", "qd_d", "qdd_d")))
                L_qd_[k], L_qdd_[k], L_qddd_[k] = q_d, qd_d, qdd_d
            # 4. admittance: reference bent by the estimated external torque, eq. (19)
            if admittance is not None:
                if k == 0:
                    admittance.reset(q_d)
                out = tuple(admittance.step(q_d, qd_d, qdd_d, tau_hat))
                if len(out) == 3 and _vecs_ok(out, shape):
                    q_r, qd_r, qdd_r = out
                else:
                    q_r, qd_r, qdd_r = (_check_vec(a, n, f"admittance {name}", k, t)   # converts, or raises naming the step
                                        for a, name in zip(out, ("q_r", "qd_r", "qdd_r")))
                L_qr[k], L_qdr[k], L_qddr[k] = q_r, qd_r, qdd_r
            else:
                q_r, qd_r, qdd_r = q_d, qd_d, qdd_d
            # 5. control
            if k == 0 and hasattr(controller, "reset"):
                controller.reset(q_m, qd_m)
            tau = controller(t, q_m, qd_m, q_r, qd_r, qdd_r)
            if not (type(tau) is np.ndarray and tau.shape == shape and math.isfinite(sum(tau.tolist()))):
                tau = _check_vec(tau, n, "controller torque", k, t)   # converts, or raises naming the step
            # 6. log
            L_q[k], L_qd[k], L_tau[k], L_hat[k] = q, qd, tau, tau_hat
            if plant.forces:
                L_ext[k] = plant.external_torque(t)
            for s, rows in zip(sources, source_rows):
                sig = s.signals()
                try:
                    if len(sig) != len(rows):
                        raise KeyError
                    for key, arr in rows:
                        arr[k] = sig[key]
                except KeyError:   # the first step, or the names changed: one array per signal
                    for key, val in sig.items():
                        if key not in extra:  # shaped by its first value
                            extra[key] = np.zeros((N,) + np.shape(val))
                        extra[key][k] = val
                    rows[:] = [(key, extra[key]) for key in sig]
            # 7. step the plant
            L_app[k] = tau_prev = plant_step(tau)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if measure is None:
        L_qm[:], L_qdm[:] = L_q, L_qd
    if admittance is None:
        L_qr[:], L_qdr[:], L_qddr[:] = L_qd_, L_qdd_, L_qddd_
    log["clipped"] = L_app != L_tau
    if hasattr(plant, "limit_contacts"):
        log["at_limit"] = plant.limit_contacts(L_q)
    if getattr(plant, "friction", None) is not None:
        log["tau_friction"] = plant.friction.torque(L_qd)

    signals = dict(log)
    for key, arr in extra.items():
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"logged signal {key!r} contains non-finite values")
        signals[key] = arr
    info = {
        "dt": dt,
        "duration": N * dt,
        "steps": N,
        "arm": getattr(plant, "arm", None),
        "active": list(getattr(plant, "active", [])),
        "clip_steps": int(np.any(log["clipped"], axis=1).sum()),
        "joint_stop_contacts": _limit_contact_report(log.get("at_limit"), list(getattr(plant, "active", [])), dt),
        "controller": type(controller).__name__,
        "observer": type(observer).__name__ if observer is not None else None,
        "admittance": (getattr(admittance, "name", type(admittance).__name__)) if admittance is not None else None,
        "noise": None if noise is None else {"q_std": noise.q_std, "qd_std": noise.qd_std, "seed": noise.seed},
        "forces": [
            {"force": list(f.force), "t_start": f.t_start, "t_end": None if np.isinf(f.t_end) else f.t_end,
             "link": f.link, "point": list(f.point)}
            for f in forces
        ],
    }
    reserved = set(info) & set(meta or {})
    if reserved:
        raise ValueError(f"meta may not override the runner's own keys {sorted(reserved)}")
    info.update(meta or {})
    return SimResult(t=np.arange(N) * dt, signals=signals, meta=info)
