"""Tests of the student release (issue 6): nothing of the instructor's survives; stubs only."""
import importlib.util
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import nbformat
import pytest

from admit_course.grading.registry import EXERCISES
from admit_course.grading.release import (EXCLUDED, HIDDEN_SENTINEL, ReleaseError, build_release,
                                          solution_blocks, stub_source, verify_release)

ROOT = Path(__file__).resolve().parents[1]
MARKERS = ("# BEGIN " + "SOLUTION", "# END " + "SOLUTION")


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("rel") / "release")


def test_release_has_no_solution_no_hidden_test_no_output(release):
    assert verify_release(release) == []
    for rel in EXCLUDED:
        assert not (release / rel).exists(), rel
    assert not list(release.rglob("*hidden*"))
    blocks = [b for p in (ROOT / "admit_course" / "exercises").glob("ex*.py")
              for b in solution_blocks(p.read_text())]
    assert len(blocks) == len(EXERCISES)
    for p in release.rglob("*"):
        if p.is_file() and p.suffix in (".py", ".md", ".ipynb", ".toml", ".txt"):
            text = p.read_text()
            assert not any(line.strip() in MARKERS for line in text.splitlines()), p
            assert HIDDEN_SENTINEL not in text, p
            for b in blocks:
                assert b.strip() not in text, p
    for nb in release.rglob("*.ipynb"):
        for cell in nbformat.read(nb, as_version=4).cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, nb
                if {"exercise", "exercise-check"} & set(cell.metadata.get("tags", [])):
                    assert "raises-exception" in cell.metadata["tags"]


def test_release_keeps_the_public_tests_and_the_check_helper(release):
    assert sorted(p.name for p in (release / "tests" / "exercises").glob("test_ex*.py")) == \
        sorted(p.name for p in (ROOT / "tests" / "exercises").glob("test_ex*.py"))
    assert (release / "admit_course" / "grading" / "check.py").is_file()


def test_every_released_exercise_raises_not_implemented(release):
    for eid, ex in EXERCISES.items():
        path = release / "admit_course" / "exercises" / f"{ex.module}.py"
        spec = importlib.util.spec_from_file_location(f"_rel_{ex.module}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        fn = getattr(mod, ex.function)
        n = fn.__code__.co_argcount
        with pytest.raises(NotImplementedError, match=ex.function):
            fn(*([None] * n))
        # the frozen signature is the instructor's
        inst = importlib.import_module(f"admit_course.exercises.{ex.module}")
        assert fn.__code__.co_varnames[:n] == getattr(inst, ex.function).__code__.co_varnames[:n]


def test_released_public_tests_fail_strictly_with_not_implemented(release):
    env = {"PYTHONPATH": str(release), "ADMIT_EXPECT_STUBS": "1", "PATH": "/usr/bin:/bin",
           "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        "tests/exercises/test_ex02_momentum.py",
                        "tests/exercises/test_ex08_metrics.py"],
                       cwd=release, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:]
    assert "4 xfailed" in r.stdout


def test_stub_source_and_marker_errors():
    src = "def f(x):\n    \"\"\"doc\"\"\"\n    " + MARKERS[0] + "\n    return x\n    " + MARKERS[1] + "\n"
    out = stub_source(src)
    assert "return x" not in out and 'raise NotImplementedError("f: ' in out
    assert stub_source("x = 1\n") == "x = 1\n"
    with pytest.raises(ReleaseError, match="not closed"):
        stub_source("def f():\n    " + MARKERS[0] + "\n    pass\n")
    with pytest.raises(ReleaseError, match="without a beginning"):
        stub_source("def f():\n    " + MARKERS[1] + "\n")
    with pytest.raises(ReleaseError, match="nested"):
        stub_source("    " + MARKERS[0] + "\n    " + MARKERS[0] + "\n")


def _mini_course(tmp_path):
    src = tmp_path / "course"
    (src / "admit_course").mkdir(parents=True)
    shutil.copytree(ROOT / "admit_course" / "exercises", src / "admit_course" / "exercises",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (src / "tests" / "exercises_hidden").mkdir(parents=True)
    (src / "tests" / "exercises_hidden" / "test_x.py").write_text(f'"""{HIDDEN_SENTINEL}"""\n')
    return src


def test_release_fails_loudly_on_leaks(tmp_path):
    src = _mini_course(tmp_path)
    # the hidden folder itself is left out: a clean build
    build_release(tmp_path / "ok", source=src)
    assert not (tmp_path / "ok" / "tests" / "exercises_hidden").exists()
    # a copy of a hidden test elsewhere, and a solution pasted into a doc, are caught
    (src / "docs").mkdir()
    (src / "docs" / "notes.py").write_text(f"# {HIDDEN_SENTINEL}\n")
    block = solution_blocks((src / "admit_course" / "exercises" / "ex03_observer.py").read_text())[0]
    (src / "docs" / "answers.md").write_text("the answer:\n" + block)
    with pytest.raises(ReleaseError) as err:
        build_release(tmp_path / "leak", source=src)
    assert "hidden-test file content in docs/notes.py" in str(err.value)
    assert "solution text of ex03_observer.py in docs/answers.md" in str(err.value)


def test_verify_release_finds_stored_outputs_and_markers(tmp_path):
    src = _mini_course(tmp_path)
    dest = build_release(tmp_path / "rel", source=src)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1", execution_count=1)])
    nb.cells[0].outputs = [nbformat.v4.new_output("execute_result", {"text/plain": "1"},
                                                  execution_count=1)]
    nbformat.write(nb, dest / "x.ipynb")
    (dest / "admit_course" / "exercises" / "ex08_metrics.py").write_text(
        (src / "admit_course" / "exercises" / "ex08_metrics.py").read_text())
    problems = "\n".join(verify_release(dest, src))
    assert "stored output in x.ipynb" in problems
    assert "solution marker in admit_course/exercises/ex08_metrics.py" in problems
    assert "ex08_metrics.py: function error_metrics is not a stub" in problems


def test_release_refuses_bad_destinations(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(ReleaseError, match="not empty"):
        build_release(tmp_path / "full")
    with pytest.raises(ReleaseError, match="outside the course tree"):
        build_release(ROOT / "build" / "release")


def test_cli_release(tmp_path):
    r = subprocess.run([sys.executable, "-m", "admit_course.grading", "release",
                        str(tmp_path / "r")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "student release written" in r.stdout
    r = subprocess.run([sys.executable, "-m", "admit_course.grading", "release",
                        str(tmp_path / "r")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "release FAILED" in r.stderr


def _nb(cells):
    nb = nbformat.v4.new_notebook()
    for src, tags in cells:
        c = nbformat.v4.new_code_cell(src)
        if tags:
            c.metadata["tags"] = tags
        nb.cells.append(c)
    return nb


def test_nbval_plugin_counts_exactly_the_exercise_cells(tmp_path):
    """Release notebooks: exercise cells must raise NotImplementedError; a typo elsewhere fails."""
    ex = ["exercise", "raises-exception"]
    nbformat.write(_nb([("x = 1", None), ("raise NotImplementedError('stub')", ex),
                        ("raise NotImplementedError('stub')", ["exercise-check", "raises-exception"])]),
                   tmp_path / "good.ipynb")
    nbformat.write(_nb([("x = 1", None), ("y = 2  # no error", ex),
                        ("pritn(x)", None)]), tmp_path / "bad.ipynb")
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    r = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "-p", "no:cacheprovider",
                        "-p", "admit_course.grading.nbval_release", "--junitxml", "j.xml",
                        "good.ipynb", "bad.ipynb"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode != 0
    outcome = {}
    for tc in ET.parse(tmp_path / "j.xml").getroot().iter("testcase"):
        kind = "failed" if tc.find("failure") is not None or tc.find("error") is not None else \
            "xfailed" if tc.find("skipped") is not None else "passed"
        outcome[(tc.get("classname"), tc.get("name"))] = kind
    kinds = sorted(outcome.values())
    assert kinds == ["failed", "failed", "passed", "passed", "xfailed", "xfailed"], outcome
    assert "2 of 3 exercise cells failed with NotImplementedError" in r.stdout
