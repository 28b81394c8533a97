"""The book's chapter-to-equation index, generated from the notebooks and the errata.

Nothing here is typed by hand: :func:`scan_notebook` reads a chapter's markdown cells (headings and
text; code is not read) and finds every mention of a paper equation — ``eq. (19)``, ``Eq. 21``,
``eqs. (13)–(17)``, ``eqs. (28), (30)``, ``eqs. 27b, 28``, ``equation (4)`` — and
:func:`scan_errata` reads the entries ``## E<topic>.<n>: ...`` of ``notebooks/errata/*.md`` (and
their "Note (not an erratum)" entries). :func:`index_markdown` writes the page.

What a mention says about its equation is read from the words around it (the sentence, or the
heading the mention stands in), first match wins:

- **corrected**: ``correct(ed|s|ion)``, ``errat``, ``misprint``, ``wrong``, ``typo``, ``printed``
  followed by a contrast (but ``correct as printed``/``found correct`` is *verified*);
- **derived**: ``deriv``, ``prove``/``proof``, ``sympy``, ``solve``, ``closed form``, ``symbolic``,
  or any mention in a section heading (the section is about that equation);
- **verified**: ``check``, ``verif``, ``assert``, ``against``, ``agree``, ``confirm``, ``test``,
  ``compar``, ``match``, ``measur``, ``numeric``;
- **used**: everything else.

A mention in an exercise's section (``## Exercise 01.1: ...``) is an *exercise*.

An erratum is always *corrected* (a note, *noted*). A range wider than :data:`MAX_RANGE` equations
("eqs. (20)–(50)") is an overview and does not enter the per-equation table.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Mention", "Section", "parse_mentions", "classify", "scan_notebook", "scan_errata",
           "index_markdown", "MAX_RANGE", "ROLES"]

#: widest range ("eqs. (a)–(b)", b − a) still indexed per equation
MAX_RANGE = 10
#: largest equation number of the paper
MAX_EQ = 50
#: roles, in the order the index shows them
ROLES = ("derived", "verified", "corrected", "noted", "exercise", "used")

_KEY = re.compile(r"\b(?:eqs?\.|equations?\b)[ \u00a0]*", re.IGNORECASE)
_ITEM = re.compile(r"(\()?(\d{1,2})([a-z])?(\))?")
_RANGE_SEP = re.compile(r"[ \u00a0]*(?:–|-|to\b)[ \u00a0]*")
_LIST_SEP = re.compile(r"[ \u00a0]*(?:,|and\b|&)[ \u00a0]*")
# after a list separator, a bare item must end there (so "eq. 4, 10 N" is not eq. 10)
_BARE_END = re.compile(r"[ \u00a0]*(?:[),;.:]|and\b|$|–|—|-)")

_CORRECT_NOT = re.compile(r"correct as printed|found correct|(?:is|are) correct\b", re.IGNORECASE)
_ROLE_WORDS = (
    ("corrected", re.compile(r"\bcorrect(?:ed|s|ion|ly)?\b|errat|misprint|wrong|typo", re.IGNORECASE)),
    ("derived", re.compile(r"deriv|\bprov(?:e|es|ed|ing)\b|\bproof|sympy|\bsolv|closed form|symbolic",
                           re.IGNORECASE)),
    ("verified", re.compile(r"check|verif|assert|against|agree|confirm|\btest|compar|match|measur|numeric",
                            re.IGNORECASE)),
)
_ERRATUM_ID = re.compile(r"\bE(\d+)\.(\d+)\b")
_ENTRY = re.compile(r"^(E\d+\.\d+|Note \(not an erratum\))\s*:\s*(.*)$")
_PROOF = re.compile(r"\*\*Proo(?:f|ved) in the notebook:?\*\*:?\s*(?:(\d\d)\s*,\s*)?sections?\s+(\d+)")


@dataclass(frozen=True)
class Mention:
    """One mention of one or more equations."""

    text: str                       # as written, e.g. "eqs. (13)–(17)"
    labels: tuple[str, ...]         # every equation it names, e.g. ("13", ..., "17") or ("3b", "3c")
    overview: bool = False          # a range wider than MAX_RANGE

    @property
    def numbers(self) -> tuple[int, ...]:
        return tuple(dict.fromkeys(int(re.match(r"\d+", l).group()) for l in self.labels))


@dataclass
class Section:
    """A place in a document a link can point at."""

    doc: str            # document path in the book, e.g. "notebooks/04_admittance.ipynb"
    slug: str           # heading anchor ("" for the top of the document)
    label: str          # short label, e.g. "04 §2"
    title: str


@dataclass
class Entry:
    """An erratum (or a note) of ``notebooks/errata/*.md``."""

    ident: str                      # "E4.1", or "note" for a note
    title: str
    section: Section
    labels: tuple[str, ...]
    proofs: list[Section] = field(default_factory=list)
    discussed: list[Section] = field(default_factory=list)


def _expand(a: tuple[int, str], b: tuple[int, str]) -> list[str]:
    (n1, l1), (n2, l2) = a, b
    if n1 == n2 and l1 and l2 and l1 <= l2:
        return [f"{n1}{chr(c)}" for c in range(ord(l1), ord(l2) + 1)]
    if n2 < n1:
        return [f"{n1}{l1}", f"{n2}{l2}"]
    if n2 == n1:
        return [f"{n1}{l1}", f"{n2}{l2}"]
    return [f"{n1}{l1}"] + [str(n) for n in range(n1 + 1, n2)] + [f"{n2}{l2}"]


def _item(text: str, pos: int, paren: bool | None):
    """One equation number at ``pos``: ``((number, letter), end, paren)`` or None.
    ``paren``: the style of the mention's first item ("(19)" or "19"), kept by the others."""
    m = _ITEM.match(text, pos)
    if not m:
        return None
    has_open, has_close = bool(m.group(1)), bool(m.group(4))
    if paren is None:
        paren = has_open
    if paren:
        if not (has_open and has_close):
            return None
        end = m.end()
    else:
        if has_open:
            return None
        end = m.end(3) if m.group(3) else m.end(2)
        if re.match(r"\w", text[end:end + 1]):
            return None
    return (int(m.group(2)), m.group(3) or ""), end, paren


def parse_mentions(text: str) -> list[tuple[int, int, Mention]]:
    """Every equation mention in ``text``: ``(start, end, Mention)``."""
    out = []
    for key in _KEY.finditer(text):
        first = _item(text, key.end(), None)
        if first is None:
            continue
        item, end, paren = first
        items, seps = [item], []
        while True:
            rs, ls = _RANGE_SEP.match(text, end), _LIST_SEP.match(text, end)
            if rs and rs.end() > end:
                sep, nxt = "range", rs.end()
            elif ls and ls.end() > end:
                sep, nxt = "list", ls.end()
            else:
                break
            got = _item(text, nxt, paren)
            if got is None:
                break
            if not paren and sep == "list" and not _BARE_END.match(text, got[1]):
                break
            items.append(got[0])
            seps.append(sep)
            end = got[1]
        labels: list[str] = [f"{items[0][0]}{items[0][1]}"]
        overview = False
        for a, b, sep in zip(items, items[1:], seps):
            if sep == "range":
                overview |= b[0] - a[0] > MAX_RANGE
                labels += _expand(a, b)[1:]
            else:
                labels.append(f"{b[0]}{b[1]}")
        labels = [l for l in dict.fromkeys(labels) if 1 <= int(re.match(r"\d+", l).group()) <= MAX_EQ]
        if labels:
            out.append((key.start(), end, Mention(text[key.start():end].strip(), tuple(labels), overview)))
    return out


def classify(context: str, heading: bool = False) -> str:
    """The role of a mention from the words around it (see the module's docstring)."""
    cleaned = _CORRECT_NOT.sub(" check ", context)
    for role, words in _ROLE_WORDS:
        if words.search(cleaned):
            return role
    return "derived" if heading else "used"


_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z*`$(])")


def _sentence(text: str, start: int, end: int) -> str:
    """The sentence around ``text[start:end]``: within its paragraph, from the last
    sentence end before it to the first after it (a sentence ends at '. ' before a capital)."""
    para_start = text.rfind("\n\n", 0, start) + 1
    para_end = text.find("\n\n", end)
    para_end = len(text) if para_end < 0 else para_end
    s = para_start
    for m in _SENTENCE_END.finditer(text, para_start, start):
        s = m.end()
    m = _SENTENCE_END.search(text, end, para_end)
    return text[s:m.start() if m else para_end]


# --- headings and their anchors, exactly as myst-parser computes them -------------------------

def _md_parser():
    from markdown_it.renderer import RendererHTML
    from myst_parser.config.main import MdParserConfig
    from myst_parser.parsers.mdit import create_md_parser

    from . import conf

    config = MdParserConfig(enable_extensions=set(conf.myst_enable_extensions),
                            heading_anchors=conf.myst_heading_anchors)
    return create_md_parser(config, RendererHTML)


def _headings(md, text: str, slugs: dict) -> list[tuple[int, str, str, int]]:
    """``(level, plain title, slug, line)`` of each heading of ``text``; ``slugs`` is shared
    across the cells of one document, as in myst's renderer."""
    from markdown_it.tree import SyntaxTreeNode
    from myst_parser.mdit_to_docutils.base import compute_unique_slug

    from . import conf

    out = []
    tree = SyntaxTreeNode(md.parse(text))
    for node in tree.walk():
        if node.type != "heading":
            continue
        level = int(node.tag[1])
        title = node.children[0].content if node.children else ""
        slug = ""
        if level <= conf.myst_heading_anchors:
            slug = compute_unique_slug(node, slugs)
            slugs[slug] = True
        out.append((level, title, slug, node.map[0] if node.map else 0))
    return out


def _chapter_no(path: Path) -> str:
    """The chapter's number: the file name before its first ``_`` ("03", "03b")."""
    return path.name.split("_", 1)[0]


def _label(chapter: str, title: str, level: int) -> str:
    m = re.match(r"(\d+(?:\.\d+)?)\.?\s", title)
    if level == 1:
        return f"{chapter}"
    if m:
        return f"{chapter} §{m.group(1)}"
    ex = re.match(r"Exercise\s+(\d+\.\d+)", title)
    if ex:
        return f"{chapter} ex. {ex.group(1)}"
    words = re.sub(r"[`*$\\]", "", title).split()
    return f"{chapter} “{' '.join(words[:3])}{'…' if len(words) > 3 else ''}”"


def scan_notebook(path: Path, doc: str) -> tuple[str, list[tuple[Mention, str, Section]],
                                                  list[tuple[str, Section]], dict[str, Section]]:
    """A chapter's title, its mentions ``(mention, role, section)``, the errata it names
    ``(ident, section)`` and its numbered sections (``"2" -> Section``)."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    md = _md_parser()
    slugs: dict = {}
    chapter = _chapter_no(Path(path))
    top = Section(doc, "", chapter, Path(path).stem)
    titled = False
    current = top
    numbered: dict[str, Section] = {}
    mentions: list[tuple[Mention, str, Section]] = []
    errata: list[tuple[str, Section]] = []
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "markdown":
            continue
        src = "".join(cell.get("source", []))
        heads = _headings(md, src, slugs)
        lines = src.splitlines(keepends=True)
        offsets = [0]
        for l in lines:
            offsets.append(offsets[-1] + len(l))
        # sections of this cell by character offset
        cuts = [(offsets[min(line, len(lines))], level, t, s) for level, t, s, line in heads]
        pieces = []
        prev_off, prev_sec = 0, current
        for off, level, t, slug in cuts:
            pieces.append((prev_off, off, prev_sec, None))
            if level == 1 and not titled:
                top.title, titled = t, True
            sec = top if level == 1 else Section(doc, slug, _label(chapter, t, level), t)
            m = re.match(r"(\d+)\.\s", t)
            if level == 2 and m and m.group(1) not in numbered:
                numbered[m.group(1)] = sec
            line_end = src.find("\n", off)
            line_end = len(src) if line_end < 0 else line_end
            pieces.append((off, line_end, sec, "heading"))
            prev_off, prev_sec = line_end, sec
        pieces.append((prev_off, len(src), prev_sec, None))
        current = prev_sec
        for a, b, sec, kind in pieces:
            chunk = src[a:b]
            for start, end, mention in parse_mentions(chunk):
                context = chunk if kind == "heading" else _sentence(chunk, start, end)
                role = ("exercise" if re.match(r"Exercise\b", sec.title)
                        else classify(context, heading=kind == "heading"))
                mentions.append((mention, role, sec))
            for m in _ERRATUM_ID.finditer(chunk):
                errata.append((m.group(0), sec))
    return top.title, mentions, errata, numbered


def scan_errata(path: Path, doc: str, chapters: dict[str, tuple[str, dict[str, Section]]]) -> list[Entry]:
    """The entries of an errata list (``## E3.1: ...`` and ``## Note (not an erratum): ...``).

    ``chapters``: chapter number -> (document, numbered sections), to link "Proof in the
    notebook: 04, section 1"; an entry naming no chapter takes the one the list's first
    line names (``Proved in `notebooks/01_...```).
    """
    text = Path(path).read_text(encoding="utf-8")
    md = _md_parser()
    heads = _headings(md, text, {})
    lines = text.splitlines(keepends=True)
    first_nb = re.search(r"notebooks/(\d\d)_", text)
    default_ch = first_nb.group(1) if first_nb else None
    entries = []
    for i, (level, title, slug, line) in enumerate(heads):
        m = _ENTRY.match(title)
        if level != 2 or not m:
            continue
        end_line = heads[i + 1][3] if i + 1 < len(heads) else len(lines)
        body = "".join(lines[line + 1:end_line])
        ident = m.group(1) if m.group(1).startswith("E") else "note"
        labels = [l for _, _, men in parse_mentions(m.group(2)) for l in men.labels]
        if not labels:
            printed = re.search(r"\*\*Printed:\*\*(.*?)(?:\n- \*\*|\Z)", body, re.DOTALL)
            if printed:
                labels = [l for _, _, men in parse_mentions(printed.group(1)) for l in men.labels]
        entry = Entry(ident, m.group(2).strip(), Section(doc, slug, ident if ident != "note" else "note",
                                                          title), tuple(dict.fromkeys(labels)))
        for pm in _PROOF.finditer(body):
            ch = pm.group(1) or default_ch
            if ch in chapters:
                cdoc, numbered = chapters[ch]
                sec = numbered.get(pm.group(2)) or Section(cdoc, "", ch, ch)
                entry.proofs.append(sec)
        for pm in re.finditer(r"Proved in (\d\d), sections? (\d+)", body):
            if pm.group(1) in chapters:
                cdoc, numbered = chapters[pm.group(1)]
                entry.proofs.append(numbered.get(pm.group(2)) or Section(cdoc, "", pm.group(1), pm.group(1)))
        entries.append(entry)
    return entries


# --- the page ----------------------------------------------------------------------------------

def _link(sec: Section, from_doc: str) -> str:
    target = sec.doc + (f"#{sec.slug}" if sec.slug else "")
    return f"[{sec.label}]({target})"


def _sort_key(label: str):
    m = re.match(r"(\d+)([a-z]?)", label)
    return int(m.group(1)), m.group(2)


def index_markdown(root: Path, chapters: list[Path], errata_files: list[Path]) -> str:
    """The equation index page (MyST markdown) for the book staged from ``root``."""
    per_eq: dict[int, dict[str, list[Section]]] = {}
    sublabels: dict[int, set[str]] = {}
    chapter_info: dict[str, tuple[str, dict[str, Section]]] = {}
    chapter_titles: list[tuple[str, str, str]] = []
    erratum_mentions: dict[str, list[Section]] = {}

    def add(n: int, role: str, sec: Section):
        lst = per_eq.setdefault(n, {}).setdefault(role, [])
        if all(s.label != sec.label for s in lst):
            lst.append(sec)

    for nb in chapters:
        doc = nb.relative_to(root).as_posix()
        title, mentions, errata, numbered = scan_notebook(nb, doc)
        chapter_info[_chapter_no(nb)] = (doc, numbered)
        chapter_titles.append((_chapter_no(nb), doc, title))
        for mention, role, sec in mentions:
            if mention.overview:
                continue
            for label in mention.labels:
                n = _sort_key(label)[0]
                add(n, role, sec)
                if not label.isdigit():
                    sublabels.setdefault(n, set()).add(label)
        for ident, sec in errata:
            lst = erratum_mentions.setdefault(ident, [])
            if all(s.label != sec.label for s in lst):
                lst.append(sec)
    entries: list[Entry] = []
    for f in errata_files:
        entries += scan_errata(f, f.relative_to(root).as_posix(), chapter_info)
    entries.sort(key=lambda e: (1, 0, 0) if e.ident == "note" else
                 (0, *map(int, e.ident[1:].split("."))))
    for e in entries:
        e.discussed = erratum_mentions.get(e.ident, []) if e.ident != "note" else []
        for label in e.labels:
            n = _sort_key(label)[0]
            add(n, "corrected" if e.ident != "note" else "noted", e.section)
            if not label.isdigit():
                sublabels.setdefault(n, set()).add(label)

    out = ["# Equation index", "",
           "Where each equation of the paper is derived, verified or corrected. Generated when the book "
           "is built: from the mentions of equations (\"eq. (19)\", \"eqs. (13)–(17)\") in the chapters' "
           "headings and text, and from the errata entries. A mention's role is read from the words "
           "around it (*derived*: a section about it, a derivation or proof; *verified*: checked against "
           "an independent computation; *corrected*: an erratum, or the chapter's corrected form; "
           "*exercise*: a graded exercise implements it; *used*: the chapter relies on it), so a role "
           "is a pointer, not a certificate: follow the link. A link reads chapter § section.", "",
           "| eq. | derived | verified | corrected | exercise | used |", "|---|---|---|---|---|---|"]
    for n in sorted(per_eq):
        roles = per_eq[n]
        name = f"({n})"
        if n in sublabels:
            name += " — " + ", ".join(f"({l})" for l in sorted(sublabels[n], key=_sort_key))
        cells = []
        for role in ("derived", "verified", "corrected", "exercise", "used"):
            secs = list(roles.get(role, []))
            if role == "corrected":
                secs += roles.get("noted", [])
            cells.append(", ".join(_link(s, "equations.md") for s in secs) or "—")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    missing = [n for n in range(1, MAX_EQ + 1) if n not in per_eq]
    out += ["", f"Equations of the paper ({MAX_EQ} in all) named in no chapter or erratum: "
            + (", ".join(f"({n})" for n in missing) if missing else "none") + ".", ""]
    out += ["## Errata", "",
            "Every entry of the errata lists, with the equations it corrects and the chapters that prove "
            "or discuss it.", "",
            "| entry | equations | what | proved in | discussed in |", "|---|---|---|---|---|"]
    for e in entries:
        eqs = ", ".join(f"({l})" for l in e.labels) or "—"
        what = e.title.replace("|", "\\|")
        proofs = ", ".join(_link(s, "equations.md") for s in e.proofs) or "—"
        disc = ", ".join(_link(s, "equations.md") for s in e.discussed) or "—"
        label = _link(e.section, "equations.md") if e.ident != "note" else _link(
            Section(e.section.doc, e.section.slug, "note", e.section.title), "equations.md")
        out.append(f"| {label} | {eqs} | {what} | {proofs} | {disc} |")
    out += ["", "## Chapters", ""]
    for ch, doc, title in chapter_titles:
        out.append(f"- [{ch}]({doc}): {title}")
    out.append("")
    return "\n".join(out)
