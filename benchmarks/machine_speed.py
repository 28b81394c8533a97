"""The machine's speed now, per core: for benchmarks that compare runs made one after the other.

A speed-up such as ``serial / parallel`` divides two times measured minutes apart. On a shared or
virtual machine the cores' speed can move in that time (and two cores can run at different speeds
at once), and the ratio then measures the machine as much as the code. :func:`probe` times the
plant's bare stepping (``Baxter.step`` with zero torque, :data:`STEPS` steps after a warm-up) in one
fresh process per core, all at once, and returns the µs a step of each; :func:`moved` says whether
the probes of one run are more than :data:`SPREAD` apart. A benchmark prints both and its PASS or
UNMET all the same: the line is the reader's to weigh, never dropped.
"""
from __future__ import annotations

import os
import subprocess
import sys

STEPS = 20000     # bare steps each core times (about 0.4-0.7 s on a 2-core machine)
SPREAD = 0.10     # probes further apart than this (max / min - 1): the machine's speed moved

_PROBE = f"""
import time, numpy as np
from admit_course.robot.baxter import Baxter
b = Baxter(); z = np.zeros(2)
for _ in range(2000): b.step(z)
t = time.perf_counter()
for _ in range({STEPS}): b.step(z)
print((time.perf_counter() - t) / {STEPS} * 1e6)
"""


def probe() -> list[float]:
    """µs per bare step of the plant, one process per core of this process's affinity, all at once."""
    procs = [subprocess.Popen([sys.executable, "-c", _PROBE], stdout=subprocess.PIPE, text=True)
             for _ in range(len(os.sched_getaffinity(0)))]
    out = [p.communicate()[0] for p in procs]
    if any(p.returncode for p in procs):
        raise RuntimeError("the machine's speed probe failed (a bare-stepping process exited with an error)")
    return [float(x) for x in out]


def show(label: str, speeds: list[float]) -> str:
    return f"machine {label}: bare step " + " / ".join(f"{x:.1f}" for x in speeds) + " µs (a process per core)"


def moved(probes: list[list[float]]) -> str | None:
    """A line saying how far the probes of one run are apart, if more than :data:`SPREAD`; else ``None``."""
    every = [x for p in probes for x in p]
    spread = max(every) / min(every) - 1
    if spread <= SPREAD:
        return None
    return (f"the machine's speed moved during this run: bare stepping {min(every):.1f}-{max(every):.1f} µs "
            f"({spread:.0%} apart, more than {SPREAD:.0%}): the speed-up below measures the machine as much as "
            f"the code")
