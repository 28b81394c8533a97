"""Grader worker: runs ONE submission's exercise functions on given inputs, in its own process.

Started by :mod:`admit_course.grading.grader` as ``python -E -s -B _worker.py TASKS.json
EXERCISE...`` from a private copy of the course whose ``admit_course/exercises`` holds the
submission's files. It writes one JSON line per event to the file descriptor that was its
stdout (the student's own prints go to stderr):

``{"event": "ready"}``, then per exercise ``{"event": "start", "exercise": id}`` and
``{"event": "result", "exercise": id, "outputs": [[encoded output per input] per case]}``.

It never judges anything: the grader compares the outputs in its own process, so whatever
the student's code patches here (numpy, math, pytest) cannot change a verdict.
"""
import json
import os
import sys


def main(argv):
    tasks_path, exercises = argv[0], argv[1:]
    here = os.path.dirname(os.path.abspath(__file__))
    # protocol channel: a private copy of stdout; student prints go to stderr
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr

    def emit(obj):
        proto.write(json.dumps(obj, allow_nan=True) + "\n")
        proto.flush()

    sys.path.insert(0, here)
    import importlib

    import admit_course

    if not os.path.abspath(admit_course.__file__).startswith(here + os.sep):
        emit({"event": "fatal", "msg": f"admit_course imported from {admit_course.__file__}"})
        return 3
    from admit_course.grading.codec import Raised, decode_inputs, encode

    with open(tasks_path) as fh:
        tasks = json.load(fh)
    emit({"event": "ready"})
    for ex in exercises:
        emit({"event": "start", "exercise": ex})
        module, func = ex.split(".")
        per_case = []
        try:
            mod = importlib.import_module(f"admit_course.exercises.{module}")
            fn = getattr(mod, func)
        except BaseException as exc:  # import error, missing function, SystemExit
            err = encode(Raised.from_exception(exc))
            for case_inputs in tasks[ex]:
                per_case.append([err] * len(case_inputs))
            emit({"event": "result", "exercise": ex, "outputs": per_case,
                  "note": f"import failed: {type(exc).__name__}: {str(exc)[:200]}"})
            continue
        for case_inputs in tasks[ex]:
            outs = []
            for kw in case_inputs:
                try:
                    outs.append(encode(fn(**decode_inputs(kw))))
                except BaseException as exc:
                    if isinstance(exc, KeyboardInterrupt):
                        raise
                    outs.append(encode(Raised.from_exception(exc)))
            per_case.append(outs)
        try:
            emit({"event": "result", "exercise": ex, "outputs": per_case})
        except (TypeError, ValueError) as exc:  # an output json cannot write
            err = encode(Raised(("UnserializableOutput",), str(exc)[:200]))
            emit({"event": "result", "exercise": ex,
                  "outputs": [[err] * len(c) for c in tasks[ex]]})
    emit({"event": "done"})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
