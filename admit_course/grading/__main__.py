"""``python -m admit_course.grading {release,grade,points}``: the instructor's tools.

- ``release DEST``: build the student release in ``DEST`` (fails, exit 1, if anything of the
  instructor's survives: solution text, hidden tests, stored outputs).
- ``grade SUBMISSION... --out grades.csv [--roster R] [--timeout S] [--submission-timeout S]
  [--jobs N] [--public-only] [--no-sandbox]``: grade submission folders (or ``.zip`` files)
  named by student id, each in its own bubblewrap sandbox; one CSV row each (``student, score,
  max, per_exercise, notes``), one per roster student with ``--roster``.
  Exit 0 if every submission was graded cleanly, 1 if some had errors (each printed as one
  line; their rows are in the CSV all the same), 2 if the run could not start, 130 on a Ctrl-C
  (whenever it comes: one line, within a second, the sandboxes and temporary folders closed).
- ``points``: the point table (public and hidden points per exercise).
- ``list`` (or ``--list``): the exercise table: each exercise's notebook and cell, kind and
  points, the warm-ups, and the totals (graded, thinking, the thinking exercises' share of the
  points).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m admit_course.grading",
                                description="Student release and grader of the exercises.")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("release", help="build the student release")
    r.add_argument("dest", type=Path, help="destination folder (must not exist or be empty)")
    g = sub.add_parser("grade", help="grade submissions (folders or .zip files of exNN_*.py files)")
    g.add_argument("submissions", nargs="+", type=Path)
    g.add_argument("--out", type=Path, required=True, help="grades CSV (a .json beside it)")
    g.add_argument("--timeout", type=float, default=10.0,
                   help="seconds per exercise before the sandbox is killed (default 10)")
    g.add_argument("--submission-timeout", type=float, default=None,
                   help="seconds per submission, everything included (default max(120, 3 x timeout))")
    g.add_argument("--roster", type=Path, default=None,
                   help="CSV of the student ids graded (first column); a submission is named "
                        "ID or ID.zip; one not on the roster, or two of one id, is not graded")
    g.add_argument("--jobs", type=int, default=1,
                   help="submissions graded in parallel, each job a grading process of its own")
    g.add_argument("--public-only", action="store_true", help="grade the public tests only")
    g.add_argument("--no-sandbox", action="store_true",
                   help="run the submissions without bubblewrap (unsafe; a warning is printed)")
    g.add_argument("--no-cgroup", action="store_true",
                   help="grade where no cgroup can be made (neither cgroup v2 with the memory, pids "
                        "and cpu controllers nor their v1 hierarchies): memory, process and CPU limits "
                        "per process only, not per submission")
    g.add_argument("--quiet", action="store_true", help="no progress lines")
    sub.add_parser("points", help="print the point table")
    sub.add_parser("list", help="print the exercise table (notebook, cell, kind, points, totals)")
    return p


def exercise_cells(notebooks: Path) -> dict[str, tuple[str, int]]:
    """``{exercise: (notebook file, index of its check cell)}`` for the cells calling ``check``."""
    import json
    import re

    found: dict[str, tuple[str, int]] = {}
    for nb in sorted(notebooks.glob("[0-9][0-9]_*.ipynb")):
        cells = json.loads(nb.read_text())["cells"]
        for i, cell in enumerate(cells):
            src = "".join(cell.get("source", ""))
            for m in re.finditer(r"""check\(["']([\w.]+)["']\)""", src):
                found.setdefault(m.group(1), (nb.name, i))
    return found


def exercise_table(root: Path | None = None) -> tuple[list[dict], dict]:
    """The rows of ``list`` and its totals (graded and warm-up exercises, points, kinds)."""
    from .cases import REPO_ROOT, load_cases
    from .registry import ALL_EXERCISES

    root = Path(root) if root is not None else REPO_ROOT
    try:
        cases = load_cases(root, hidden=True, warmups=True)
    except FileNotFoundError:
        cases = load_cases(root, hidden=False, warmups=True)
    cells = exercise_cells(root / "notebooks")
    rows = []
    for eid, ex in ALL_EXERCISES.items():
        pub = sum(c.points for c in cases if c.exercise == eid and not c.hidden)
        hid = sum(c.points for c in cases if c.exercise == eid and c.hidden)
        nb, cell = cells.get(eid, ("", -1))
        rows.append({"exercise": eid, "notebook": ex.home, "file": nb, "cell": cell, "kind": ex.kind,
                     "graded": ex.graded, "thinking": ex.thinking,
                     "public": pub if ex.graded else 0, "hidden": hid if ex.graded else 0})
    graded = [r for r in rows if r["graded"]]
    points = sum(r["public"] + r["hidden"] for r in graded)
    thinking_pts = sum(r["public"] + r["hidden"] for r in graded if r["thinking"])
    totals = {"graded": len(graded), "thinking": sum(r["thinking"] for r in graded),
              "warm_ups": len(rows) - len(graded), "points": points,
              "thinking_points": thinking_pts,
              "thinking_share_pct": 100.0 * thinking_pts / points if points else 0.0}
    return rows, totals


def _list() -> int:
    rows, tot = exercise_table()
    print(f"{'exercise':42s} {'notebook':>8s} {'cell':>5s} {'kind':>10s} {'public':>7s} {'hidden':>7s} {'points':>7s}")
    for r in rows:
        cell = str(r["cell"]) if r["cell"] >= 0 else "-"
        pts = r["public"] + r["hidden"]
        print(f"{r['exercise']:42s} {r['notebook']:>8s} {cell:>5s} {r['kind']:>10s} "
              f"{r['public'] if r['graded'] else '-':>7} {r['hidden'] if r['graded'] else '-':>7} "
              f"{pts if r['graded'] else '-':>7}")
    print(f"graded: {tot['graded']} (thinking: {tot['thinking']}), warm-ups (ungraded): {tot['warm_ups']}; "
          f"points: {tot['points']}, of which thinking {tot['thinking_points']} "
          f"({tot['thinking_share_pct']:.1f} %)")
    return 0


def _grade(args) -> int:
    from .grader import GradingError, grade_all
    from .sandbox import SandboxError, bwrap_path

    if not args.timeout > 0:
        print(f"error: --timeout must be > 0 seconds, got {args.timeout:g}", file=sys.stderr)
        return 2
    if args.submission_timeout is not None and not args.submission_timeout > 0:
        print(f"error: --submission-timeout must be > 0 seconds, got {args.submission_timeout:g}",
              file=sys.stderr)
        return 2
    if args.jobs < 1:
        print(f"error: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    if not args.no_sandbox and bwrap_path() is None:
        print("error: bubblewrap (bwrap) is not installed, so submissions cannot be sandboxed: "
              "install it, or pass --no-sandbox to grade without a sandbox", file=sys.stderr)
        return 2
    try:
        grades = grade_all(args.submissions, args.out, hidden=not args.public_only,
                           timeout=args.timeout, submission_timeout=args.submission_timeout,
                           jobs=args.jobs, progress=not args.quiet, sandbox=not args.no_sandbox,
                           roster=args.roster, cgroup=not args.no_cgroup)
    except (GradingError, SandboxError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bad = sum(bool(g.errors) for g in grades)
    print(f"{len(grades)} submissions graded -> {args.out}"
          + (f" ({bad} with errors, see above)" if bad else ""))
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--list"]:
        argv = ["list"]
    args = build_parser().parse_args(argv)
    if args.cmd == "list":
        return _list()
    if args.cmd == "release":
        from .release import ReleaseError, build_release

        try:
            dest = build_release(args.dest)
        except ReleaseError as exc:
            print(f"release FAILED: {exc}", file=sys.stderr)
            return 1
        print(f"student release written to {dest}")
        return 0
    if args.cmd == "grade":
        return _grade(args)
    if args.cmd == "points":
        from .cases import load_cases
        from .registry import EXERCISES, points_table

        try:
            cases = load_cases(hidden=True)
        except FileNotFoundError:
            cases = load_cases(hidden=False)
        table = points_table(cases)
        print(f"{'exercise':42s} {'notebook':>8s} {'public':>7s} {'hidden':>7s}")
        for eid, pts in table.items():
            nb = EXERCISES[eid].home if eid in EXERCISES else "?"
            print(f"{eid:42s} {nb:>8s} {pts['public']:7d} {pts['hidden']:7d}")
        tot_p = sum(v["public"] for v in table.values())
        tot_h = sum(v["hidden"] for v in table.values())
        print(f"{'total':42s} {'':8s} {tot_p:7d} {tot_h:7d}")
        return 0
    return 2


def run_command(argv: list[str] | None = None) -> int:
    """:func:`main` as the launcher's command (:func:`admit_course.cli.launch`): a Ctrl-C is
    exit status 130, the grading runs' sandboxes, cgroups and temporary folders closed on the way
    out (their ``with``), and the launcher's one line."""
    from admit_course.cli import EXIT_INTERRUPTED, InterruptWatch

    with InterruptWatch():
        try:
            return main(argv)
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED


if __name__ == "__main__":
    # a Ctrl-C ends every tool within a second, with one line and exit status 130: the tool runs
    # in a child process the launcher waits for (what ``python -m admit_course`` does)
    try:
        from admit_course.cli import exit_now, launch

        code = launch(command=run_command)
    except KeyboardInterrupt:   # Ctrl-C while the package is still being imported
        import os

        print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
        os._exit(130)
    exit_now(code)
