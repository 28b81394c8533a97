"""Wall time of the main job (``python -m admit_course reproduce``) on every core against the same job serially, in one run.

Runs, each in a fresh process and into its own temporary folder:

1. ``parallel``: ``python -m admit_course reproduce --out DIR --quiet`` (a LocalCluster of one
   process per core; the studies at the main job's size);
2. ``serial``: the same job with ``--serial`` (every part one after the other in one process);

and prints both wall times (with when each part finished), which parts ran at the main job's size,
the speed-up ``serial / parallel`` (target >= 1.7 on 2 cores) and the parallel time against the main
job's target (<= 120 s on a 2-core machine with nothing beside it), each PASS or UNMET, with the
load average before and after (the machine is shared: a load above the core count means other work
ran beside the job and the times are longer), and the machine's speed before and after each job
(``machine_speed.py``: the plant's bare stepping on every core at once), with a line where it moved
by more than 10 % during the run. The compiled kernels must be in the cache already (a
warm cache: run the job once before). ``--only NAME ...`` and ``--full`` are passed on to both.
Nothing is asserted (tests never assert on wall time).

    python benchmarks/reproduce_speed.py [--only NAME ...] [--full] [--order parallel-first|serial-first]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from machine_speed import moved, probe, show

SPEEDUP_TARGET = 1.7
WALL_TARGET = 120.0   # s, the main job on a 2-core machine


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timed(args: list[str]) -> tuple[float, dict]:
    """The job's wall time and its ``summary.json`` ``job`` entry (which parts ran at the main job's size)."""
    with tempfile.TemporaryDirectory(prefix="admit_reproduce_") as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "admit_course", "reproduce", "--out", tmp, "--quiet", *args], check=True,
                       stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        with open(os.path.join(tmp, "summary.json"), encoding="utf-8") as fh:
            return wall, json.load(fh)["job"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="passed on to reproduce")
    ap.add_argument("--full", action="store_true", help="passed on to reproduce")
    ap.add_argument("--order", choices=("parallel-first", "serial-first"), default="parallel-first")
    args = ap.parse_args(argv)
    extra = (["--only", *args.only] if args.only else []) + (["--full"] if args.full else [])
    print(f"cores: {len(os.sched_getaffinity(0))}; load average before: {load()}")
    times, probes = {}, [probe()]
    print(show("before", probes[-1]))
    for side in (("parallel", "serial") if args.order == "parallel-first" else ("serial", "parallel")):
        times[side], job = timed(extra + (["--serial"] if side == "serial" else []))
        print(f"{side:8s}: {times[side]:7.1f} s   (load average after: {load()}); parts finished at "
              + ", ".join(f"{k} {v:.0f} s" for k, v in job["finished_s"].items()))
        probes.append(probe())
        print(show(f"after {side}", probes[-1]))
    line = moved(probes)
    if line:
        print(line)
    print("at the main job's size ([main_job] of data/experiments/<name>.toml): "
          + (", ".join(f"{k} ({', '.join(v)})" for k, v in job["sized"].items()) or "none (--full)"))
    speed = times["serial"] / times["parallel"]
    print(f"speed-up serial/parallel: {speed:.2f}x (target >= {SPEEDUP_TARGET}): "
          f"{'PASS' if speed >= SPEEDUP_TARGET else 'UNMET'}")
    print(f"main job on every core: {times['parallel']:.1f} s (target <= {WALL_TARGET:g} s on 2 idle cores): "
          f"{'PASS' if times['parallel'] <= WALL_TARGET else 'UNMET'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
