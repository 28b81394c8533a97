"""The student release: the course with every solution replaced by a stub.

``build_release(dest)`` copies the instructor tree (the working tree, without ``.git``,
caches and build products) to ``dest`` and

- replaces each block between the solution markers in ``admit_course/exercises/*.py`` by
  ``raise NotImplementedError(...)`` (:func:`stub_source`);
- leaves out the instructor-only files (:data:`EXCLUDED`: hidden tests, sample submissions,
  the grading and release tests, the CI release check);
- strips every notebook's stored outputs and execution counts, and tags the exercise cells
  (tags ``exercise`` / ``exercise-check``) ``raises-exception`` so nbval counts exactly those
  as expected failures;

then :func:`verify_release` fails loudly (:class:`ReleaseError`) if any solution text, solution
marker, hidden test or stored output survived.
"""
from __future__ import annotations

import ast
import json
import re
import shutil
from pathlib import Path

__all__ = ["ReleaseError", "stub_source", "solution_blocks", "build_release", "verify_release",
           "EXCLUDED", "EXERCISE_TAGS"]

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


def _norm(text: str) -> str:
    return "\n".join(l.strip() for l in text.splitlines() if l.strip())


def _strip_notebook(path: Path) -> None:
    nb = json.loads(path.read_text())
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        cell["outputs"] = []
        cell["execution_count"] = None
        tags = list(cell.setdefault("metadata", {}).get("tags", []))
        if any(t in tags for t in EXERCISE_TAGS) and "raises-exception" not in tags:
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
    for nb in sorted(dest.rglob("*.ipynb")):
        _strip_notebook(nb)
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
    return problems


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
