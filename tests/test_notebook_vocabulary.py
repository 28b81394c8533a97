"""The notebooks speak the field's language, not a validation suite's.

A notebook (its markdown and its code) holds none of: ``tests/``, ``benchmarks/``,
``matplotlib.use``, ``_client``, ``_pybullet``, "acceptance" (any case), ``noqa``. The chapter's
plumbing lives in ``admit_course.notebook``; what a chapter checks is called a requirement, a
tolerance, "what we check".

:data:`NOT_YET` lists notebooks that still hold such a word, with the words (none does); the
test checks the list is exact (a notebook cleaned, or a new word in it, fails until the list is
updated), so it cannot hide a regression.
"""
import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]*_*.ipynb"))
WORDS = ("tests/", "benchmarks/", "matplotlib.use", "_client", "_pybullet", "acceptance", "noqa")

#: notebooks being rewritten by their own author (the capstone, the full arm): the words they hold
NOT_YET: dict[str, set[str]] = {}


def words_in(path: Path) -> dict[str, list[int]]:
    """``{word: [cell indices]}`` of the words of :data:`WORDS` in a notebook."""
    cells = json.loads(path.read_text())["cells"]
    found: dict[str, list[int]] = {}
    for i, cell in enumerate(cells):
        src = "".join(cell.get("source", ""))
        for w in WORDS:
            if re.search(re.escape(w), src, flags=re.IGNORECASE):
                found.setdefault(w, []).append(i)
    return found


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_no_plumbing_or_validation_vocabulary(path):
    found = words_in(path)
    assert set(found) == NOT_YET.get(path.name, set()), found


def test_the_check_finds_a_planted_word(tmp_path):
    nb = {"cells": [{"cell_type": "markdown", "source": ["See `tests/test_x.py`; the Acceptance line."],
                     "metadata": {}},
                    {"cell_type": "code", "source": ["import x  # noqa: F401"], "metadata": {},
                     "outputs": [], "execution_count": None}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    p = tmp_path / "00_planted.ipynb"
    p.write_text(json.dumps(nb))
    assert set(words_in(p)) == {"tests/", "acceptance", "noqa"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_no_stored_widget_state(path):
    """A slider cell stores its static figure and a line of text, not the widget (whose view the
    book could only render with scripts from the network): re-executing a notebook with nbconvert
    stores the widget; replace it as the slider cells of 03, 04 and 06 are stored."""
    nb = json.loads(path.read_text())
    assert "widgets" not in nb.get("metadata", {})
    for i, cell in enumerate(nb["cells"]):
        for o in cell.get("outputs", []):
            assert "application/vnd.jupyter.widget-view+json" not in o.get("data", {}), f"cell {i}"


#: a private module of the package: ``admit_course.robot._fast_rigid_body``
PRIVATE = re.compile(r"admit_course(?:\.\w+)*\._\w")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_no_private_module_of_the_package(path):
    cells = json.loads(path.read_text())["cells"]
    found = [(i, m.group(0)) for i, cell in enumerate(cells)
             for m in PRIVATE.finditer("".join(cell.get("source", "")))]
    assert found == [], found


def test_the_private_name_check_fails_on_one():
    assert PRIVATE.search("from admit_course.robot._fast_rigid_body import FastRigidBodyModel")
    assert not PRIVATE.search("from admit_course.robot import FastRigidBodyModel")
