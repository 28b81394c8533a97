import json
import os
import subprocess
import sys
import time

import pytest

from admit_course.cli import main


def test_help_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "admit_course", "--help"], capture_output=True, text=True, check=True).stdout
    for cmd in ("demo", "reproduce", "experiment"):
        assert cmd in out


def test_demo_writes_image_plot_and_metrics(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--duration", "1.5", "--quiet"]) == 0
    for name in ("baxter.png", "tracking.png", "metrics.json", "run.npz", "run.json"):
        assert (tmp_path / name).is_file(), name
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["joints"] == ["e1", "w0"] and max(m["rms_error_rad"]) < 1e-3


def test_unknown_experiment_is_a_clear_error(tmp_path, capsys):
    assert main(["experiment", "no_such_thing", "--out", str(tmp_path)]) == 2
    assert "unknown experiment 'no_such_thing'" in capsys.readouterr().err


def test_experiment_list():
    assert main(["experiment", "--list"]) == 0


def test_missing_config_is_a_clear_error(tmp_path, capsys):
    from admit_course import experiments

    names = list(experiments.available())
    if not names:
        pytest.skip("no experiment registered yet")
    assert main(["experiment", names[0], "--out", str(tmp_path), "--config", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_experiment_without_a_name_says_so(capsys):
    assert main(["experiment"]) == 2
    assert "name an experiment" in capsys.readouterr().err


def test_demo_too_short_is_a_clear_error(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--duration", "0.5", "--quiet"]) == 2
    assert "demo duration (--duration) must be a finite number > 1" in capsys.readouterr().err


# ----------------------------------------------------------------------------- Ctrl-C
def _fake_command(monkeypatch, exc_factory):
    """Register a command ``boom`` whose run raises ``exc_factory()``."""
    import types

    from admit_course import cli

    mod = types.ModuleType("admit_course.commands.boom")
    mod.HELP = "raises"
    mod.add_arguments = lambda p: None

    def run(args):
        raise exc_factory()

    mod.run = run
    monkeypatch.setitem(sys.modules, "admit_course.commands.boom", mod)
    monkeypatch.setitem(cli.COMMANDS, "boom", "boom")


def _numba_wrapped_interrupt():
    """What numba raises when Ctrl-C arrives inside a compiled kernel."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as ki:
        err = SystemError("CPUDispatcher(<function _law_packed at 0x7f>) returned a result with an exception set")
        err.__cause__ = ki
        return err


def _interrupt_turned_into_an_import_error():
    """What numpy's import raises when Ctrl-C arrives inside it: an ``ImportError`` of its own,
    the interrupt not in its chain (here: a real SIGINT to this process, then such an error)."""
    import signal

    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    return ImportError("Importing the numpy C-extensions failed.")


@pytest.mark.parametrize("exc", [KeyboardInterrupt, _numba_wrapped_interrupt, _interrupt_turned_into_an_import_error])
def test_interrupt_is_one_line_and_exit_130(monkeypatch, capsys, exc):
    _fake_command(monkeypatch, exc)
    assert main(["boom"]) == 130
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "interrupted" in err


def test_other_system_errors_are_internal_errors_in_one_line(monkeypatch, capsys):
    _fake_command(monkeypatch, lambda: SystemError("a real bug"))
    assert main(["boom"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("internal error: SystemError: a real bug at test_cli.py:")
    assert "please report it" in err


@pytest.mark.parametrize("exc, code, start", [
    (lambda: KeyError("funnel"), 3, "internal error: KeyError: 'funnel' at test_cli.py:"),
    (lambda: AttributeError("no attribute 'x'"), 3, "internal error: AttributeError: no attribute 'x'"),
    (lambda: AssertionError(), 3, "internal error: AssertionError:  at test_cli.py:"),
    (lambda: MemoryError("Unable to allocate 191. GiB"), 2, "error: out of memory (Unable to allocate 191. GiB)"),
    (lambda: TypeError("forces must be a sequence"), 2, "error: forces must be a sequence"),
    (lambda: ValueError("line one\nline two"), 2, "error: line one line two"),
])
def test_every_failure_is_one_line(monkeypatch, capsys, exc, code, start):
    """Before: a KeyError, a MemoryError or any exception outside a few types ended in a traceback."""
    _fake_command(monkeypatch, exc)
    assert main(["boom"]) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(start), err
    assert ("please report it" in err) == (code == 3)


_LAUNCH = """
import sys, time, types
from admit_course import cli

mod = types.ModuleType("admit_course.commands.hold")
mod.HELP = "holds"
mod.add_arguments = lambda p: None

class Finalized:
    def __del__(self):
        print("ready", flush=True)
        time.sleep(30)          # a Ctrl-C here raises inside a finalizer: Python can only ignore it

def run(args):
    if sys.argv[1] == "c-call":
        print("ready", flush=True)
        sum(range(10 ** 12))    # C code holding the interpreter for minutes, never checking signals
    else:
        Finalized()
        time.sleep(120)
    return 0

mod.run = run
sys.modules["admit_course.commands.hold"] = mod
cli.COMMANDS["hold"] = "hold"
cli.exit_now(cli.launch(["hold"]))
"""


@pytest.mark.parametrize("case", ["c-call", "finalizer"])
def test_ctrl_c_ends_a_command_the_interpreter_cannot_interrupt(tmp_path, case):
    """Before: a Ctrl-C during a C call that holds the interpreter (PyBullet loading meshes for
    seconds) waited for the call to return, and one raised inside a finalizer was printed as
    'Exception ignored' and lost: the command ran on to its end with exit 0."""
    import signal

    proc = subprocess.Popen([sys.executable, "-c", _LAUNCH, case], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip() == "interrupted (Ctrl-C)", err


@pytest.mark.parametrize("delay", [3.0, 9.0])
def test_sigint_exits_130_with_one_line(tmp_path, delay):
    """A real Ctrl-C (SIGINT) during a run, whether in the imports, the compilation or inside a
    compiled kernel of the simulation: exit 130 and one line on stderr, no traceback."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "admit_course", "demo", "--out", str(tmp_path), "--duration", "120",
                             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 130, err
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert not (tmp_path / "metrics.json").exists()


# ----------------------------------------------------------------------------- outputs: checked first, summaries last
def _no_run(*a, **k):
    raise AssertionError("a simulation ran before the output folder was checked")


def _paper_experiments_only(monkeypatch):
    """reproduce over the paper's three experiments (not over others' work in progress)."""
    from admit_course import experiments

    found = {k: v for k, v in experiments.available().items() if k in ("tracking", "admittance", "teleop")}
    monkeypatch.setattr(experiments, "available", lambda: dict(found))


def test_unwritable_out_is_found_before_any_simulation(tmp_path, capsys, monkeypatch):
    """Before: a read-only --out was found only after all the simulations."""
    import admit_course.commands.demo as demo
    from admit_course import experiments

    _paper_experiments_only(monkeypatch)
    monkeypatch.setattr(demo, "run_demo", _no_run)
    for mod in experiments.available().values():
        monkeypatch.setattr(mod, "run", _no_run)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["reproduce", "--out", str(blocker / "results"), "--quiet"]) == 2
    assert "cannot write to the output folder (--out)" in capsys.readouterr().err
    assert main(["experiment", "tracking", "--out", str(blocker / "results"), "--quiet"]) == 2
    assert "cannot write to the output folder (--out)" in capsys.readouterr().err


def test_a_failed_rerun_leaves_no_old_summary(tmp_path, capsys, monkeypatch):
    """Before: an interrupted or failed rerun into an existing folder kept the old summary.json
    and metrics.json beside the new run files."""
    import admit_course.commands.demo as demo
    from admit_course import experiments

    out = tmp_path / "results"
    for rel in ("summary.json", "demo/metrics.json", "tracking/metrics.json"):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text('{"old": true}')

    def demo_ok(folder, progress=True):
        (folder / "metrics.json").write_text('{"new": true}')
        return {"new": True}

    def dies(config, folder, progress=True):
        (folder / "metrics.json").write_text('{"half')   # interrupted while writing
        raise RuntimeError("simulation diverged")

    def ok(config, folder, progress=True):
        (folder / "metrics.json").write_text('{"new": true}')
        return {"new": True}

    _paper_experiments_only(monkeypatch)
    monkeypatch.setattr(demo, "run_demo", demo_ok)
    first, *others = experiments.available()
    monkeypatch.setattr(experiments.available()[first], "run", dies)
    for name in others:   # the parts run side by side: the others end, each with its metrics.json
        monkeypatch.setattr(experiments.available()[name], "run", ok)
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 2
    assert "simulation diverged" in capsys.readouterr().err
    assert not (out / "summary.json").exists() and not (out / first / "metrics.json").exists()
    assert json.loads((out / "demo" / "metrics.json").read_text()) == {"new": True}   # the finished runs'
    for name in others:   # each with the size it ran (its configuration as written, or the main job's)
        written = json.loads((out / name / "metrics.json").read_text())
        assert written.pop("size")["size"] in ("full", "main job") and written == {"new": True}
    # experiment: the same for its metrics.json, and a complete run writes it last, atomically
    (out / "tracking" / "metrics.json").write_text('{"old": true}')
    monkeypatch.setattr(experiments.get("tracking"), "run", dies)
    assert main(["experiment", "tracking", "--out", str(out / "tracking"), "--quiet"]) == 2
    assert not (out / "tracking" / "metrics.json").exists()
    monkeypatch.setattr(experiments.get("tracking"), "run", lambda config, folder, progress=True: {"rms": [1e-3]})
    assert main(["experiment", "tracking", "--out", str(out / "tracking"), "--quiet"]) == 0
    assert json.loads((out / "tracking" / "metrics.json").read_text()) == {"rms": [1e-3], "size": {"size": "full"}}


@pytest.mark.parametrize("argv, match", [
    (["experiment", "tracking", "--out", ""], r"^error: python -m admit_course experiment: argument --out: must name a folder, "
                                             r"got an empty string \(see python -m admit_course experiment --help\)$"),
    (["demo", "--out", "", "--duration", "2"], r"argument --out: must name a folder"),
    (["reproduce", "--out", " "], r"argument --out: must name a folder"),
    (["demo", "--out", "x", "--duration", "abc"], r"^error: python -m admit_course demo: argument --duration: invalid float "
                                                  r"value: 'abc' \(see python -m admit_course demo --help\)$"),
    (["nope"], r"^error: python -m admit_course: argument COMMAND: invalid choice: 'nope'"),
])
def test_command_line_mistakes_are_one_line(argv, match, capsys):
    """An argument error is one line on stderr and exit 2 (an empty --out would mean the current folder)."""
    with pytest.raises(SystemExit) as ex:
        main(argv)
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and __import__("re").search(match, err[0]), err


def test_a_refused_demo_rerun_leaves_the_previous_run_whole(tmp_path, capsys):
    """A rerun refused before it starts touches nothing: the previous run's five files stay, one set."""
    assert main(["demo", "--out", str(tmp_path), "--duration", "1.1", "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert main(["demo", "--out", str(tmp_path), "--duration", "1e12", "--quiet"]) == 2
    assert "demo duration (--duration) must be at most 3600 s" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert json.loads((tmp_path / "metrics.json").read_text())["duration_s"] == pytest.approx(1.1)


def test_interrupt_while_the_commands_are_imported_is_one_line(monkeypatch, capsys):
    """Ctrl-C while the commands' modules load (numba, matplotlib, PyBullet: about a second)."""
    import importlib

    real = importlib.import_module

    def interrupted(name, *a, **k):
        if name.startswith("admit_course.commands."):
            raise KeyboardInterrupt
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", interrupted)
    assert main(["demo", "--out", "x"]) == 130
    err = capsys.readouterr().err.strip()
    assert err == "interrupted (Ctrl-C)"


def test_an_error_while_an_experiment_runs_names_the_configuration(monkeypatch, tmp_path, capsys):
    """A value that fails only once the runs start (a posture outside the limits, a diverging
    push) is reported with the configuration file it came from, and leaves no metrics.json."""
    from admit_course import experiments

    mod = experiments.get("tracking")

    def run(config, out, progress=True, **kw):
        raise ValueError("reset: q['e1'] = 5.0 is outside the joint limits")

    monkeypatch.setattr(mod, "run", run)
    cfg = tmp_path / "mine.toml"
    cfg.write_text(experiments.config_path("tracking").read_text())
    assert main(["experiment", "tracking", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {cfg}: experiment 'tracking' stopped: reset: q['e1'] = 5.0 is outside the joint limits"
    assert not (tmp_path / "o" / "metrics.json").exists()


# ----------------------------------------------------------------------------- everything checked before anything is touched
@pytest.mark.parametrize("duration", ["inf", "nan", "1e300", "1e5", "0.5"])
def test_a_bad_demo_duration_touches_no_file(tmp_path, capsys, duration):
    """Before: demo --duration inf failed only after D/metrics.json was removed and D/baxter.png
    rewritten."""
    out = tmp_path / "D"
    out.mkdir()
    for name in ("metrics.json", "baxter.png"):
        (out / name).write_text(f"previous {name}")
    assert main(["demo", "--out", str(out), "--duration", duration, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--duration" in err[0], err
    assert sorted(p.name for p in out.iterdir()) == ["baxter.png", "metrics.json"]
    assert all((out / n).read_text() == f"previous {n}" for n in ("metrics.json", "baxter.png"))


def test_demo_outputs_are_one_set(tmp_path, monkeypatch):
    """A demo that fails after its simulation leaves the previous run's five files, not a new
    image beside old metrics."""
    import admit_course.commands.demo as demo

    out = tmp_path / "D"
    out.mkdir()
    for name in demo.OUTPUTS:
        (out / name).write_text("previous")

    def broken(*a, **k):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(demo, "tracking_figure", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        demo.run_demo(out, duration=1.2, progress=False)
    assert sorted(p.name for p in out.iterdir()) == sorted(demo.OUTPUTS)
    assert all((out / n).read_text() == "previous" for n in demo.OUTPUTS)


@pytest.mark.parametrize("jobs", ["-3", "0", "x", "1.5"])
def test_book_jobs_are_checked_before_anything_is_staged(tmp_path, capsys, jobs):
    """Before: a bad --jobs was found by Sphinx, after the chapters were staged."""
    with pytest.raises(SystemExit) as exc:
        main(["book", "--out", str(tmp_path / "b"), "--jobs", jobs])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--jobs" in err and "whole number >= 1 or 'auto'" in err
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("runs", ["0", "-5", "1000000"])
def test_experiment_runs_are_checked_before_anything_is_touched(tmp_path, capsys, monkeypatch, runs):
    from admit_course import experiments

    monkeypatch.setattr(experiments.get("robustness"), "run", lambda *a, **k: pytest.fail("the experiment ran"))
    (tmp_path / "metrics.json").write_text("previous")
    assert main(["experiment", "robustness", "--out", str(tmp_path), "--runs", runs]) == 2
    assert "--runs must be a whole number from 1 to 100,000" in capsys.readouterr().err
    assert (tmp_path / "metrics.json").read_text() == "previous"


_IMPORT_INTERRUPTED = """
import builtins, sys
_import = builtins.__import__
def interrupted(name, globals=None, locals=None, fromlist=(), level=0):
    if (name, tuple(fromlist or ())) in (("admit_course", ("cache",)), ("check", ("ExerciseCheckFailed", "check"))):
        raise KeyboardInterrupt          # a Ctrl-C inside this import
    return _import(name, globals, locals, fromlist, level)
builtins.__import__ = interrupted
if sys.argv[1] == "start":
    sys.argv = ["-m"]                    # what sys.argv holds while `python -m` imports the package
    import {module}
else:
    try:
        import {module}
    except KeyboardInterrupt:
        print("the caller's KeyboardInterrupt")
"""


@pytest.mark.parametrize("module", ["admit_course", "admit_course.grading"])
def test_a_ctrl_c_in_the_package_import(module):
    """``python -m admit_course`` / ``admit_course.grading`` starting: one line, 130; a library
    user's import: the KeyboardInterrupt is theirs."""
    code = _IMPORT_INTERRUPTED.format(module=module)
    start = subprocess.run([sys.executable, "-c", code, "start"], capture_output=True, text=True, timeout=120)
    assert (start.returncode, start.stderr.strip(), start.stdout) == (130, "interrupted (Ctrl-C)", "")
    user = subprocess.run([sys.executable, "-c", code, "library"], capture_output=True, text=True, timeout=120)
    assert (user.returncode, user.stdout.strip(), user.stderr) == (0, "the caller's KeyboardInterrupt", "")
