"""Grader worker: runs ONE submission's exercise functions on given inputs, and nothing else.

Started by :mod:`admit_course.grading.grader`, inside the sandbox, as::

    python -I -B _worker.py COURSE SUBMISSION TASKS LIMITS

``COURSE`` holds the grader's copy of the package (the release's, with the package's own
implementations of the exercises stubbed), ``SUBMISSION`` the submission's exercise modules
(read-only), ``TASKS`` the inputs of every case, ``LIMITS`` a JSON object of resource limits,
set before anything else runs.

The grader drives it: it reads one command per line on its stdin, ``{"run": "<exercise>"}``,
and answers each on its stdout with one JSON line ``{"event": "result", "exercise": id,
"outputs": [[encoded output per input] per case]}`` (``{"event": "ready"}`` once, first). The
student's own prints go to stderr; stdin is /dev/null for them. Outputs are capped: one larger
than :data:`OUTPUT_CAP` bytes of JSON is sent as ``{"__oversize__": ...}``.

It never judges anything and keeps no clock: the grader compares the outputs in its own
process and kills this process (the whole sandbox) at its deadlines, whatever it sends.
"""
import json
import os
import sys

OUTPUT_CAP = 2_000_000        # bytes of JSON per output
MESSAGE_CAP = 8_000_000       # bytes of JSON per exercise


def _set_limits(limits):
    import resource

    names = {"as": "RLIMIT_AS", "nproc": "RLIMIT_NPROC", "fsize": "RLIMIT_FSIZE",
             "cpu": "RLIMIT_CPU", "nofile": "RLIMIT_NOFILE", "core": "RLIMIT_CORE"}
    for key, name in names.items():
        value = limits.get(key)
        if value is not None:
            resource.setrlimit(getattr(resource, name), (int(value), int(value)))


def main(argv):
    course, submission, tasks_path, limits = argv[0], argv[1], argv[2], json.loads(argv[3])
    _set_limits(limits)
    # the protocol: private copies of stdin / stdout; the student's code gets /dev/null and stderr
    cmd_fd, out_fd = os.dup(0), os.dup(1)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.dup2(2, 1)
    sys.stdin = open(os.devnull)
    sys.stdout = sys.stderr
    commands = os.fdopen(cmd_fd, "r", encoding="utf-8")

    def emit(obj):
        data = (json.dumps(obj, allow_nan=True) + "\n").encode()
        view = memoryview(data)
        while view:
            n = os.write(out_fd, view)
            view = view[n:]

    sys.path.insert(0, course)
    import admit_course

    if not os.path.abspath(admit_course.__file__).startswith(os.path.abspath(course) + os.sep):
        emit({"event": "fatal", "msg": "admit_course imported from outside the grading copy"})
        return 3
    import importlib

    import admit_course.exercises
    from admit_course.grading.codec import Raised, decode_inputs, encode
    from admit_course.grading.drivers import DRIVERS

    admit_course.exercises.__path__ = [submission]
    with open(tasks_path) as fh:
        tasks = json.load(fh)
    emit({"event": "ready"})
    for line in commands:
        try:
            cmd = json.loads(line)
            ex = cmd["run"]
            cases = tasks[ex]
        except (ValueError, KeyError, TypeError):
            continue
        module, func = ex.split(".")
        note = None
        try:
            mod = importlib.import_module(f"admit_course.exercises.{module}")
            fn = getattr(mod, func)
            failed = None
        except BaseException as exc:  # import error, missing function, SystemExit
            failed = Raised.from_exception(exc)
            note = f"import failed: {failed.types[0]}: {failed.msg[:200]}"
        per_case, size = [], 0
        for case in cases:
            driver = DRIVERS.get(case.get("driver")) if case.get("driver") else None
            outs = []
            for kw in case["calls"]:
                if failed is not None:
                    out = encode(failed)
                else:
                    try:
                        args = decode_inputs(kw)
                        out = encode(driver(fn, **args) if driver else fn(**args))
                    except BaseException as exc:
                        out = encode(Raised.from_exception(exc))
                try:
                    text = json.dumps(out, allow_nan=True)
                except (TypeError, ValueError, RecursionError) as exc:
                    text = json.dumps(encode(Raised(("UnserializableOutput",), str(exc)[:200])))
                if len(text) > OUTPUT_CAP or size + len(text) > MESSAGE_CAP:
                    text = json.dumps({"__oversize__": f"{len(text)} bytes of output"})
                size += len(text)
                outs.append(text)
            per_case.append(outs)
        body = ",".join("[" + ",".join(outs) + "]" for outs in per_case)
        head = {"event": "result", "exercise": ex}
        if note:
            head["note"] = note
        data = json.dumps(head)[:-1] + ', "outputs": [' + body + "]}\n"
        view = memoryview(data.encode())
        while view:
            n = os.write(out_fd, view)
            view = view[n:]
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
