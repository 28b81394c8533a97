"""Grader worker: runs ONE submission's exercise functions on the inputs it is given, one case
at a time, and nothing else.

Started by :mod:`admit_course.grading.grader`, inside the sandbox, as::

    python -I -B _worker.py COURSE HOME LIMITS

``COURSE`` holds the grader's copy of the package (the release's, with the package's own
implementations of the exercises stubbed), ``HOME`` a private writable folder, ``LIMITS`` a
JSON object of resource limits, set before anything else runs.

Nothing of the grader's is on disk for it: the grader sends, on its stdin, one JSON line
``{"files": {name: base64}}`` (the submission's exercise modules, written into
``HOME/submission``), then one line per case, ``{"run": "<exercise>", "case": id,
"calls": [encoded keyword arguments per call]}``. A closed-loop case (``"driver"``) answers
each call with the trace of its step calls' outputs; the grader replays it through its own copy
of the driver and calls the step again, in one request, at steps it picks at random. It answers each on its stdout with one JSON
line ``{"event": "result", "case": id, "outputs": [encoded output per call]}`` (``{"event": "ready"}``
once, first). A case's inputs reach the sandbox only when that case is asked for. The
student's own prints go to stderr; stdin is /dev/null for them. Outputs are capped: one larger
than :data:`OUTPUT_CAP` bytes of JSON is sent as ``{"__oversize__": ...}``.

It never judges anything and keeps no clock: the grader reduces each reply to numbers and
arrays (:func:`~admit_course.grading.codec.data_only`), compares them in its own process and
kills this process (the whole sandbox) at its deadlines, whatever it sends.
"""
import base64
import json
import os
import sys

OUTPUT_CAP = 2_000_000        # bytes of JSON per output
MESSAGE_CAP = 8_000_000       # bytes of JSON per case


def _set_limits(limits):
    import resource

    names = {"as": "RLIMIT_AS", "nproc": "RLIMIT_NPROC", "fsize": "RLIMIT_FSIZE",
             "cpu": "RLIMIT_CPU", "nofile": "RLIMIT_NOFILE", "core": "RLIMIT_CORE"}
    for key, name in names.items():
        value = limits.get(key)
        if value is not None:
            resource.setrlimit(getattr(resource, name), (int(value), int(value)))


def _trace(driver, fn, args, encode, Raised):
    """The outputs of the step calls of one closed-loop run, ``[encoded output, ...]`` (an
    encoded exception last where the step raised): the grader replays them through its own
    copy of the driver, which makes the inputs, and calls the step again at random steps
    with its own inputs to check them; neither the inputs nor the driver's result are sent."""
    trace = []

    def step(**kw):
        try:
            out = fn(**kw)
        except BaseException as exc:
            trace.append(encode(Raised.from_exception(exc)))
            raise
        trace.append(encode(out))
        return out

    try:
        driver(step, **args)
    except BaseException:
        pass
    return trace


def main(argv):
    course, home, limits = argv[0], argv[1], json.loads(argv[2])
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
        emit({"event": "fatal"})
        return 3
    import importlib

    import admit_course.exercises
    from admit_course.grading.codec import Raised, decode_inputs, encode
    from admit_course.grading.drivers import DRIVERS

    files = json.loads(commands.readline())["files"]
    submission = os.path.join(home, "submission")
    os.makedirs(submission, exist_ok=True)
    for name, data in files.items():
        if os.sep in name or not name.endswith(".py"):
            continue
        with open(os.path.join(submission, name), "wb") as fh:
            fh.write(base64.b64decode(data))
    admit_course.exercises.__path__ = [submission]
    emit({"event": "ready"})
    functions = {}
    for line in commands:
        try:
            case = json.loads(line)
            ex = case["run"]
            calls = case["calls"]
            module, func = ex.split(".")
        except (ValueError, KeyError, TypeError, AttributeError):
            continue
        if ex not in functions:
            try:
                mod = importlib.import_module(f"admit_course.exercises.{module}")
                functions[ex] = (getattr(mod, func), None)
            except BaseException as exc:  # import error, missing function, SystemExit
                functions[ex] = (None, Raised.from_exception(exc))
        fn, failed = functions[ex]
        driver = DRIVERS.get(case.get("driver")) if case.get("driver") else None
        outs, size = [], 0
        for kw in calls:
            if failed is not None:
                out = encode(failed)
            elif driver is not None:
                out = {"__trace__": _trace(driver, fn, decode_inputs(kw), encode, Raised)}
            else:
                try:
                    args = decode_inputs(kw)
                    out = encode(fn(**args))
                except BaseException as exc:
                    out = encode(Raised.from_exception(exc))
            try:
                text = json.dumps(out, allow_nan=True)
            except (TypeError, ValueError, RecursionError):
                text = json.dumps(encode(Raised(("UnserializableOutput",), "")))
            if len(text) > OUTPUT_CAP or size + len(text) > MESSAGE_CAP:
                text = json.dumps({"__oversize__": f"{len(text)} bytes of output"})
            size += len(text)
            outs.append(text)
        reply = {"event": "result", "case": str(case.get("case"))}
        if failed is not None and failed.types:
            reply["import_failed"] = failed.types[0]     # a type name; the grader checks it
        head = json.dumps(reply)[:-1]
        data = head + ', "outputs": [' + ",".join(outs) + "]}\n"
        view = memoryview(data.encode())
        while view:
            n = os.write(out_fd, view)
            view = view[n:]
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
