"""Speed of the capstone loop of Experiment C against bare stepping of the same plant, in one run.

The capstone loop is ``run_case(cfg, Case(payload=True, friction=True, tare=True))`` of
:mod:`admit_course.experiments.admittance`: the Riccati momentum observer with its tared
estimate (:class:`~admit_course.estimation.corrections.CorrectedObserver`), the guarded
mass–damper–spring admittance of eq. (19), the proposed controller (``PrescribedPerformanceNN``)
reading ``τ̂`` through :class:`~admit_course.experiments.admittance.LowPassEstimate` in
eq. (35), the push, on Baxter (right arm, ``e1``, ``w0``) with the unknown payload and joint
friction; everything logged. It is built here with the experiment's own builders, so that
plant construction (URDF loading) stays outside the clock; the warm-up run checks that it
gives the same signals as ``run_case`` itself.

Prints, per round (each round times ``bare`` and ``loop`` back to back, alternating which goes
first):

1. ``bare``: ``Baxter.step(zeros)`` on the same plant (payload, friction, 2 active joints) for
   the same number of steps — the baseline;
2. ``loop``: the ``simulate()`` call of the capstone loop alone (plant construction and the
   compiled kernels' loading — numba, warmed up once before the rounds — are not timed, and the
   clocks start once the threads the blocks' construction woke have gone idle, :func:`settle`);

then the ratio ``bare time / loop time`` (the loop's speed as a fraction of bare stepping;
target >= 0.5) as min / median / max over the rounds, each ratio taken within its round, and
the real-time factor of a 20 s run at 1 kHz (simulated seconds per wall second of ``loop``;
target >= 15), each with PASS/UNMET on its median, in wall time (``time.perf_counter``) and in
this process's CPU time (``time.process_time``: less sensitive to other processes on a shared
machine).

Then the seven-joint capstone loop (``experiment teleop``'s ``payload`` run,
:func:`admit_course.experiments.teleop.run_case`: the Riccati observer on the identified model with
the identified friction subtracted, tared; the guarded mass–damper–spring admittance; the proposed
controller on seven joints, networks centred along the operator's motion, ``τ̂`` low-passed in
eq. (35); Baxter's right arm with the unknown payload and joint friction) against bare stepping of
its plant (``Baxter.step(G(q0))``), wall and CPU, with its real-time factor (target >= 5) and the
ratio loop / bare (how many bare steps one loop step costs). The recording lasts 5.1 s; for a 20 s
run the reference plays it forwards, backwards, forwards, … (``q`` continuous, ``q̇`` reversed at
each turn), turning where the operator is slowest in the second half of the recording, the push
repeated in every pass. The identification (the experiment's excitation runs and fit) is done once
before the clock starts; the warm-up checks that the benchmark's loop is ``run_case``'s, bit for
bit. Nothing is asserted (tests never assert on wall time).

    python benchmarks/capstone_speed.py [--steps 20000] [--repeat 5] [--seven-seconds 20] [--seven-repeat 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import threading
import time

import numpy as np

from admit_course.estimation.corrections import CorrectedObserver, Tare
from admit_course.experiments import load_config
from admit_course.experiments import admittance as X
from admit_course.loop.simulate import simulate

CASE = X.Case(payload=True, friction=True, tare=True)
RATIO_TARGET = 0.5    # bare time / loop time
RTF_TARGET = 15.0     # simulated s per wall s, 20 s run at 1 kHz


def capstone_parts(cfg: dict, plant, case: X.Case = CASE):
    """Observer, admittance, controller and forces of ``run_case(cfg, case)``, on ``plant``
    (built by the experiment's builders, in ``run_case``'s order)."""
    obs = X.make_observer(case.observer, cfg, plant.fast_model, plant.dt)
    rem = cfg["remedies"]
    obs = CorrectedObserver(obs, plant.dt, tare=Tare(*rem["tare"]) if case.tare else None,
                            dead_band=rem["dead_band"] if case.dead_band else None, friction=case.friction_model)
    adm = X.make_admittance(case.admittance, cfg, plant, case.guard)
    ctl = X.make_controller(case, cfg, plant, obs)
    forces = [X.make_force(cfg)] if case.push else []
    return obs, adm, ctl, forces


def settle(timeout: float = 2.0, window: float = 0.05) -> None:
    """Wait (at most ``timeout`` s) until no other thread of this process has run for ``window`` s.

    Building the loop's blocks calls scipy (the observer's and the admittance's discretisation,
    ``expm``; the Riccati equation), whose OpenBLAS leaves a worker thread spinning for about 0.1 s
    after its last call: started before the clocks, that spin would count in the loop's CPU time
    (about 50 µs a step of a 2000-step run) though the loop itself calls no BLAS. Where
    ``/proc/self/task`` is not there, waits ``0.3`` s."""
    tasks = "/proc/self/task"
    if not os.path.isdir(tasks):
        time.sleep(0.3)
        return
    me = str(threading.get_native_id())

    def others() -> int:   # CPU ticks of the other threads (utime + stime)
        total = 0
        for tid in os.listdir(tasks):
            if tid != me:
                try:
                    with open(f"{tasks}/{tid}/stat") as fh:
                        fields = fh.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                total += int(fields[11]) + int(fields[12])
        return total

    end = time.monotonic() + timeout
    last = others()
    while time.monotonic() < end:
        time.sleep(window)
        now = others()
        if now == last:
            return
        last = now


def run_loop(cfg: dict, plant, duration: float):
    """One capstone run on ``plant``; returns (wall time of the ``simulate()`` call, result)."""
    obs, adm, ctl, forces = capstone_parts(cfg, plant)
    ref = X.make_reference(cfg)
    settle()
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(plant, ctl, ref, duration, observer=obs, admittance=adm, forces=forces,
                   q0=cfg.get("q0"), qd0=cfg.get("qd0"))
    return (time.perf_counter() - t0, time.process_time() - c0), res


def run_bare(cfg: dict, plant, steps: int) -> float:
    """Wall time of ``steps`` calls of ``plant.step(zeros)`` from the run's initial state."""
    plant.reset(cfg.get("q0"), cfg.get("qd0"))
    plant.clear_forces()
    zeros = np.zeros(plant.n)
    step = plant.step
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step(zeros)
    return time.perf_counter() - t0, time.process_time() - c0


def check_same_as_run_case(cfg: dict, res, duration: float) -> None:
    """The benchmark's loop is ``run_case``'s: same signals, bit for bit."""
    ref = X.run_case(cfg, CASE, duration=duration)
    for key in ("q", "qd", "tau", "tau_ext_hat", "q_r"):
        if not np.array_equal(ref[key], res[key]):
            raise RuntimeError(f"the benchmark's loop differs from run_case in {key!r}: "
                               f"max |diff| {np.max(np.abs(ref[key] - res[key])):.3g}")


def verdict(ok: bool) -> str:
    return "PASS" if ok else "UNMET"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="steps per measurement (default 20000 = 20 s at 1 kHz)")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--warmup", type=float, default=7.0,
                    help="s of the warm-up run (default 7: past the tare window and into the push)")
    ap.add_argument("--seven-seconds", type=float, default=20.0, help="simulated s of the 7-joint loop (default 20)")
    ap.add_argument("--seven-repeat", type=int, default=3, help="rounds of the 7-joint loop (default 3; 0: skip it)")
    args = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    cfg = load_config(X.NAME)
    plant = X.make_plant(cfg, CASE.payload, CASE.friction)
    try:
        dt = plant.dt
        duration = args.steps * dt
        # warm-up: loads (or compiles) the numba kernels, builds the compiled model
        _, res = run_loop(cfg, plant, args.warmup)
        check_same_as_run_case(cfg, res, args.warmup)
        run_bare(cfg, plant, min(args.steps, 2000))
        rows = []
        for r in range(args.repeat):
            if r % 2 == 0:
                t_bare = run_bare(cfg, plant, args.steps)
                t_loop, _ = run_loop(cfg, plant, duration)
            else:
                t_loop, _ = run_loop(cfg, plant, duration)
                t_bare = run_bare(cfg, plant, args.steps)
            rows.append((t_bare, t_loop))
    finally:
        plant.close()

    print(f"capstone loop: run_case(cfg, Case(payload=True, friction=True, tare=True)), {args.steps} steps "
          f"of dt = {dt * 1e3:g} ms, {args.repeat} interleaved rounds")
    print(f"{'round':>5s} {'bare us/step':>13s} {'loop us/step':>13s} {'bare/loop':>10s} {'RTF':>7s}"
          f" | cpu: {'bare':>6s} {'loop':>6s} {'bare/loop':>9s} {'RTF':>6s}")
    ratios, rtfs, cratios, crtfs = [], [], [], []
    for r, ((tb, cb), (tl, cl)) in enumerate(rows):
        ratios.append(tb / tl)
        rtfs.append(duration / tl)
        cratios.append(cb / cl)
        crtfs.append(duration / cl)
        print(f"{r:5d} {1e6 * tb / args.steps:13.1f} {1e6 * tl / args.steps:13.1f} {ratios[-1]:10.3f} {rtfs[-1]:7.1f}"
              f" |      {1e6 * cb / args.steps:6.1f} {1e6 * cl / args.steps:6.1f} {cratios[-1]:9.3f} {crtfs[-1]:6.1f}")
    med = statistics.median
    med_ratio, med_rtf = med(ratios), med(rtfs)
    # the real-time factor of a 20 s run: the loop's steps/s at this dt, times dt
    print(f"ratio bare/loop (loop speed as a fraction of bare stepping), wall: min {min(ratios):.3f} "
          f"median {med_ratio:.3f} max {max(ratios):.3f} (target >= {RATIO_TARGET}): {verdict(med_ratio >= RATIO_TARGET)}; "
          f"cpu: median {med(cratios):.3f}: {verdict(med(cratios) >= RATIO_TARGET)}")
    print(f"real-time factor of a 20 s run at 1 kHz, wall: min {min(rtfs):.1f} median {med_rtf:.1f} max {max(rtfs):.1f} "
          f"(target >= {RTF_TARGET:g}x): {verdict(med_rtf >= RTF_TARGET)}; cpu: median {med(crtfs):.1f}")
    print(f"load average after the 2-joint loop: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.seven_repeat > 0:
        print()
        seven_joint_loop(args.seven_seconds, args.seven_repeat)
        print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


# ----------------------------------------------------------------------------- the seven-joint capstone loop
SEVEN_RTF_TARGET = 5.0   # simulated s per wall s, 20 s at 1 kHz


def looped_reference(ref, period_steps: int, steps: int, dt: float):
    """``ref`` played forwards then backwards over ``[0, period_steps·dt]``, for ``steps`` steps:
    the same samples as ``ref`` in the first pass (``q̇`` negated, ``q̈`` kept in a backward one)."""
    from admit_course.teleop.reference import SampledReference

    k = np.arange(steps + 1)
    m = k % (2 * period_steps)
    back = m > period_steps
    idx = np.where(back, 2 * period_steps - m, m)
    src = ref.sample(idx * dt)
    sign = np.where(back, -1.0, 1.0)[:, None]
    return SampledReference(k * dt, src[0], sign * src[1], src[2])


def turning_step(ref, duration: float, dt: float) -> int:
    """The step in the second half of ``[0, duration]`` where the largest ``|q̇_d|`` is smallest."""
    k = np.arange(int(round(0.5 * duration / dt)), int(round(duration / dt)) + 1)
    qd = ref.sample(k * dt)[1]
    return int(k[np.argmin(np.abs(qd).max(axis=1))])


def pushes(cfg: dict, period: float, seconds: float) -> list:
    """The configuration's push, repeated in every pass of ``period`` s that it fits in."""
    from admit_course.robot.baxter import ExternalForce

    f = cfg["force"]
    out, p = [], 0
    while f["t_end"] + p * period <= seconds + 1e-9:
        out.append(ExternalForce(tuple(f["force"]), f["t_start"] + p * period, f["t_end"] + p * period, f["link"],
                                 tuple(f["point"])))
        p += 1
    return out


def seven_loop(cfg, run, plant, ref, bases, model, friction, forces, seconds):
    """One seven-joint capstone loop on ``plant`` (:func:`teleop.loop_parts`); returns (wall s, cpu s, result)."""
    from admit_course.experiments import teleop as TP

    obs, adm, ctl, nz, _ = TP.loop_parts(cfg, run, plant, model, friction, bases)
    settle()
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(plant, ctl, ref, seconds, observer=obs, admittance=adm, forces=forces, noise=nz, q0=ref(0.0)[0],
                   qd0=np.zeros(plant.n))
    return time.perf_counter() - t0, time.process_time() - c0, res


def seven_bare(plant, q0, tau, steps):
    plant.reset(q0)
    plant.clear_forces()
    step = plant.step
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step(tau)
    return time.perf_counter() - t0, time.process_time() - c0


def seven_joint_loop(seconds: float, repeat: int, warmup: float = 2.0) -> None:
    """The seven-joint capstone loop against bare stepping (module docstring), printed."""
    import tempfile
    from pathlib import Path

    from admit_course.experiments import teleop as TP
    from admit_course.loop.simulate import SimResult
    from admit_course.robot.baxter import Baxter

    cfg = load_config(TP.NAME)
    op = TP.load_operator(cfg)
    bases = TP.make_bases(cfg, op.ref)
    run = TP.RUNS["payload"]
    with tempfile.TemporaryDirectory() as tmp:       # the experiment's excitation runs and fit, untimed
        tasks = TP.excitation_tasks(cfg, op, tmp)
        TP.simulate_runs(tasks)
        with Baxter(arm=cfg["arm"], active=tuple(cfg["active"])) as viewer:
            prior = TP.catalogue(cfg, viewer)
        fit = TP.identify(cfg, [SimResult.load(Path(tmp) / t.name) for t in tasks], prior)
    plant = TP.make_plant(cfg, run.plant)
    try:
        dt = plant.dt
        steps = int(round(seconds / dt))
        period = turning_step(op.ref, cfg["duration"], dt)
        ref = looped_reference(op.ref, period, steps, dt)
        forces = pushes(cfg, period * dt, seconds)
        # warm-up, and the benchmark's loop is the experiment's
        _, _, res = seven_loop(cfg, run, plant, ref, bases, fit.model, fit.friction, forces, warmup)
        exp = TP.run_case(cfg, run, op.ref, bases, warmup, model=fit.model, friction=fit.friction)
        for key in ("q", "qd", "tau", "tau_ext_hat", "q_r"):
            if not np.array_equal(exp[key], res[key]):
                raise RuntimeError(f"the benchmark's loop differs from run_case in {key!r}: "
                                   f"max |diff| {np.max(np.abs(exp[key] - res[key])):.3g}")
        q0 = op.ref(0.0)[0]
        tau0 = plant.true_model.G(q0)
        seven_bare(plant, q0, tau0, 2000)
        rows, last = [], None
        for r in range(repeat):
            if r % 2 == 0:
                b = seven_bare(plant, q0, tau0, steps)
                *lp, last = seven_loop(cfg, run, plant, ref, bases, fit.model, fit.friction, forces, seconds)
            else:
                *lp, last = seven_loop(cfg, run, plant, ref, bases, fit.model, fit.friction, forces, seconds)
                b = seven_bare(plant, q0, tau0, steps)
            rows.append((b, tuple(lp)))
    finally:
        plant.close()
    e = last["q"] - last["q_r"]
    print(f"7-joint capstone loop (experiment teleop's payload run): Baxter's {cfg['arm']} arm, payload and friction, "
          f"{steps} steps of dt = {dt * 1e3:g} ms ({seconds:g} s: the recording's first {period * dt:g} s played back "
          f"and forth, {len(forces)} pushes), {repeat} interleaved rounds")
    print(f"{'round':>5s} {'bare us/step':>13s} {'loop us/step':>13s} {'loop/bare':>10s} {'RTF':>6s}"
          f" | cpu: {'bare':>6s} {'loop':>6s} {'loop/bare':>9s} {'RTF':>6s}")
    ratios, rtfs, cratios, crtfs = [], [], [], []
    for r, ((tb, cb), (tl, cl)) in enumerate(rows):
        ratios.append(tl / tb)
        rtfs.append(seconds / tl)
        cratios.append(cl / cb)
        crtfs.append(seconds / cl)
        print(f"{r:5d} {1e6 * tb / steps:13.1f} {1e6 * tl / steps:13.1f} {ratios[-1]:10.2f} {rtfs[-1]:6.2f}"
              f" |      {1e6 * cb / steps:6.1f} {1e6 * cl / steps:6.1f} {cratios[-1]:9.2f} {crtfs[-1]:6.2f}")
    med = statistics.median
    print(f"ratio loop/bare (wall): min {min(ratios):.2f} median {med(ratios):.2f} max {max(ratios):.2f}; "
          f"(cpu): median {med(cratios):.2f}")
    print(f"real-time factor of the {seconds:g} s run (wall): min {min(rtfs):.2f} median {med(rtfs):.2f} "
          f"max {max(rtfs):.2f} (target >= {SEVEN_RTF_TARGET:g}x): {verdict(med(rtfs) >= SEVEN_RTF_TARGET)}; "
          f"(cpu time): median {med(crtfs):.2f}: {verdict(med(crtfs) >= SEVEN_RTF_TARGET)}")
    print(f"the timed run: clip steps {last.meta['clip_steps']}, joint-stop steps {last.meta['joint_stop_contacts']['steps']}, "
          f"max |e| {np.abs(e).max():.4f} rad")


if __name__ == "__main__":
    main()
