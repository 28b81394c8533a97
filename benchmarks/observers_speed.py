"""Time of the whole observer benchmark on a dask.distributed LocalCluster beside the same benchmark run serially.

``python -m admit_course experiment observers`` runs every scenario and detection run of
``data/experiments/observers.toml`` as dask tasks on a ``LocalCluster`` of ``workers`` processes,
then scores them, times each observer's step and writes the leaderboard and figures. This script
runs that whole benchmark twice, into two temporary folders, in one process:

1. ``parallel``: :func:`admit_course.experiments.observers.run` as the command runs it (the cluster's
   start included);
2. ``serial``: the same with ``serial=True`` (every run one after the other in this process).

Both leaderboards are compared (the same rows to 1e-12, except the measured costs, which are timings).
Prints both wall times, their ratio and PASS/UNMET against the target: the parallel benchmark
within 180 s. Plain ``time.perf_counter``; nothing is asserted (tests never assert on wall time),
and on a machine shared with other jobs the times are longer.

    python benchmarks/observers_speed.py [--workers 2]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from admit_course.experiments import load_config
from admit_course.experiments import observers as O

TARGET_S = 180.0


def _same(a: list[dict], b: list[dict]) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        for k, v in x.items():
            w = y[k]
            if isinstance(v, float) and isinstance(w, float):
                if abs(v - w) > 1e-12 * max(1.0, abs(v)):
                    return False
            elif v != w:
                return False
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster processes (default: the configuration's)")
    args = ap.parse_args(argv)
    cfg = load_config("observers")
    if args.workers is not None:
        cfg["workers"] = args.workers
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        par = O.run(cfg, Path(tmp) / "parallel", progress=False)
        t_par = time.perf_counter() - t0
        t0 = time.perf_counter()
        ser = O.run(cfg, Path(tmp) / "serial", progress=False, serial=True)
        t_ser = time.perf_counter() - t0
    runs = len(par["runs"])
    same = _same(par["leaderboard"], ser["leaderboard"])
    print(f"observer benchmark: {len(cfg['observers'])} observers, {len(cfg['scenarios'])} scenarios, {runs} runs, "
          f"{cfg['workers']} workers")
    print(f"  parallel (LocalCluster, its start included): {t_par:7.1f} s")
    print(f"  serial (one process):                        {t_ser:7.1f} s")
    print(f"  serial / parallel: {t_ser / t_par:.2f}; same leaderboard: {same}")
    print(f"  target: the parallel benchmark within {TARGET_S:.0f} s: {'PASS' if t_par <= TARGET_S else 'UNMET'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
