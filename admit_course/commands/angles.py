"""``python -m admit_course angles INPUT --out OUT.csv [--arm right|left] [--rate HZ]``.

Runs the teleoperation front end (:func:`admit_course.teleop.pipeline.teleop_trajectory`) on a skeleton
recording (any format of :mod:`admit_course.teleop.skeleton`) and writes a CSV with a header line:
``t`` (s), the seven human angles by name (rad), the seven Baxter targets ``s0 ... w2`` (rad),
then their velocities (``<name>_vel``, rad/s), at ``--rate`` Hz. ``--missing`` and ``--causal``
choose the conditioning (:mod:`admit_course.teleop.conditioning`), ``--report`` writes the front end's
report (gaps bridged, clipping, bounds) as JSON. A file that cannot be read exits with status 2
and one line naming the file, the line/frame and the joint.

A gap in the recording longer than ``--max-gap`` (default 0.2 s) is refused, naming the frame
and its time, unless ``--gaps hold`` holds the targets across it (said in the summary line and
the report); an arm untracked over the first or last ``--max-gap`` seconds or more is refused the
same way, unless ``--ends trim`` cuts the recording to where it is tracked (the kept range said in
the summary line and the report's ``conditioning.trimmed``); a joint that jumps faster than a human joint moves (10 m/s) is removed, bridged and
counted; timestamps in the wrong unit are refused (``--time-unit`` reads them in another; an
explicit unit that gives an implausible number of rows is named as the cause). A ``--rate``
that gives fewer than two rows over the recording, or a rate above 1 MHz, is refused; the last row is the
last step of the ``--rate`` grid at or before the recording's last frame; ``t`` is written with enough
decimals for the rate (at least 6) that no two rows share a time.
``--out`` and ``--report`` must be regular files or new names: a device, FIFO or socket (``/dev/null``,
``/dev/stdout``) is refused. Both files are one set, written atomically (temporary files in the same
folder, renamed once both are complete): an interrupted or failed run (a full disk) leaves the
previous pair or none, never a truncated file or a new table beside an old report; a folder that
cannot be written is found before the recording is processed.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

HELP = "Kinect skeleton recording -> human arm angles and Baxter joint targets (CSV)"
#: largest output the command writes (rows): 10 million rows of 29 columns is about 2 GB in memory
MAX_ROWS = 10_000_000
#: highest --rate, Hz: a thousand times the controller's 1 kHz (the times are written with enough
#: decimals that every row's time differs from the one before: :func:`time_decimals`)
MAX_RATE = 1e6


def time_decimals(rate: float) -> int:
    """Decimals of the ``t`` column at ``rate`` Hz: 6 (a microsecond) or enough that one step
    ``1 / rate`` shows as at least 100 units of the last digit, so consecutive times differ."""
    return max(6, math.ceil(math.log10(rate)) + 2)


def _write_table(fh, data: np.ndarray, rate: float) -> None:
    fmt = [f"%.{time_decimals(rate)}f"] + ["%.6f"] * (data.shape[1] - 1)
    np.savetxt(fh, data, delimiter=",", header=",".join(columns()), comments="", fmt=fmt)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", type=Path, help="skeleton recording (Kinect CSV, NTU .skeleton, or data/recordings format)")
    parser.add_argument("--out", type=Path, required=True, help="output CSV path")
    parser.add_argument("--arm", choices=("right", "left"), default="right", help="Baxter arm (and operator arm); default right")
    parser.add_argument("--rate", type=float, default=100.0, help="output rate in Hz (default 100)")
    parser.add_argument("--format", dest="fmt", choices=("kinect_csv", "ntu", "admit"), default=None,
                        help="input format (default: detected)")
    parser.add_argument("--missing", choices=("interpolate", "hold", "drop"), default="interpolate",
                        help="how invalid angles (untracked joints, degenerate geometry) are bridged")
    parser.add_argument("--causal", action="store_true", help="causal Kalman filter instead of the RTS smoother")
    parser.add_argument("--report", type=Path, default=None, help="also write the front end's report (JSON)")
    parser.add_argument("--gaps", choices=("refuse", "hold"), default="refuse",
                        help="a gap longer than --max-gap: refuse (default) or hold the targets across it")
    parser.add_argument("--ends", choices=("refuse", "trim"), default="refuse",
                        help="an arm untracked over the recording's first or last --max-gap seconds or more: refuse "
                             "(default) or trim the recording to where it is tracked (the range is reported)")
    parser.add_argument("--max-gap", type=float, default=None,
                        help="longest gap in s that is bridged (default 0.2 = 6 frame periods at 30 Hz)")
    parser.add_argument("--time-unit", choices=("s", "ms", "us", "tick", "ns"), default=None,
                        help="unit of the file's timestamps (default the format's: ticks for the Kinect CSV, s for "
                             "data/recordings; checked against the Kinect's 30 Hz)")


def columns() -> list[str]:
    from admit_course.teleop.geometry import ANGLE_NAMES
    from admit_course.robot.urdf import ARM_JOINTS

    names = list(ANGLE_NAMES) + list(ARM_JOINTS)
    return ["t"] + names + [f"{n}_vel" for n in names]


def _check_out(path: Path, option: str, input_path: Path) -> None:
    from admit_course.atomic import check_target, check_writable

    if path.resolve() == input_path.resolve():
        raise ValueError(f"{option} {path} is the input file; choose another path")
    if path.is_dir():
        raise ValueError(f"{option} {path} is a folder; name the file to write")
    check_target(path, option)     # a device, FIFO or socket (/dev/null, /dev/stdout) is never replaced
    check_writable(path.parent, f"folder of {option}")


def _unit_cause(rec, args, consequence: str) -> ValueError | None:
    """With ``--time-unit`` given: the error naming it as the cause of ``consequence`` if the
    recording read in that unit has no Kinect frame rate (``None`` otherwise)."""
    from admit_course.teleop.skeleton import frame_rate_problem

    if args.time_unit is None:
        return None
    found = frame_rate_problem(rec.t, args.time_unit)
    if found is None:
        return None
    what, unit = found
    fix = f"pass --time-unit {unit}" if unit is not None else "check the file's timestamps"
    return ValueError(f"{args.input}: --time-unit {args.time_unit}: {what}; in that unit {consequence}; {fix}")


def _check_rows(rec, args) -> None:
    """``--rate`` must give 2 to :data:`MAX_ROWS` rows over the recording; when it does not and
    ``--time-unit`` was given, a unit that gives no Kinect frame rate is named as the cause."""
    from admit_course.teleop.conditioning import grid_size

    duration = float(rec.t[-1] - rec.t[0])
    if duration == 0:
        raise ValueError(f"{args.input}: the recording has {len(rec)} frame; at least 2 are needed")
    rows = grid_size(duration, args.rate)
    if 2 <= rows <= MAX_ROWS:
        return
    cause = _unit_cause(rec, args, f"the recording lasts {duration:.3g} s and --rate {args.rate:g} Hz would give "
                                   f"{rows:.3g} rows")
    if cause is not None:
        raise cause
    if rows < 2:
        raise ValueError(f"{args.input}: --rate {args.rate:g} Hz gives {rows} row over the recording's "
                         f"{duration:.6g} s; at least 2 are needed: --rate >= {1.0 / duration:.6g} Hz")
    raise ValueError(f"{args.input}: --rate {args.rate:g} Hz gives {rows:.3g} rows for {duration:.1f} s; "
                     f"at most {MAX_ROWS:,} (lower the rate)")


def run(args) -> int:
    from admit_course.atomic import OutputSet
    from admit_course.teleop.conditioning import MAX_GAP, GapError
    from admit_course.teleop.skeleton import TimeUnitError, detect_format, load_recording
    from admit_course.teleop.pipeline import teleop_trajectory

    if not (np.isfinite(args.rate) and 0 < args.rate <= MAX_RATE):
        raise ValueError(f"--rate must be a positive number of Hz, at most {MAX_RATE:g} (a thousand times the "
                         f"controller's 1 kHz), got {args.rate:g}")
    max_gap = MAX_GAP if args.max_gap is None else args.max_gap
    if not (np.isfinite(max_gap) and max_gap > 0):
        raise ValueError(f"--max-gap must be a positive number of seconds, got {max_gap}")
    _check_out(args.out, "--out", args.input)
    if args.report is not None:
        _check_out(args.report, "--report", args.input)
        if args.report.resolve() == args.out.resolve():
            raise ValueError(f"--report {args.report} is the --out file; choose another path")
    if args.time_unit is not None and (args.fmt or detect_format(args.input)) == "ntu":
        raise ValueError(f"{args.input}: an NTU .skeleton file has no timestamps (frames are 1/30 s apart): "
                         f"--time-unit {args.time_unit} does not apply")
    try:
        rec = load_recording(args.input, args.fmt, time_unit=args.time_unit)
    except TimeUnitError as exc:    # the loader names the unit; this command's way to pass it
        if exc.unit is None:
            raise
        raise TimeUnitError(f"{exc}; pass --time-unit {exc.unit}", exc.unit) from None
    _check_rows(rec, args)
    try:
        traj = teleop_trajectory(rec, arm=args.arm, rate=args.rate, missing=args.missing, smoother=not args.causal,
                                 max_gap=max_gap, gaps=args.gaps, ends=args.ends)
    except GapError as exc:
        cause = _unit_cause(rec, args, f"the recording has a gap longer than --max-gap {max_gap:g} s")
        if cause is not None:
            raise cause from None
        if "untracked start" in str(exc) or "untracked end" in str(exc):
            raise GapError(str(exc).replace("ends='trim' cuts", "--ends trim cuts")
                           + "; --max-gap S bridges spans up to S seconds") from None
        raise GapError(f"{exc}; --gaps hold holds the targets across it, --max-gap S bridges gaps up to S "
                       f"seconds") from None
    data = np.column_stack([traj.t, traj.human, traj.q, traj.human_d, traj.qd])
    r = traj.report
    report_text = json.dumps(r, indent=1) if args.report is not None else None   # serialised before any file
    # the table and its report are one set: both replaced, or neither (never a new table beside an old report)
    with OutputSet([args.out] + ([args.report] if args.report is not None else []), what="output file") as atomic_set:
        with atomic_set.open(args.out, "w") as fh:
            _write_table(fh, data, args.rate)
        if report_text is not None:
            atomic_set.write_text(args.report, report_text)
    held = (f"; {r['n_gaps_held']} gap(s) longer than {max_gap:g} s: targets HELD across them (not continuous; "
            f"see the report's 'gaps')" if r["n_gaps_held"] else "")
    jumps = r["jumps"]["n_rejected"]
    jumped = (f"; {jumps} joint sample(s) faster than {r['jumps']['max_speed_m_s']:g} m/s removed as outliers"
              if jumps else "")
    cut = r["conditioning"].get("trimmed")
    trimmed = (f"; untracked ends TRIMMED: kept t = {cut['t_start']:.3f} to {cut['t_end']:.3f} s (frames "
               f"{cut['frames'][0]} to {cut['frames'][1]}; {cut['cut_start_s']:.3f} s cut at the start, "
               f"{cut['cut_end_s']:.3f} s at the end)" if cut else "")
    print(f"{args.input}: {r['frames']} frames, {r['duration']:.2f} s -> {args.out} "
          f"({len(traj.t)} rows at {args.rate:g} Hz); {r['clip_summary']}; "
          f"{r['n_issues']} invalid angle samples bridged{jumped}{held}{trimmed}")
    return 0
