"""The compiled step of the capstone's chain, observer → admittance → low-pass → controller, private.

:func:`~admit_course.loop.simulate.simulate` reads like the block diagram: at every step it calls
``observer.update``, ``admittance.step`` and ``controller(...)``, each of which checks its inputs,
calls its own compiled step and keeps its state. On the capstone's blocks each of those calls is a
few microseconds of Python around a compiled kernel of about as long. :class:`Chain` takes the
same step in one call into compiled code (:func:`_chain_step`), which calls the blocks' own
compiled kernels in the runner's order on the blocks' own buffers, so that every value is the
one the blocks compute, bit for bit:

1. the momentum observer's step (:func:`~admit_course.estimation._fast_observer._observer_step_packed`,
   the model's ``terms_into`` called just before it; on a compiled rigid-body model both in one
   call, :func:`~admit_course.estimation._fast_observer_rigid._observer_step_rigid`), fed
   ``τ − F(q̇)`` where a friction model is part of the observer's model
   (:class:`~admit_course.estimation.friction_in_model.ObserverWithFriction`), and the correction
   of :class:`~admit_course.estimation.corrections.CorrectedObserver` (its tare, as written there);
2. the mass–damper–spring admittance of eq. (19)
   (:func:`~admit_course.admittance._fast_admittance._mdk_step`) and the test of
   :class:`~admit_course.admittance.guard.ReferenceGuard` that no bound acts;
3. the low-pass of ``τ̂`` into eq. (35) (:func:`~admit_course.estimation._fast_low_pass._low_pass_into`)
   and the controller's step of eqs. (25)–(40) (:func:`~admit_course.control._fast_law._law_step_packed`);
4. the step's rows of the runner's own signals, written into the log (``_Log.rows``) as its
   ``record`` writes them, and of the blocks' ``signals()`` where the chain knows each of them
   (:meth:`Chain.signal_codes`; the true external torque is recorded by the log).

After the call the blocks' Python state is set as their own methods set it. Where a block would
do anything but its hot path (a bound of the guard acts, a value is not finite, a tare window
closes with no sample), the step stops before that block and the runner calls the block itself,
and the blocks after it, as it always does: messages, errors and the guard's full path are the
blocks' own. :func:`plan` returns a :class:`Chain` only for exactly these blocks (no subclass),
on their compiled backends; anything else runs through the blocks' methods.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

import admit_course.cache  # noqa: F401  (numba's cache folder, set before the kernel below is decorated)
from admit_course.admittance._fast_admittance import _mdk_step
from admit_course.checks import FLOAT64
from admit_course.control._fast_law import _OK, _TAU, _law_step_packed
from admit_course.estimation._fast_friction import _torque_less_friction_into
from admit_course.estimation._fast_low_pass import _low_pass_into
from admit_course.estimation._fast_observer import _observer_step_packed
from admit_course.estimation._fast_observer_rigid import _observer_step_rigid

#: how far :func:`_chain_step` went: nothing (the runner calls every block), the observer and its
#: correction (the runner calls the admittance and the controller), the whole step through the
#: controller (``status`` not ``_OK``: it raises). Once :func:`_gate` passed, the low-pass after the
#: admittance cannot fail, so no step stops between the admittance and the controller.
NONE, OBSERVED, CONTROLLED = 0, 1, 2
#: bits of the step's ``flags``: the tare window counted this sample, it closed at this sample,
#: the controller's funnel was left (``exit_count``)
COUNTED, CLOSED, EXITED = 1, 2, 4
#: where a column of the blocks' signals comes from (:meth:`Chain.signal_codes`): the controller's
#: buffer (its ``signals()`` are views of it), the observer's raw estimate, the tare's window
#: (``tare_open``), a guard with no bound acting (``guard_active`` = 0)
SIG_LAW, SIG_RAW, SIG_TARE_OPEN, SIG_IDLE = 0, 1, 2, 3

_ND, _F64 = np.ndarray, FLOAT64


@njit(cache=True)
def _chain_step(ofw, oiw, x, tau_prev, q, qd, cw, ci, tare_sum, bias, afw, ax, q_d, qd_d, qdd_d, q_prev, lp_y,
                lfw, liw, t, rows, k, q_true, qd_true, smooth_sign, viscous, coulomb, srows, scodes,
                P):  # pragma: no cover (compiled)
    """One step of the chain (module docstring) on the blocks' buffers; returns ``(stage, flags,
    status, out)``, ``out`` the arrays ``x̂⁺, raw τ̂, τ̂, [q_r, q̇_r, q̈_r, x⁺], y, τ`` one after the
    other (:func:`_packed`; those not reached left out, ``out`` empty at :data:`NONE`; ``status``:
    the controller's step's, ``_OK`` unless it stopped).

    The observer's model: a compiled rigid-body model with packed numbers ``P``, its terms and the
    observer's step in one call (:func:`~admit_course.estimation._fast_observer_rigid._observer_step_rigid`),
    or (``P`` empty) a generated kernel whose ``[M, C, G]`` at ``(q, q̇)`` is already in the
    observer's buffer.

    ``cw`` = [observer dt, tare t_start, t_end, low-pass α, guard dt, lower + margin (n),
    upper − margin (n), v_max (n)]; ``ci`` = [corrected (1/0), tare (1/0), the correction's step
    count, tare samples, bias known (1/0), guarded (1/0), noisy (1/0), then the rows in the log's
    ``rows[k]`` of q, q̇, q_meas, q̇_meas, τ̂_ext, q_r, q̇_r, q̈_r, τ, then friction in the observer's
    model (1/0)]; its entries 2–4 are updated here. With friction the observer is fed
    ``τ − F(q̇)`` (:class:`~admit_course.estimation.friction_in_model.ObserverWithFriction`'s
    compiled line, ``smooth_sign = tanh(q̇/v_s)`` from NumPy). A whole step writes its rows of the
    log (``rows[k]``, the plant's ``q_true``, ``qd_true``) as the runner's record does, and the
    blocks' signals (``srows[k]``, by ``scodes``: :meth:`Chain.signal_codes`)."""
    E = np.empty(0)
    go, flags, counts = _gate(q, qd, tau_prev, q_d, qd_d, qdd_d, lp_y, q_prev, oiw, liw, q_true, qd_true, rows, k,
                              cw, ci)
    if not go:
        return NONE, 0, 0, E
    # the observer's torque, never None (an optional array here would compile each block's
    # kernel a second time, for this caller alone)
    applied = tau_prev
    if ci[16] != 0:
        applied = np.empty(q.shape[0])
        if not _torque_less_friction_into(applied, tau_prev, qd, smooth_sign, viscous, coulomb):
            return NONE, 0, 0, E       # a value that is not finite: the observer names it
    if P.shape[0] > 0:
        xn = _observer_step_rigid(ofw, oiw, x, applied, q, qd, P)      # eqs. (14), (18)
    else:
        xn = _observer_step_packed(ofw, oiw, x, applied, qd)
    if xn is None:
        return NONE, 0, 0, E
    return _after_observer(xn, ofw, oiw, q, qd, cw, ci, tare_sum, bias, afw, ax, q_d, qd_d, qdd_d, q_prev, lp_y,
                           lfw, liw, t, rows, k, q_true, qd_true, flags, counts, srows, scodes)


@njit(cache=True)
def _packed(xn, raw, hat, aout, y, tau):  # pragma: no cover (compiled)
    """The step's arrays ``x̂⁺, raw τ̂, τ̂, [q_r, q̇_r, q̈_r, x⁺], y, τ`` in one new array, in that
    order (those not reached empty): one array handed back to Python instead of six."""
    a, b, c, d, e = (xn.shape[0], raw.shape[0], hat.shape[0], aout.shape[0], y.shape[0])
    out = np.empty(a + b + c + d + e + tau.shape[0])
    out[:a] = xn
    out[a:a + b] = raw
    out[a + b:a + b + c] = hat
    out[a + b + c:a + b + c + d] = aout
    out[a + b + c + d:a + b + c + d + e] = y
    out[a + b + c + d + e:] = tau
    return out


@njit(cache=True)
def _gate(q, qd, tau_prev, q_d, qd_d, qdd_d, lp_y, q_prev, oiw, liw, q_true, qd_true, rows, k, cw,
          ci):  # pragma: no cover (compiled)
    """Before anything changes: are the inputs ``n`` values, and may the observer step
    (``False`` where a tare window closes with no sample: the observer's own error)? Returns
    ``(go, flags, counts)``, ``counts``: the tare window takes this sample."""
    n = q.shape[0]
    if (qd.shape[0] != n or tau_prev.shape[0] != n or q_d.shape[0] != n or qd_d.shape[0] != n
            or qdd_d.shape[0] != n or lp_y.shape[0] != n or q_prev.shape[0] != n or oiw[0] != n or liw[0] != n
            or q_true.shape[0] != n or qd_true.shape[0] != n or not 0 <= k < rows.shape[0] or rows.shape[2] != n):
        return False, 0, False
    dt = cw[0]
    flags = 0
    counts = False
    if ci[0] != 0 and ci[1] != 0 and ci[4] == 0:
        # CorrectedObserver.update: its clock t = k dt, and the window [t_start, t_end) closing
        to = (ci[2] + 1) * dt
        if to >= cw[2] - 0.5 * dt:
            if ci[3] == 0:
                return False, 0, False
            flags |= CLOSED
        elif to >= cw[1] - 0.5 * dt:
            counts = True
    return True, flags, counts


@njit(cache=True)
def _after_observer(xn, ofw, oiw, q, qd, cw, ci, tare_sum, bias, afw, ax, q_d, qd_d, qdd_d, q_prev, lp_y, lfw, liw,
                    t, rows, k, q_true, qd_true, flags, counts, srows, scodes):  # pragma: no cover (compiled)
    """The chain after the observer's step ``x̂⁺ = xn``: its correction, the admittance and its
    guard, the low-pass and the controller, the log's rows (:func:`_chain_step`)."""
    n = q.shape[0]
    E = np.empty(0)
    corrected, tare = ci[0] != 0, ci[1] != 0
    o = oiw[5:14]
    raw = ofw[o[6]:o[7]].copy()                    # MomentumObserver.update's τ̂
    hat = raw
    if corrected:
        ci[2] += 1
        if flags & CLOSED:
            for i in range(n):
                bias[i] = tare_sum[i] / ci[3]
            ci[4] = 1
        if tare and ci[4] == 0:                    # the window is open: the estimate is held at 0
            if counts:
                for i in range(n):
                    tare_sum[i] += raw[i]
                ci[3] += 1
                flags |= COUNTED
            hat = np.zeros(n)
        else:
            hat = np.empty(n)
            for i in range(n):
                hat[i] = raw[i] - bias[i]
    for i in range(n):
        if not math.isfinite(hat[i]):
            return OBSERVED, flags, _OK, _packed(xn, raw, hat, E, E, E)
    aout = _mdk_step(afw, ax, q_d, qd_d, qdd_d, hat)      # eq. (19)
    if aout is None:
        return OBSERVED, flags, _OK, _packed(xn, raw, hat, E, E, E)
    for i in range(3 * n):                          # the runner's test of the admittance's outputs
        if not math.isfinite(aout[i]):
            return OBSERVED, flags, _OK, _packed(xn, raw, hat, E, E, E)
    if ci[5] != 0:                                  # ReferenceGuard._passes: no bound acts
        step = cw[4]
        for i in range(n):
            xi = aout[i]
            if not (cw[5 + i] <= xi <= cw[5 + n + i] and abs(xi - q_prev[i]) <= cw[5 + 2 * n + i] * step):
                return OBSERVED, flags, _OK, _packed(xn, raw, hat, E, E, E)
    y = np.empty(n)                                 # the τ̂ of eq. (35) (lp_y has n values: _gate)
    _low_pass_into(y, lp_y, cw[3], hat)
    status = _law_step_packed(lfw, liw, t, q, qd, aout[:n], aout[n:2 * n], aout[2 * n:3 * n], y)   # eqs. (25)–(40)
    if status != _OK:
        return CONTROLLED, flags, status, _packed(xn, raw, hat, aout, y, E)
    lo = liw[5:20]
    if lfw[lo[1] + 10] != 0.0:
        flags |= EXITED
    tau = lfw[lo[13] + _TAU * n:lo[13] + (_TAU + 1) * n]     # (copied into the step's array by _packed)
    r = rows[k]                                     # the runner's record of the step
    for i in range(n):
        r[ci[7], i], r[ci[8], i] = q_true[i], qd_true[i]
        if ci[6] != 0:
            r[ci[9], i], r[ci[10], i] = q[i], qd[i]
        r[ci[11], i] = hat[i]
        r[ci[12], i], r[ci[13], i], r[ci[14], i] = aout[i], aout[n + i], aout[2 * n + i]
        r[ci[15], i] = tau[i]
    if scodes.shape[0] > 0:                         # the blocks' signals() of the step (Chain.signal_codes)
        s = srows[k]
        for j in range(scodes.shape[0]):
            kind, at = scodes[j, 0], scodes[j, 1]
            if kind == SIG_LAW:
                s[j] = lfw[at]
            elif kind == SIG_RAW:
                s[j] = raw[at]
            elif kind == SIG_TARE_OPEN:
                s[j] = 1.0 if ci[4] == 0 else 0.0
            else:
                s[j] = 0.0
    return CONTROLLED, flags, _OK, _packed(xn, raw, hat, aout, y, tau)


def plan(plant, noise, observer, admittance, controller, log):
    """The :class:`Chain` of these blocks, or ``None`` if they are not the chain it takes
    (module docstring): a :class:`~admit_course.estimation.observer.MomentumObserver` on a
    compiled model (``terms_into``, or a compiled rigid-body model), alone or in a
    :class:`~admit_course.estimation.corrections.CorrectedObserver` with a tare at most (its
    observer may be an :class:`~admit_course.estimation.friction_in_model.ObserverWithFriction`
    around the momentum observer); a :class:`~admit_course.admittance.models.
    MassDamperSpringAdmittance`, alone or in a :class:`~admit_course.admittance.guard.GuardedAdmittance`;
    an :class:`~admit_course.control.adaptive.AdaptiveNN` or
    :class:`~admit_course.control.adaptive.PrescribedPerformanceNN` reading the observer's
    ``tau_hat`` through a :class:`~admit_course.estimation.corrections.LowPassEstimate`; every one
    on its compiled backend; on a :class:`~admit_course.robot.baxter.Baxter` (whose ``q``, ``q̇`` and
    applied torque are float64 (n,) arrays), with or without a
    :class:`~admit_course.loop.simulate.MeasurementNoise` (``noise``). Call it after the blocks'
    first step (their resets); ``log`` is the run's (its ``rows`` receive each whole step's rows)."""
    from admit_course.admittance.guard import GuardedAdmittance, ReferenceGuard
    from admit_course.admittance.models import MassDamperSpringAdmittance
    from admit_course.control.adaptive import AdaptiveNN, PrescribedPerformanceNN
    from admit_course.estimation.corrections import CorrectedObserver, LowPassEstimate
    from admit_course.estimation.friction_in_model import ObserverWithFriction
    from admit_course.estimation.observer import MomentumObserver
    from admit_course.loop.simulate import MeasurementNoise
    from admit_course.robot.baxter import Baxter

    if type(plant) is not Baxter or not (noise is None or type(noise) is MeasurementNoise):
        return None

    corrected = type(observer) is CorrectedObserver
    mo = observer.observer if corrected else observer
    friction = None
    if corrected and type(mo) is ObserverWithFriction:     # friction in the observer's model
        friction, mo = mo, mo.observer
        if not friction._compiled or friction._shape != (getattr(mo, "n", None),):
            return None
    if type(mo) is not MomentumObserver or mo.backend != "numba" or getattr(mo, "_prev", None) is None:
        return None
    if getattr(mo, "_rigid", None) is None and getattr(mo, "_kernel", None) is None:
        return None
    if corrected and (observer.friction is not None or observer.dead_band is not None or observer._hat is None):
        return None
    guarded = type(admittance) is GuardedAdmittance
    mdk = admittance.admittance if guarded else admittance
    if type(mdk) is not MassDamperSpringAdmittance or mdk._fw is None:
        return None
    if guarded and (type(admittance.guard) is not ReferenceGuard or admittance._prev is None):
        return None
    if type(controller) not in (AdaptiveNN, PrescribedPerformanceNN) or controller.backend != "numba" \
            or controller.sign is None:
        return None
    lp = controller.tau_ext_hat
    if type(lp) is not LowPassEstimate or not lp._compiled or lp.source != observer.tau_hat:
        return None
    if not log.admitted or log.desired_per_step:
        return None
    return Chain(observer, mo, corrected, admittance, mdk, guarded, controller, lp, log, friction)


class Chain:
    """The blocks of :func:`plan` and their step in one compiled call (:meth:`step`)."""

    def __init__(self, observer, mo, corrected, admittance, mdk, guarded, controller, lp, log, friction=None):
        self.observer, self.mo, self.corrected = observer, mo, corrected
        self.admittance, self.mdk, self.guarded = admittance, mdk, guarded
        self.controller, self.lp = controller, lp
        n = mo.n
        self.n = n
        self._shape = (n,)
        tare = observer.tare if corrected else None
        guard = admittance.guard if guarded else None
        self._cw = np.array([observer.dt if corrected else mo.dt,
                             tare.t_start if tare is not None else 0.0, tare.t_end if tare is not None else 0.0,
                             lp.alpha, admittance.dt if guarded else 0.0,
                             *(guard._lo if guarded else [0.0] * n), *(guard._hi if guarded else [0.0] * n),
                             *(guard.max_speed if guarded else [0.0] * n)], dtype=float)
        from admit_course.loop.simulate import _SIGNALS

        self._ci = np.zeros(17, dtype=np.int64)
        self._ci[0], self._ci[1], self._ci[5], self._ci[6] = int(corrected), int(tare is not None), int(guarded), \
            int(log.noisy)
        self._ci[7:16] = [_SIGNALS.index(name) for name in ("q", "qd", "q_meas", "qd_meas", "tau_ext_hat", "q_r",
                                                            "qd_r", "qdd_r", "tau")]
        # friction in the observer's model (ObserverWithFriction): its constants, and τ − F(q̇) fed to the observer
        self._friction = friction
        self._ci[16] = int(friction is not None)
        self._v_s = friction._v_s if friction is not None else 1.0
        self._viscous = friction._viscous if friction is not None else np.zeros(n)
        self._coulomb = friction._coulomb if friction is not None else np.zeros(n)
        # an observer on a compiled rigid-body model: its terms and step in one call (else the model's terms_into)
        self._P = mo._rigid if mo._rigid is not None else np.zeros(0)
        self._rows = log.rows
        self._bias = np.zeros(n)
        self._none = np.zeros(n)       # q_prev of an unguarded admittance (not read)
        # the blocks' buffers (fixed from their reset on) and the model's kernel
        self._ofw, self._oiw, self._mcg = mo._fw, mo._iw, mo._mcg
        self._terms_into = mo._kernel.terms_into if mo._rigid is None else None
        self._afw, self._lfw, self._liw = mdk._fw, controller._fw, controller._iw
        # the state arrays this chain set last (a block's own step or its owner replaces them)
        self._x = self._ax = self._y = None
        self._prev = None if guarded else self._none
        self.sync()
        # the blocks' signals(): written by the compiled step too where each of them is known
        codes = self.signal_codes(log)
        self.writes_signals = codes is not None
        if codes is None:
            self._srows, self._scodes = np.zeros((0, 0)), np.zeros((0, 2), dtype=np.int64)
        else:
            self._srows, self._scodes = codes

    def signal_codes(self, log):
        """``(block, codes)``: the log's blocks' signals as one block (``_Log.block_rows``) and, for
        each of its columns, where the compiled step reads it (:data:`SIG_LAW` …); ``None`` (the log
        records the blocks' ``signals()`` itself) unless every signal of every block is one of these:
        the controller's views of its buffer, the corrected observer's raw estimate and tare window,
        the guard's ``guard_active``."""
        from admit_course.estimation.corrections import CorrectedObserver

        ctl, obs, adm = self.controller, self.observer, self.admittance
        fw = ctl._fw
        base = fw.__array_interface__["data"][0]
        where = {}                                  # name -> [(kind, index)] per element, in C order
        for i, source in enumerate(log.sources):
            given = source.signals()
            if tuple(given) != tuple(log._own[i]) or tuple(given) != tuple(log._reads[i][1]):
                return None
            for key, val in given.items():
                shape = log._own[i][key].shape[1:]
                if source is ctl:
                    if not (type(val) is _ND and val.dtype == _F64 and val.ndim == 1 and val.shape == shape
                            and val.strides == (8,) and np.shares_memory(val, fw)):
                        return None
                    at = (val.__array_interface__["data"][0] - base) // 8
                    if not 0 <= at <= fw.shape[0] - val.shape[0]:
                        return None
                    where[key] = [(SIG_LAW, at + j) for j in range(val.shape[0])]
                elif source is obs and type(obs) is CorrectedObserver and key == "tau_ext_hat_raw" \
                        and shape == self._shape:
                    where[key] = [(SIG_RAW, j) for j in range(self.n)]
                elif source is obs and type(obs) is CorrectedObserver and key == "tare_open" and shape == () \
                        and obs.tare is not None:
                    where[key] = [(SIG_TARE_OPEN, 0)]
                elif source is adm and self.guarded and key == "guard_active" and shape == self._shape \
                        and not np.any(adm._idle):
                    where[key] = [(SIG_IDLE, 0)] * self.n
                else:
                    return None
        if log.N != self._rows.shape[0]:
            return None
        block, cols = log.block_rows()
        codes = np.zeros((block.shape[1], 2), dtype=np.int64)
        for key, col in cols.items():
            codes[col:col + len(where[key])] = where[key]
        return block, codes

    def sync(self) -> None:
        """Read the correction's state (its step count, tare samples and bias) from the observer:
        after a step the blocks took themselves."""
        ci, obs = self._ci, self.observer
        if self.corrected:
            ci[2], ci[3] = obs._k, obs._count
            ci[4] = int(obs.bias is not None)
            if obs.bias is not None:
                self._bias[:] = obs.bias
            self._sum = obs._sum
        else:
            self._sum = self._bias

    def step(self, k, t, q_true, qd_true, q, qd, tau_prev, q_d, qd_d, qdd_d):
        """Step ``k`` at ``t`` from the plant's ``q_true``, ``qd_true``, the measured ``q``, ``q̇``
        (the plant's, or with the run's noise; the observer's and the controller's), ``τ_{k−1}`` (the
        plant's) and the rows of the checked pre-sampled reference: ``(stage, τ̂, q_r, q̇_r, q̈_r, τ)``,
        the blocks' state set as their methods set it. ``stage`` :data:`CONTROLLED`: the step's rows
        of the runner's signals are in the log; below it, the runner takes the rest of the step with
        the blocks themselves (from the observer's estimate's check, the admittance, the controller)
        and records it."""
        mo, mdk, lp, adm = self.mo, self.mdk, self.lp, self.admittance
        # the blocks' state as this chain left it (else: as its owner set it, checked)
        x, ax, y0 = mo.x_hat, mdk.x, lp.y
        prev = adm._prev if self.guarded else self._none
        if (x is not self._x or ax is not self._ax or y0 is not self._y or prev is not self._prev) \
                and not self._usable(x, ax, y0, prev):
            return NONE, None, None, None, None, None
        # ObserverWithFriction's smooth sign, from NumPy as there (else not read)
        sign = np.tanh(qd / self._v_s) if self._friction is not None else self._none
        if self._terms_into is not None:
            self._terms_into(q, qd, self._mcg)          # the model's [M, C, G] at (q, q̇), as update does
        stage, flags, status, out = _chain_step(
            self._ofw, self._oiw, x, tau_prev, q, qd, self._cw, self._ci, self._sum, self._bias, self._afw, ax,
            q_d, qd_d, qdd_d, prev, y0, self._lfw, self._liw, t, self._rows, k, q_true, qd_true, sign,
            self._viscous, self._coulomb, self._srows, self._scodes, self._P)
        if stage == NONE:
            return NONE, None, None, None, None, None
        n, m = self.n, x.shape[0]                        # the step's arrays: views of the one it returned
        xn, raw, hat = out[:m], out[m:m + n], out[m + n:m + 2 * n]
        mo.x_hat = mo._x_of_hat = self._x = xn           # MomentumObserver.update
        if self.corrected:                               # CorrectedObserver.update
            obs = self.observer
            obs._k += 1
            obs._raw = raw
            if flags & CLOSED:
                obs.bias = self._bias.copy()
            if flags & COUNTED:
                obs._count += 1
            obs._hat = hat
        if stage == OBSERVED:
            return stage, hat, None, None, None, None
        aout = out[m + 2 * n:m + 7 * n]
        mdk.x = self._ax = aout[3 * n:]                  # MassDamperSpringAdmittance.step
        q_r, qd_r, qdd_r = aout[:n], aout[n:2 * n], aout[2 * n:3 * n]
        if self.guarded:                                 # GuardedAdmittance.step, no bound acting
            adm._prev = self._prev = q_r
            adm._active = adm._idle
        lp.y = self._y = out[m + 7 * n:m + 8 * n]        # LowPassEstimate.__call__
        if status != _OK:                                # AdaptiveNN._finish: raises what stopped the step
            self.controller._finish(status, t)
        if flags & EXITED:
            self.controller.exit_count += 1
        return stage, hat, q_r, qd_r, qdd_r, out[m + 8 * n:]

    def _usable(self, x, ax, y, prev) -> bool:
        """Whether the blocks' state arrays are what the compiled step takes: float64 (n,) arrays,
        contiguous where their own compiled steps need it."""
        sh, m = self._shape, (2 * self.n,)
        return (type(x) is _ND and x.dtype == _F64 and x.ndim == 1 and x.flags.c_contiguous
                and type(ax) is _ND and ax.dtype == _F64 and ax.shape == m and ax.flags.c_contiguous
                and type(y) is _ND and y.dtype == _F64 and y.shape == sh
                and type(prev) is _ND and prev.dtype == _F64 and prev.shape == sh)
