"""Tests of the student release: nothing of the instructor's survives; stubs only; the package's
own implementations of the exercises stubbed (in the release where that is safe, in the grader's
copy everywhere)."""
import importlib.util
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import nbformat
import pytest

from admit_course.grading.registry import (ALL_EXERCISES, EXERCISES, PACKAGE_REFERENCES,
                                           RELEASE_STUBS)
from admit_course.grading.release import (EXCLUDED, HIDDEN_SENTINEL, STUB_TAG, ReleaseError,
                                          build_grading_package, build_release, solution_blocks,
                                          stub_calls, stub_function, stub_source, verify_release)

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
    assert len(blocks) == len(ALL_EXERCISES)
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
    # one process (-n 0): two pytest-xdist workers for four tests start more than they run
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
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
    """Release notebooks: exercise cells (and cells calling a stubbed package function) must raise
    NotImplementedError; a typo elsewhere fails."""
    ex = ["exercise", "raises-exception"]
    nbformat.write(_nb([("x = 1", None), ("raise NotImplementedError('f: your solution goes here')", ex),
                        ("raise NotImplementedError('ex: 2 test(s) call an unimplemented stub')",
                         ["exercise-check", "raises-exception"]),
                        ("raise NotImplementedError('m.f is the course\\'s own implementation of exercise e')",
                         ["calls-stub", "raises-exception"])]),
                   tmp_path / "good.ipynb")
    nbformat.write(_nb([("x = 1", None), ("y = 2  # no error", ex),
                        ("raise NotImplementedError('some other reason')", ex),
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
    assert kinds == ["failed", "failed", "failed", "passed", "passed", "xfailed", "xfailed", "xfailed"], outcome
    assert "3 of 5 exercise cells failed with NotImplementedError" in r.stdout


# ----------------------------------------------------------------------------- package references
def _load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: graded exercises the package implements too, because the course itself runs on it (none: the
#: corrected observer step and eq. (40)'s step are ungraded warm-ups)
SHIPPED_EQUIVALENTS: dict[str, str] = {}


def test_release_runs_the_package_whole(release):
    """No graded exercise is a package function the release must stub: the geometry works."""
    assert RELEASE_STUBS == ()
    env = {"PYTHONPATH": str(release), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"}
    code = ("import numpy as np\n"
            "from admit_course.teleop import geometry\n"
            "assert abs(geometry.vector_angle(np.eye(3)[0], np.eye(3)[1]) - np.pi / 2) < 1e-12\n"
            "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=release, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr[-2000:]


def _normalised(text: str) -> str:
    return " ".join(text.split())


def test_release_holds_no_graded_reference_implementation(release):
    """A grep of the release for each graded exercise's reference implementation (its solution
    block, whitespace-normalised, and each of its lines longer than 40 characters that is not an
    import) finds nothing; and a graded exercise has no package equivalent beyond
    :data:`SHIPPED_EQUIVALENTS` (whose package code a student can read: left out of the grep)."""
    texts = {p: _normalised(p.read_text(errors="replace")) for p in release.rglob("*")
             if p.is_file() and p.suffix in (".py", ".md", ".ipynb", ".txt", ".toml", ".json")}
    found = []
    for eid, ex in EXERCISES.items():
        src = (ROOT / "admit_course" / "exercises" / f"{ex.module}.py").read_text()
        tree = __import__("ast").parse(src)
        fn = next(n for n in tree.body if getattr(n, "name", None) == ex.function)
        body = "".join(src.splitlines(keepends=True)[fn.lineno - 1:])     # its block is the next one
        block = solution_blocks(body[:body.index(MARKERS[1]) + len(MARKERS[1])] + "\n")[0]
        needles = [_normalised(block)] + [_normalised(l) for l in block.splitlines()
                                          if len(l.strip()) > 40
                                          and not l.strip().startswith(("#", "import ", "from "))]
        if eid in SHIPPED_EQUIVALENTS:      # its equivalent ships by design
            continue
        for path, text in texts.items():
            for n in needles:
                if n and n in text:
                    found.append(f"{eid}: {path.relative_to(release)} holds {n[:60]!r}")
        refs = PACKAGE_REFERENCES.get(eid, ())
        assert not refs or refs[0] == SHIPPED_EQUIVALENTS.get(eid), (eid, refs)
    assert found == []


def test_release_stubs_are_called_by_nothing_else_in_the_package():
    """A release stub must not break the course: no other package code may call it."""
    import ast

    names = {ref.split(":")[1] for ref in RELEASE_STUBS}
    callers = []
    for p in (ROOT / "admit_course").rglob("*.py"):
        rel = p.relative_to(ROOT / "admit_course")
        if rel.parts[0] in ("exercises", "grading"):
            continue
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
                if name in names:
                    callers.append(f"{rel}:{node.lineno} calls {name}")
            if isinstance(node, ast.ImportFrom) and any(a.name in names for a in node.names) \
                    and not str(rel).startswith("teleop/geometry"):
                callers.append(f"{rel}:{node.lineno} imports {[a.name for a in node.names if a.name in names]}")
    assert callers == []


def test_release_tags_the_cells_that_call_a_stub(release):
    tagged = {}
    for nb in sorted((release / "notebooks").glob("*.ipynb")):
        for i, cell in enumerate(nbformat.read(nb, as_version=4).cells):
            tags = cell.metadata.get("tags", [])
            if STUB_TAG in tags:
                assert "raises-exception" in tags and "exercise" not in tags
                tagged.setdefault(nb.name, []).append(i)
    assert tagged == {}, tagged        # nothing is stubbed in the release (RELEASE_STUBS is empty)
    stubs = ("admit_course.teleop.geometry:vector_angle", "admit_course.teleop.geometry:plane_angle",
             "admit_course.teleop.geometry:wrist_k")
    srcs = ["from admit_course.teleop.geometry import vector_angle as va\nx = 1",
            "y = va([1, 0, 0], [0, 1, 0])", "import admit_course.teleop.geometry as g\ng.plane_angle(a, b, c)",
            "from admit_course.teleop import geometry\ngeometry.wrist_k(a, b, c)", "geometry._plane_angle(a, b, c, 0)",
            "vector_angle = 3\nprint(vector_angle)"]
    assert stub_calls(srcs, stubs) == [False, True, True, True, False, False]


def test_stub_function_keeps_signature_and_docstring():
    src = ("class A:\n    def m(self, x):\n        \"\"\"doc\"\"\"\n        return x\n\n\n"
           "def f(a,\n      b=2):\n    # comment\n    return a + b\n")
    out = stub_function(stub_function(src, "A.m", "no"), "f", "nope")
    ns = {}
    exec(out, ns)
    with pytest.raises(NotImplementedError, match="no"):
        ns["A"]().m(1)
    with pytest.raises(NotImplementedError, match="nope"):
        ns["f"](1)
    assert '"""doc"""' in out and "return" not in out
    with pytest.raises(ReleaseError, match="no function g"):
        stub_function(src, "g", "x")


def test_grading_package_stubs_every_reference(tmp_path):
    dest = build_grading_package(tmp_path / "g")
    assert not (dest / "tests").exists() and not (dest / "notebooks").exists()
    code = ("import importlib, sys\n"
            "from admit_course.grading.guard import resolve\n"
            f"refs = {sorted({r for rs in PACKAGE_REFERENCES.values() for r in rs})!r}\n"
            "bad = []\n"
            "for ref in refs:\n"
            "    fn = resolve(ref)\n"
            "    try:\n"
            "        fn(*([None] * fn.__code__.co_argcount))\n"
            "        bad.append(ref)\n"
            "    except NotImplementedError:\n"
            "        pass\n"
            "    except Exception as exc:\n"
            "        bad.append(f'{ref}: {exc!r}')\n"
            "print(bad)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=dest, capture_output=True, text=True,
                       env={"PYTHONPATH": str(dest), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
                       timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "[]", (r.stdout, r.stderr[-2000:])
    for eid, ex in EXERCISES.items():
        mod = _load(dest / "admit_course" / "exercises" / f"{ex.module}.py", f"_g_{ex.module}")
        fn = getattr(mod, ex.function)
        with pytest.raises(NotImplementedError):
            fn(*([None] * fn.__code__.co_argcount))
