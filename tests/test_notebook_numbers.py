"""Every number a notebook's prose quotes is one of its outputs (within the printed rounding).

What is read: the numbers of every markdown cell, outside code spans, code blocks and LaTeX math
(a formula's numbers are part of its definition). Not read, by their context: equation, figure,
section, notebook, exercise, erratum and reference numbers (``eq. (19)``, ``Fig. 10``,
``section 12``, ``notebook 05``, ``E5.1``, ``[48]``), list and heading numbering, and whole numbers
up to 10 (counts: "two joints", "5 %" bands are given with the requirement they belong to).

**The marking.** A number that is a constant of the paper, a setting the chapter chose, or a
definition is not an output: list it in an HTML comment anywhere in the same cell,
``<!-- given: 0.2 0.03 15 -->`` (invisible in the rendered notebook and the book). Every other
number must appear in a text output of the same notebook: the output's number, scaled by a power
of 1000 or by 100 (ms and s, mrad and rad, % and fraction), equals the prose's to the prose's
last printed digit (``|y − x| <= 0.5·10^−d``, d its decimals; sign ignored).

:data:`NOT_YET` lists, per notebook, how many quoted numbers have no output behind them yet;
the test checks those counts exactly, so a new contradiction (or a fixed one) fails it until
the list says so. ``test_a_planted_wrong_number_fails`` plants one.
"""
import json
import math
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]*_*.ipynb"))

#: notebooks whose prose still quotes numbers no output prints: {notebook: count}
NOT_YET: dict[str, int] = {
}

_NUM = re.compile(r"(?<![\w.])([−-]?\d+(?:\.\d+)?)(?![\w.]*\d)")
_SKIP_BEFORE = re.compile(
    r"(?:eqs?\.|equations?|Eq\.|Eqs\.|Figs?\.|Fig\.|sections?|§|notebooks?|chapters?|[Ee]xercises?|"
    r"[Ww]arm-up|Table|rows?|items?|Part|Parts|step|\[|E|ex|No\.|#)\s*\(?\s*(?:[\d.–, and]*)$")
_OUT_NUM = re.compile(r"[−-]?(?:\d+\.?\d*|\.\d+)(?:[eE][−+-]?\d+)?")


def prose_numbers(source: str) -> list[tuple[str, int]]:
    """``[(number text, decimals)]`` quoted in a markdown cell (module docstring)."""
    given = set()
    for m in re.finditer(r"<!--\s*given:(.*?)-->", source, flags=re.S):
        given |= set(m.group(1).replace(",", " ").replace("−", "-").split())
    text = re.sub(r"<!--.*?-->", " ", source, flags=re.S)
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"\$\$.*?\$\$", " ", text, flags=re.S)
    text = re.sub(r"\$[^$]*\$", " ", text)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)                 # link targets
    out = []
    # a power of ten written out, 5.6·10⁴: the mantissa's digits are the printed rounding
    sup = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
    for m in re.finditer(r"(?<![\w.])(\d+(?:\.\d+)?)\s*[·×]\s*10([⁰¹²³⁴⁵⁶⁷⁸⁹⁻]+)", text):
        mant, exp = m.group(1), int(m.group(2).translate(sup))
        dec = len(mant.split(".")[1]) if "." in mant else 0
        if mant not in given and m.group(0) not in given:
            out.append((f"{mant}e{exp}", dec - exp))
    text = re.sub(r"(?<![\w.])(\d+(?:\.\d+)?)\s*[·×]\s*10([⁰¹²³⁴⁵⁶⁷⁸⁹⁻]+)", " ", text)
    for line in text.splitlines():
        line = re.sub(r"^\s*(?:#+\s*[\d.]*|\d+\.\s|[*-]\s)", " ", line)   # headings, list numbering
        for m in _NUM.finditer(line):
            raw = m.group(1).replace("−", "-")
            if raw == "10" and line[m.end():m.end() + 1] in "⁰¹²³⁴⁵⁶⁷⁸⁹⁻":   # an order of magnitude
                continue
            before = line[max(0, m.start() - 24):m.start()]
            if _SKIP_BEFORE.search(before) or raw.lstrip("-") in given or raw in given:
                continue
            if "." not in raw and abs(int(raw)) <= 10:
                continue
            if "." not in raw and 1900 <= abs(int(raw)) <= 2100:      # a year
                continue
            dec = len(raw.split(".")[1]) if "." in raw else 0
            out.append((raw, dec))
    return out


def output_numbers(cells) -> list[float]:
    vals = []
    for cell in cells:
        for o in cell.get("outputs", []):
            texts = [o.get("text", "")]
            data = o.get("data", {})
            texts.append(data.get("text/plain", ""))
            for t in texts:
                t = "".join(t) if isinstance(t, list) else t
                for m in _OUT_NUM.finditer(t.replace("−", "-")):
                    try:
                        vals.append(abs(float(m.group(0))))
                    except ValueError:
                        pass
    return vals


def unmatched(path: Path) -> list[str]:
    cells = json.loads(path.read_text())["cells"]
    outs = sorted(set(output_numbers(cells)))
    missing = []
    for i, cell in enumerate(cells):
        if cell["cell_type"] != "markdown":
            continue
        for raw, dec in prose_numbers("".join(cell["source"])):
            x = abs(float(raw))
            tol = 0.5 * 10.0 ** (-dec) + 1e-12
            if not any(abs(y * s - x) <= tol for y in outs for s in (1, 1e3, 1e-3, 100, 1e6, 1e-6)):
                missing.append(f"cell {i}: {raw}")
    return missing


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_quoted_number_is_an_output(path):
    missing = unmatched(path)
    assert len(missing) == NOT_YET.get(path.name, 0), missing


def test_a_planted_wrong_number_fails(tmp_path):
    cells = [{"cell_type": "code", "source": ["print(21.43)"], "metadata": {}, "execution_count": 1,
              "outputs": [{"output_type": "stream", "name": "stdout", "text": ["k2/M11 = 21.43 1/s\n"]}]},
             {"cell_type": "markdown", "metadata": {},
              "source": ["The velocity loop, k2/M11 ≈ 21.4 s⁻¹ (eq. (35), section 3)."]}]
    nb = {"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    good = tmp_path / "00_good.ipynb"
    good.write_text(json.dumps(nb))
    assert unmatched(good) == []
    cells[1]["source"] = ["The velocity loop, k2/M11 ≈ 12 s⁻¹ (eq. (35), section 3)."]
    bad = tmp_path / "00_bad.ipynb"
    bad.write_text(json.dumps(nb))
    assert unmatched(bad) == ["cell 1: 12"]
    cells[1]["source"] = ["The velocity loop, k2/M11 ≈ 12 s⁻¹ (eq. (35)). <!-- given: 12 -->"]
    bad.write_text(json.dumps(nb))
    assert unmatched(bad) == []
