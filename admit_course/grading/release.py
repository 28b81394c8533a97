"""The student release: the course with every solution replaced by a stub.

``build_release(dest)`` copies the instructor tree (the working tree, without ``.git``,
caches and build products) to ``dest`` and

- replaces each block between the solution markers in ``admit_course/exercises/*.py`` by
  ``raise NotImplementedError(...)`` (:func:`stub_source`);
- replaces the body of the package's own implementation of an exercise, for those in
  :data:`~admit_course.grading.registry.RELEASE_STUBS`, by a ``raise NotImplementedError``
  naming the exercise (:func:`stub_function`), so that calling it earns nothing;
- leaves out the instructor-only files (:data:`EXCLUDED`: hidden tests, the grading and release
  tests, the CI release check);
- strips every notebook's stored outputs and execution counts, and tags the exercise cells
  (tags ``exercise`` / ``exercise-check``) ``raises-exception``; a cell elsewhere that calls a
  stubbed package function gets the tag ``calls-stub`` (and ``raises-exception``): nbval counts
  exactly those cells as expected failures (:mod:`.nbval_release`);

then :func:`verify_release` fails loudly (:class:`ReleaseError`) if any solution text, solution
marker, hidden test, stored output or unstubbed reference survived.

``build_grading_package(dest)`` builds the grader's copy of the package (the sandbox's
``/course``): the release's ``admit_course`` with *every* reference of
:data:`~admit_course.grading.registry.PACKAGE_REFERENCES` stubbed — nothing else of the package
runs in the sandbox, so nothing there needs them.
"""
from __future__ import annotations

import ast
import json
import os
import re
import shutil
from pathlib import Path

__all__ = ["ReleaseError", "stub_source", "stub_function", "solution_blocks", "build_release",
           "build_grading_package", "verify_release", "EXCLUDED", "EXERCISE_TAGS", "STUB_TAG"]

# markers built by concatenation so that this file holds no marker line itself
_BEGIN = "# BEGIN " + "SOLUTION"
_END = "# END " + "SOLUTION"
_MARKER = re.compile(r"^[ \t]*#[ \t]*(BEGIN|END)[ \t]+SOLUTION[ \t]*$", re.MULTILINE)
#: a token every hidden test file carries, so a stray copy is found anywhere
HIDDEN_SENTINEL = "INSTRUCTOR" + "-ONLY-HIDDEN-TESTS"

#: instructor-only paths (relative to the repository root), left out of the release
EXCLUDED = (
    "tests/exercises_hidden",
    "tests/submissions",
    "benchmarks/grading_speed.py",
    "tests/test_grading.py",
    "tests/test_release.py",
    ".ci/release_check",
)
_IGNORE = ("__pycache__", "*.pyc", ".git", "*.egg-info", ".ipynb_checkpoints", ".hypothesis",
           ".pytest_cache")
#: build products and environments, left out at the top level only
_IGNORE_TOP = ("results", "build", "dist", "venv", ".venv")
#: notebook cell tags of the exercise cells (set by tools/append_exercises.py)
EXERCISE_TAGS = ("exercise", "exercise-check")
#: tag the release gives a cell (not an exercise cell) that calls a stubbed package function
STUB_TAG = "calls-stub"
_TEXT_SUFFIXES = {".py", ".md", ".txt", ".toml", ".ipynb", ".json", ".cfg", ".ini", ".csv",
                  ".yml", ".yaml", ".sh", ".rst", ""}


class ReleaseError(RuntimeError):
    """The release would leak instructor material (or could not be built)."""


def solution_blocks(text: str) -> list[str]:
    """The solution blocks of a module's source (text between the markers)."""
    lines = text.splitlines(keepends=True)
    blocks, cur = [], None
    for i, line in enumerate(lines, 1):
        s = line.strip()
        if s == _BEGIN:
            if cur is not None:
                raise ReleaseError(f"line {i}: nested solution marker")
            cur = []
        elif s == _END:
            if cur is None:
                raise ReleaseError(f"line {i}: end-of-solution marker without a beginning")
            blocks.append("".join(cur))
            cur = None
        elif cur is not None:
            cur.append(line)
    if cur is not None:
        raise ReleaseError("solution block not closed")
    return blocks


def stub_source(text: str, where: str = "this exercise") -> str:
    """``text`` with each solution block replaced by ``raise NotImplementedError(...)``.

    The ``raise`` takes the indentation of the opening marker; the function it sits in is
    named in the message. A module without markers comes back unchanged.
    """
    lines = text.splitlines(keepends=True)
    out, inside, func = [], False, None
    for i, line in enumerate(lines, 1):
        m = re.match(r"^\s*def\s+(\w+)\s*\(", line)
        if m and not inside:
            func = m.group(1)
        s = line.strip()
        if s == _BEGIN:
            if inside:
                raise ReleaseError(f"{where}, line {i}: nested solution marker")
            inside = True
            indent = line[: len(line) - len(line.lstrip())]
            name = func or "exercise"
            out.append(f'{indent}raise NotImplementedError("{name}: your solution goes here '
                       f'(see the docstring)")\n')
        elif s == _END:
            if not inside:
                raise ReleaseError(f"{where}, line {i}: end-of-solution marker without a beginning")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise ReleaseError(f"{where}: solution block not closed")
    return "".join(out)


def _find_def(tree: ast.Module, qualname: str):
    nodes = tree.body
    node = None
    for part in qualname.split("."):
        node = next((n for n in nodes if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                        ast.ClassDef)) and n.name == part), None)
        if node is None:
            return None
        nodes = node.body
    return node if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else None


def stub_function(text: str, qualname: str, message: str, where: str = "module") -> str:
    """``text`` with the body of function ``qualname`` (``f`` or ``Class.method``) replaced by
    ``raise NotImplementedError(message)``; its signature and docstring are kept."""
    tree = ast.parse(text)
    node = _find_def(tree, qualname)
    if node is None:
        raise ReleaseError(f"{where}: no function {qualname} to stub (the package changed?)")
    body = node.body
    first = body[1] if (len(body) > 1 and isinstance(body[0], ast.Expr)
                        and isinstance(body[0].value, ast.Constant)
                        and isinstance(body[0].value.value, str)) else body[0]
    if isinstance(first, ast.Expr) and first is body[0] and len(body) == 1:
        first = None
    lines = text.splitlines(keepends=True)
    if first is not None and first.lineno == node.lineno:
        raise ReleaseError(f"{where}: {qualname} has its body on the def line; cannot stub it")
    start = (first.lineno - 1) if first is not None else node.end_lineno
    end = node.end_lineno
    indent = " " * (body[0].col_offset)
    stub = f"{indent}raise NotImplementedError({message!r})\n"
    return "".join(lines[:start]) + stub + "".join(lines[end:])


def _reference_message(ref: str, exercise: str) -> str:
    mod, qual = ref.split(":")
    return (f"{mod}.{qual} is the course's own implementation of exercise {exercise}: "
            "it is not available to the exercises (write the exercise yourself)")


def _module_file(pkg_root: Path, mod: str) -> Path:
    path = pkg_root / Path(*mod.split("."))
    return path / "__init__.py" if path.is_dir() else path.with_suffix(".py")


def _locate(pkg_root: Path, mod: str, qual: str, depth: int = 0) -> tuple[Path, str] | None:
    """The file and qualname of the ``def`` behind ``mod:qual``, following a module-level alias
    (``name = other``) or a re-export (``from .x import other as name``)."""
    path = _module_file(pkg_root, mod)
    if depth > 5 or not path.is_file():
        return None
    tree = ast.parse(path.read_text())
    if _find_def(tree, qual) is not None:
        return path, qual
    if "." in qual:
        return None
    for stmt in tree.body:
        if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name)
                and stmt.targets[0].id == qual and isinstance(stmt.value, ast.Name)):
            return _locate(pkg_root, mod, stmt.value.id, depth + 1)
        if isinstance(stmt, ast.ImportFrom):
            for alias in stmt.names:
                if (alias.asname or alias.name) == qual:
                    base = mod.split(".")
                    if path.name != "__init__.py":
                        base = base[:-1]
                    if stmt.level:
                        base = base[:len(base) - (stmt.level - 1)] if stmt.level > 1 else base
                        target = ".".join(base + ([stmt.module] if stmt.module else []))
                    else:
                        target = stmt.module or ""
                    return _locate(pkg_root, target, alias.name, depth + 1)
    return None


def _stub_references(pkg_root: Path, refs: dict[str, str]) -> None:
    """Stub, in the copy at ``pkg_root`` (holding ``admit_course/``), each reference of ``refs``
    (``"module:qualname"`` -> exercise). A reference whose module this tree does not have is
    skipped (there is nothing to leak); one whose module has no such function is an error."""
    by_file: dict[Path, dict[str, str]] = {}
    for ref, exercise in refs.items():
        mod, qual = ref.split(":")
        if not _module_file(pkg_root, mod).is_file():
            continue
        found = _locate(pkg_root, mod, qual)
        if found is None:
            raise ReleaseError(f"the package reference {ref} (exercise {exercise}) is not in the "
                               "package any more: update PACKAGE_REFERENCES in grading/registry.py")
        path, real = found
        by_file.setdefault(path, {}).setdefault(real, _reference_message(ref, exercise))
    for path, items in by_file.items():
        text = path.read_text()
        for qual, msg in items.items():
            text = stub_function(text, qual, msg, where=str(path.relative_to(pkg_root)))
        path.write_text(text)


def _is_stub(node) -> bool:
    body = list(node.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None),
                                                             ast.Constant):
        body = body[1:]
    return (len(body) == 1 and isinstance(body[0], ast.Raise)
            and "NotImplementedError" in ast.unparse(body[0]))


def _reference_problems(pkg_root: Path, refs) -> list[str]:
    out = []
    for ref in refs:
        mod, qual = ref.split(":")
        if not _module_file(pkg_root, mod).is_file():
            continue
        found = _locate(pkg_root, mod, qual)
        node = _find_def(ast.parse(found[0].read_text()), found[1]) if found else None
        if node is None or not _is_stub(node):
            out.append(f"the package reference {mod}.{qual} is not a stub")
    return out


def _release_refs() -> dict[str, str]:
    from .registry import PACKAGE_REFERENCES, RELEASE_STUBS

    owner = {ref: ex for ex, refs in PACKAGE_REFERENCES.items() for ref in refs}
    return {ref: owner.get(ref, "?") for ref in RELEASE_STUBS}


def _all_refs() -> dict[str, str]:
    from .registry import PACKAGE_REFERENCES

    return {ref: ex for ex, refs in PACKAGE_REFERENCES.items() for ref in refs}


def _norm(text: str) -> str:
    return "\n".join(l.strip() for l in text.splitlines() if l.strip())


def _cell_source(cell) -> str:
    src = cell.get("source", "")
    src = "".join(src) if isinstance(src, list) else src
    # IPython magics and shell escapes are not Python
    return "\n".join("" if ln.lstrip().startswith(("%", "!")) else ln for ln in src.splitlines())


def stub_calls(sources: list[str], refs) -> list[bool]:
    """For each code cell source: does it call one of ``refs`` (``"module:function"``)?

    A call is ``f(...)`` with ``f`` imported from the module (``from mod import f [as g]``, in
    any cell), or ``m.f(...)`` / ``pkg.m.f(...)`` with ``m`` the module imported under that name.
    Only module-level functions are detected (a method's notebook callers cannot be told apart).
    """
    funcs: dict[str, set[str]] = {}
    for ref in refs:
        mod, qual = ref.split(":")
        if "." not in qual:
            funcs.setdefault(mod, set()).add(qual)
    direct: set[str] = set()              # local names bound to a stubbed function
    modules: dict[str, str] = {}          # local dotted name -> module
    trees = []
    for src in sources:
        try:
            tree = ast.parse(src)
        except SyntaxError:
            tree = None
        trees.append(tree)
        if tree is None:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:
                    if node.module in funcs and alias.name in funcs[node.module]:
                        direct.add(alias.asname or alias.name)
                    full = f"{node.module}.{alias.name}"
                    if full in funcs:
                        modules[alias.asname or alias.name] = full
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name in funcs:
                        modules[alias.asname or alias.name] = alias.name

    def dotted(expr) -> str | None:
        parts = []
        while isinstance(expr, ast.Attribute):
            parts.append(expr.attr)
            expr = expr.value
        if isinstance(expr, ast.Name):
            parts.append(expr.id)
            return ".".join(reversed(parts))
        return None

    out = []
    for tree in trees:
        hit = False
        if tree is not None:
            for node in ast.walk(tree):
                if not isinstance(node, ast.Call):
                    continue
                f = node.func
                if isinstance(f, ast.Name) and f.id in direct:
                    hit = True
                elif isinstance(f, ast.Attribute):
                    owner = dotted(f.value)
                    mod = modules.get(owner) if owner else None
                    if mod is None and owner in funcs:
                        mod = owner
                    if mod is not None and f.attr in funcs.get(mod, ()):
                        hit = True
                if hit:
                    break
        out.append(hit)
    return out


def _strip_notebook(path: Path, refs=()) -> None:
    nb = json.loads(path.read_text())
    code = [c for c in nb.get("cells", []) if c.get("cell_type") == "code"]
    calls = stub_calls([_cell_source(c) for c in code], refs) if refs else [False] * len(code)
    for cell, calls_stub in zip(code, calls):
        cell["outputs"] = []
        cell["execution_count"] = None
        tags = list(cell.setdefault("metadata", {}).get("tags", []))
        exercise = any(t in tags for t in EXERCISE_TAGS)
        if calls_stub and not exercise and STUB_TAG not in tags:
            tags.append(STUB_TAG)
        if (exercise or calls_stub) and "raises-exception" not in tags:
            tags.append("raises-exception")
        if tags:
            cell["metadata"]["tags"] = tags
    path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")


def build_release(dest: Path | str, source: Path | str | None = None) -> Path:
    """Build the student release of ``source`` (default: this repository) in ``dest``.

    Raises
    ------
    ReleaseError
        If ``dest`` exists and is not empty, lies inside ``source``, or the built release
        fails :func:`verify_release` (the release is left in place for inspection).
    """
    from .cases import REPO_ROOT

    source = Path(source).resolve() if source is not None else REPO_ROOT
    dest = Path(dest).resolve()
    if dest == source or source in dest.parents:
        raise ReleaseError(f"the release must be outside the course tree: {dest}")
    if dest.exists() and any(dest.iterdir()):
        raise ReleaseError(f"release destination is not empty: {dest}")
    if not (source / "admit_course" / "exercises").is_dir():
        raise ReleaseError(f"not a course tree (no admit_course/exercises): {source}")
    excluded = {(source / p).resolve() for p in EXCLUDED}

    def ignore(dirpath, names):
        skip = set(shutil.ignore_patterns(*_IGNORE)(dirpath, names))
        if Path(dirpath).resolve() == source:
            skip |= {n for n in names if n in _IGNORE_TOP}
        skip |= {n for n in names if (Path(dirpath) / n).resolve() in excluded}
        return skip

    shutil.copytree(source, dest, ignore=ignore, dirs_exist_ok=True)
    for p in sorted((dest / "admit_course" / "exercises").glob("*.py")):
        p.write_text(stub_source(p.read_text(), where=str(p.relative_to(dest))))
    refs = _release_refs()
    _stub_references(dest, refs)
    for nb in sorted(dest.rglob("*.ipynb")):
        _strip_notebook(nb, refs)
    problems = verify_release(dest, source)
    if problems:
        raise ReleaseError("the release leaks instructor material:\n  " + "\n  ".join(problems))
    return dest


def _text_files(root: Path):
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.suffix in _TEXT_SUFFIXES and "__pycache__" not in p.parts:
            try:
                yield p, p.read_text()
            except (UnicodeDecodeError, OSError):
                continue


def verify_release(dest: Path | str, source: Path | str | None = None) -> list[str]:
    """Everything in ``dest`` that must not be in a student release (empty list: clean).

    Checks: no solution marker line anywhere; no solution block of ``source`` (compared
    whitespace-normalised) in any text file; every exercise function's body is only its
    docstring and a ``raise NotImplementedError``; no instructor-only path; no file carrying
    the hidden-test sentinel; no notebook with stored outputs or execution counts.
    """
    from .cases import REPO_ROOT

    dest = Path(dest)
    source = Path(source) if source is not None else REPO_ROOT
    problems: list[str] = []
    blocks = []
    for p in sorted((source / "admit_course" / "exercises").glob("*.py")):
        blocks += [(_norm(b), p.name) for b in solution_blocks(p.read_text()) if _norm(b)]
    for rel in EXCLUDED:
        if (dest / rel).exists():
            problems.append(f"instructor-only path present: {rel}")
    for p, text in _text_files(dest):
        rel = p.relative_to(dest)
        if "exercises_hidden" in rel.parts or "submissions" in rel.parts:
            problems.append(f"instructor-only path present: {rel}")
        if _MARKER.search(text):
            problems.append(f"solution marker in {rel}")
        if HIDDEN_SENTINEL in text:
            problems.append(f"hidden-test file content in {rel}")
        normed = _norm(text) if blocks else ""
        for b, origin in blocks:
            if b in normed:
                problems.append(f"solution text of {origin} in {rel}")
                break
        if p.suffix == ".ipynb":
            try:
                nb = json.loads(text)
            except ValueError:
                problems.append(f"unreadable notebook {rel}")
                continue
            for i, cell in enumerate(nb.get("cells", [])):
                if cell.get("cell_type") == "code" and (cell.get("outputs")
                                                        or cell.get("execution_count")):
                    problems.append(f"stored output in {rel}, cell {i}")
                    break
    for p in sorted((dest / "admit_course" / "exercises").glob("ex*.py")):
        problems += [f"{p.name}: {m}" for m in _stub_problems(p.read_text())]
    if (dest / "admit_course").is_dir() and (source / "admit_course").is_dir():
        problems += _reference_problems(dest, _release_refs())
    return problems


def build_grading_package(dest: Path | str, source: Path | str | None = None) -> Path:
    """The grader's copy of the package in ``dest/admit_course`` (module docstring).

    Only the ``admit_course`` folder is copied (no tests, notebooks or data); the exercises are
    stubbed, every package reference too; then checked like a release.
    """
    from .cases import REPO_ROOT

    source = Path(source).resolve() if source is not None else REPO_ROOT
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    if (dest / "admit_course").exists():
        raise ReleaseError(f"grading package destination is not empty: {dest}")
    shutil.copytree(source / "admit_course", dest / "admit_course",
                    ignore=shutil.ignore_patterns(*_IGNORE))
    for p in sorted((dest / "admit_course" / "exercises").glob("*.py")):
        p.write_text(stub_source(p.read_text(), where=str(p.relative_to(dest))))
    _stub_references(dest, _all_refs())
    problems = _reference_problems(dest, _all_refs())
    blocks = [(_norm(b), p.name) for p in sorted((source / "admit_course" / "exercises").glob("*.py"))
              for b in solution_blocks(p.read_text()) if _norm(b)]
    for p in sorted((dest / "admit_course").rglob("*.py")):
        text = p.read_text()
        if _MARKER.search(text):
            problems.append(f"solution marker in {p.relative_to(dest)}")
        normed = _norm(text)
        problems += [f"solution text of {o} in {p.relative_to(dest)}" for b, o in blocks if b in normed]
    for p in sorted((dest / "admit_course" / "exercises").glob("ex*.py")):
        problems += [f"{p.name}: {m}" for m in _stub_problems(p.read_text())]
    if problems:
        raise ReleaseError("the grading package is not clean:\n  " + "\n  ".join(problems))
    for dirpath, dirnames, filenames in os.walk(dest):
        os.chmod(dirpath, 0o755)
        for f in filenames:
            os.chmod(os.path.join(dirpath, f), 0o644)
    return dest


def _stub_problems(text: str) -> list[str]:
    """Public functions of an exercise module whose body is more than the stub."""
    out = []
    for node in ast.parse(text).body:
        if not isinstance(node, ast.FunctionDef) or node.name.startswith("_"):
            continue
        body = list(node.body)
        if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None),
                                                                 ast.Constant):
            body = body[1:]
        ok = (len(body) == 1 and isinstance(body[0], ast.Raise)
              and "NotImplementedError" in ast.unparse(body[0]))
        if not ok:
            out.append(f"function {node.name} is not a stub")
    return out
