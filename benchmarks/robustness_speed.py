"""Speed of the robustness experiment's runs on a dask.distributed LocalCluster against a serial loop, in one run.

The same ``N`` runs of :mod:`admit_course.experiments.robustness` (its configuration, ``--runs N``;
each run builds its plant, reference and controller and simulates ``duration`` seconds of
Experiment B's loop on a randomly perturbed plant) are computed twice:

1. ``serial``: ``[one_run(task) for task in tasks]`` in this process;
2. ``cluster``: :func:`~admit_course.experiments.robustness.map_runs` on a ``LocalCluster`` of
   ``--workers`` single-threaded processes (the experiment's default).

Each side is warmed first, untimed, the same way: one run (the first task) in each process that
computes runs (this one for the serial loop, every worker of the cluster), which imports the
package, loads the compiled kernels (numba's cache) and conditions the recording into the
reference once per process (:func:`admit_course.teleop.pipeline.teleop_reference` keeps it). The
timed part is then the runs themselves on warm processes. The cluster's start and warm-up and the
serial warm-up are timed on their own and printed, and the speed-up is given both without them and
with them (each side's warm-up added; the cluster's start too).

Both compute the same rows (checked). Prints the times, the runs per second
and the speed-up ``serial / cluster`` with PASS/UNMET against the target (>= 1.7 on 2 cores), and the
machine's speed before, between and after the two sides (``machine_speed.py``: the plant's bare
stepping on every core at once), with a line where it moved by more than 10 % during the run.
Plain ``time.perf_counter``; nothing is asserted (tests never assert on wall time), and on a
loaded machine the numbers are lower.

    python benchmarks/robustness_speed.py [--runs 24] [--workers 2]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from admit_course.experiments import load_config
from admit_course.experiments import robustness as R
from admit_course.experiments import tracking as T
from machine_speed import moved, probe, show

TARGET = 1.7


def tasks_for(runs: int):
    settings, base = R.load_settings(dict(load_config("robustness"), runs=runs))
    ref, _ = T.make_reference(base)
    q_d0 = np.asarray(ref(0.0)[0], float).tolist()
    return [{"config": base, "settings": settings, "draw": d, "q_d0": q_d0} for d in R.draws(settings, base)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=24, help="runs per side (default 24)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster processes (default 2)")
    args = ap.parse_args(argv)
    tasks = tasks_for(args.runs)
    duration = tasks[0]["settings"]["duration"]

    probes = [probe()]
    t0 = time.perf_counter()
    R.one_run(tasks[0])                                                  # the warm-up of this process
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    serial = [R.one_run(t) for t in tasks]
    t_serial = time.perf_counter() - t0
    probes.append(probe())

    from distributed import as_completed

    t0 = time.perf_counter()
    with R.client(workers=args.workers) as c:
        c.wait_for_workers(args.workers)
        c.run(R.one_run, tasks[0])                                       # the same warm-up in every worker
        t_start = time.perf_counter() - t0
        t1 = time.perf_counter()
        futures = c.map(R.one_run, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        cluster = [None] * len(tasks)
        for fut in as_completed(futures):
            cluster[index[fut.key]] = fut.result()
        t_cluster = time.perf_counter() - t1
    probes.append(probe())
    same = serial == cluster
    speed = t_serial / t_cluster
    speed_all = (t_serial + t_warm) / (t_cluster + t_start)
    print(f"{args.runs} runs of {duration:g} s (robustness experiment's draws), {args.workers} workers; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"serial loop     : {t_serial:7.2f} s  ({args.runs / t_serial:5.2f} runs/s); warm-up {t_warm:.2f} s")
    print(f"LocalCluster    : {t_cluster:7.2f} s  ({args.runs / t_cluster:5.2f} runs/s); "
          f"cluster start and warm-up {t_start:.2f} s")
    print(f"same rows       : {same}")
    for label, speeds in zip(("before", "between", "after"), probes):
        print(show(label, speeds))
    line = moved(probes)
    if line:
        print(line)
    print(f"speed-up        : {speed:.2f}x on warm processes (target >= {TARGET}: "
          f"{'PASS' if speed >= TARGET else 'UNMET'}), {speed_all:.2f}x with each side's start and warm-up")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
