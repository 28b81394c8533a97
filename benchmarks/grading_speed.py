"""How fast the grader grades a class: submissions per minute, sandboxed, in parallel.

    python benchmarks/grading_speed.py [--count 300] [--jobs 2] [--timeout 10] [--no-sandbox] [--no-cgroup]

Writes ``--count`` submissions into a temporary folder, generated from the instructor's
exercise modules (the reference solutions) with some broken variants mixed in — a wrong
function, the untouched release, a module that crashes on import, a function that raises
everywhere, NaN answers, an infinite loop in one function — then grades them all with the
hidden tests (``grade_all``, each submission in its own bubblewrap sandbox) and prints the
submissions per minute, the wall time against the target (a class of 300 in 15 minutes), the
CPU time per submission (the grader's process; its sandboxes', from their cgroups), the load
average (the machine may be shared), and whether every submission got the score its variant
should.
"""
from __future__ import annotations

import argparse
import ast
import os
import resource
import shutil
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from admit_course.grading.cases import load_cases  # noqa: E402
from admit_course.grading.grader import grade_all  # noqa: E402
from admit_course.grading.registry import EXERCISES  # noqa: E402
from admit_course.grading.release import stub_source  # noqa: E402

TARGET_S_PER_300 = 15 * 60


def _prepend(text: str, code: str) -> str:
    tree = ast.parse(text)
    after = 0
    for node in tree.body:
        if (node is tree.body[0] and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)) \
                or (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            after = node.end_lineno
    lines = text.splitlines(keepends=True)
    return "".join(lines[:after]) + code + "".join(lines[after:])


def _wrap(text: str, module: str, body: str, only: str | None = None) -> str:
    out = [text, ""]
    for e in EXERCISES.values():
        if e.module == module and (only is None or e.function == only):
            out.append(f"_orig_{e.function} = {e.function}\n\ndef {e.function}(*args, **kwargs):\n"
                       f"    _orig = _orig_{e.function}\n" + textwrap.indent(body, "    ") + "\n")
    return "\n".join(out)


def variants() -> dict[str, tuple[dict[str, str], callable]]:
    """``{name: (files, expected score as a function of the points per exercise)}``, drawn from
    the registry: the broken variants break the first graded exercises, whatever they are."""
    sol = {p.name: p.read_text() for p in sorted((ROOT / "admit_course" / "exercises").glob("ex*.py"))}
    stub = {k: stub_source(v) for k, v in sol.items()}
    total = lambda pts: sum(pts.values())  # noqa: E731
    graded = list(EXERCISES.values())
    first, second = graded[0], graded[1]
    crashed = next(e for e in graded if e.module not in (first.module, second.module))
    lost = [e.id for e in graded if e.module == crashed.module]
    crash = dict(sol, **{crashed.module + ".py": _prepend(sol[crashed.module + ".py"],
                                                        "import os\nos._exit(3)\n")})
    wrong = dict(sol, **{first.module + ".py": _wrap(sol[first.module + ".py"], first.module,
                                                     'raise ValueError("wrong")', only=first.function)})
    loop = dict(sol, **{second.module + ".py": _wrap(sol[second.module + ".py"], second.module,
                                                     "while True:\n    pass", only=second.function)})
    modules = {e.module for e in graded}
    raising = {k: (_wrap(v, k[:-3], 'raise ValueError("no")') if k[:-3] in modules else v)
               for k, v in sol.items()}
    nan = {k: (_wrap(v, k[:-3], "import numpy as np\nout = _orig(*args, **kwargs)\n"
                     "return np.full(np.shape(out), np.nan) if not isinstance(out, tuple) else "
                     "tuple(np.full(np.shape(o), np.nan) for o in out)") if k[:-3] in modules else v)
           for k, v in sol.items()}
    return {
        "correct": (sol, total),
        "one_wrong": (wrong, lambda p: total(p) - p[first.id]),
        "untouched_release": (stub, lambda p: 0),
        "crash_on_import": (crash, lambda p: total(p) - sum(p[e] for e in lost)),
        "raises_everywhere": (raising, lambda p: 0),
        "nan_answers": (nan, lambda p: 0),
        "infinite_loop": (loop, lambda p: total(p) - p[second.id]),
    }


#: how often each variant appears, out of 100 submissions
MIX = {"correct": 70, "one_wrong": 10, "untouched_release": 5, "crash_on_import": 5,
       "raises_everywhere": 4, "nan_answers": 4, "infinite_loop": 2}


def _cpu() -> float:
    """CPU seconds of this process and of the processes it has waited for (the grading jobs and,
    through them, their sandboxes)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=300)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--timeout", type=float, default=10.0, help="seconds per exercise")
    p.add_argument("--no-sandbox", action="store_true")
    p.add_argument("--no-cgroup", action="store_true",
                   help="where no cgroup can be made (v2 or v1): per-process limits only")
    args = p.parse_args(argv)
    cases = load_cases(hidden=True)
    points = {ex: sum(c.points for c in cases if c.exercise == ex) for ex in EXERCISES}
    kinds = variants()
    order = [k for k, n in MIX.items() for _ in range(n)]
    work = Path(tempfile.mkdtemp(prefix="admit_grading_speed_"))
    try:
        subs, expected = [], []
        for i in range(args.count):
            kind = order[(i * 37) % len(order)]           # spread the variants over the class
            d = work / "class" / f"student{i:03d}_{kind}"
            d.mkdir(parents=True)
            for name, text in kinds[kind][0].items():
                (d / name).write_text(text)
            subs.append(d)
            expected.append(kinds[kind][1](points))
        load0 = os.getloadavg()
        cpu0 = _cpu()
        t0 = time.monotonic()
        grades = grade_all(subs, work / "grades.csv", cases=cases, timeout=args.timeout,
                           jobs=args.jobs, progress=False, sandbox=not args.no_sandbox,
                           cgroup=not args.no_cgroup)
        wall = time.monotonic() - t0
        cpu1 = _cpu()
        load1 = os.getloadavg()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    per_min = 60.0 * len(grades) / wall
    wrong = [(g.student, g.score, e) for g, e in zip(grades, expected) if g.score != e]
    projected = 300 * wall / len(grades)
    print(f"{len(grades)} submissions graded in {wall:.1f} s with {args.jobs} jobs "
          f"({'NO sandbox' if args.no_sandbox else 'sandboxed, ' + ('no cgroup' if args.no_cgroup else 'a cgroup each')}): "
          f"{per_min:.1f} submissions per minute")
    print(f"a class of 300: {projected / 60:.1f} min (target 15 min): "
          f"{'PASS' if projected <= TARGET_S_PER_300 else 'UNMET'}")
    total_cpu = (cpu1 - cpu0) / len(grades)          # this process and every process it waited for
    sandbox = [g.usage["cpu_s"] for g in grades if "cpu_s" in g.usage]
    if sandbox:
        box = sum(sandbox) / len(grades)
        print(f"CPU per submission: grader {total_cpu - box:.2f} s (its grading processes), "
              f"its sandboxes {box:.2f} s (their cgroups)")
    else:
        print(f"CPU per submission: {total_cpu:.2f} s, grader and sandboxes (no cgroup to tell them apart)")
    print(f"load average (1, 5, 15 min) at the start {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}, "
          f"at the end {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} on {os.cpu_count()} cores")
    print(f"scores as expected for every variant: {'yes' if not wrong else 'NO'}"
          + ("" if not wrong else f" ({len(wrong)} differ, e.g. {wrong[:3]})"))
    return 0 if not wrong and projected <= TARGET_S_PER_300 else 1


if __name__ == "__main__":
    sys.exit(main())
