"""pytest plugin for the student release's notebooks: exercise cells are expected failures.

Use with nbval: ``python -m pytest --nbval-lax -p admit_course.grading.nbval_release notebooks/``
(what ``.ci/release_check`` runs in the release).

The release tags every exercise cell (tags ``exercise`` / ``exercise-check``), and every other
cell that calls a package function the release stubs (tag ``calls-stub``), with nbval's
``raises-exception``. This plugin makes that strict:

- such a cell that raised ``NotImplementedError`` is reported as an expected failure (xfail);
- such a cell that did not raise it (ran through, or raised something else) fails;
- every other cell is left to nbval: any error fails the run, so a typo elsewhere still fails;
- at the end, the number of expected failures must equal the number of such cells collected,
  or the session fails.
"""
from __future__ import annotations

import pytest

EXERCISE_TAGS = ("exercise", "exercise-check", "calls-stub")

#: what a stub's NotImplementedError says (the solution block's stub, ``check``'s summary of it,
#: a stubbed package reference): an exercise cell failing with another message fails the run
STUB_MESSAGES = ("your solution goes here", "unimplemented stub", "is not implemented yet",
                 "is the course's own implementation of exercise")

_state = {"exercise_cells": 0, "xfailed": 0, "wrong": []}


def _is_exercise_cell(item) -> bool:
    cell = getattr(item, "cell", None)
    if cell is None or cell.get("cell_type") != "code":
        return False
    tags = cell.get("metadata", {}).get("tags", [])
    return any(t in tags for t in EXERCISE_TAGS)


def pytest_collection_modifyitems(session, config, items):
    _state["exercise_cells"] = sum(_is_exercise_cell(i) for i in items)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if call.when != "call" or not _is_exercise_cell(item):
        return
    errors = [o for o in (getattr(item, "test_outputs", None) or [])
              if o.get("output_type") == "error"]
    stub = any(str(o.get("ename")) == "NotImplementedError"
               and any(m in str(o.get("evalue", "")) for m in STUB_MESSAGES) for o in errors)
    if rep.passed and stub:
        rep.outcome = "skipped"
        rep.wasxfail = "exercise cell: NotImplementedError (a stub, expected in the release)"
        _state["xfailed"] += 1
    elif rep.passed:
        raised = [f"{o.get('ename')}: {str(o.get('evalue', ''))[:80]}" for o in errors]
        rep.outcome = "failed"
        rep.longrepr = (f"{item.nodeid}: this cell should raise NotImplementedError with a stub's "
                        f"message in the student release (an exercise, or a call of a stubbed "
                        f"package function), but raised {raised or 'nothing'}")
        _state["wrong"].append(item.nodeid)


def pytest_sessionfinish(session, exitstatus):
    n, x = _state["exercise_cells"], _state["xfailed"]
    if session.testscollected and x != n and exitstatus == 0:
        session.exitstatus = 1


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    n, x = _state["exercise_cells"], _state["xfailed"]
    terminalreporter.write_line(
        f"release notebooks: {x} of {n} exercise cells failed with NotImplementedError as expected"
        + ("" if x == n else "  <-- MISMATCH"))
