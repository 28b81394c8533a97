"""Build the course's book: check the notebooks, stage the sources, run Sphinx, check the site.

The book is built from the notebooks *as stored*: myst-nb renders each chapter's stored outputs
(``nb_execution_mode = "off"``), so nothing is executed. Before Sphinx runs, every chapter is
checked (:func:`check_notebook`): a code cell that was never executed (no stored output), a cell
whose stored output is an error (unless tagged ``raises-exception``), an empty figure or a
markdown image whose file is missing fail the build, naming the notebook and the cell. Sphinx
runs with ``-W --keep-going`` (a broken cross-reference, a missing image, a bad directive fail
it, all warnings listed, each notebook warning with its cell where it can be told); then the
built site is checked (:func:`check_site`: every page of the table of contents exists, every
image resolves to a non-empty file, every internal link to a file and its anchor).

A chapter's interactive 3-D replay (:mod:`admit_course.book.replays`) is drawn while staging, from
the run its stored output carries, and copied beside the chapter (``html_extra_path``), where the
output's link points; nothing is simulated.

The site is written atomically: everything is built in a temporary folder beside ``out`` and
renamed into place at the end; a previous book in ``out`` stays untouched until then, and is
replaced only if it is one (it carries :data:`MARKER`). An ``out`` that cannot be written is
reported before anything is built.
"""
from __future__ import annotations

import base64
import hashlib
import html.parser
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

__all__ = ["BookError", "BookResult", "build_book", "check_notebook", "check_site", "chapters",
           "course_root", "mathjax_source", "stage", "MARKER", "CHAPTER_GLOB"]

#: the chapters: notebooks/NN_*.ipynb, in the order of their number
CHAPTER_GLOB = "[0-9][0-9]*_*.ipynb"
#: file written into every built book (so that only a book is ever replaced by a new one)
MARKER = ".admit-course-book.json"
#: folder of the staged sources copied as they are into the site (``html_extra_path``): the replays
EXTRA = "_extra"
_HERE = Path(__file__).resolve().parent
_IMAGE_MIMES = ("image/png", "image/gif", "image/jpeg", "image/svg+xml")
_MAGIC = {"image/png": b"\x89PNG", "image/gif": b"GIF8", "image/jpeg": b"\xff\xd8"}


class BookError(RuntimeError):
    """The book cannot be built (a notebook, a reference, the output folder); says what and where."""


@dataclass
class BookResult:
    out: Path
    pages: int
    seconds: float
    chapters: list[str] = field(default_factory=list)
    unexecuted: list[str] = field(default_factory=list)
    replays: list[str] = field(default_factory=list)


def course_root(root: Path | str | None = None) -> Path:
    """The course tree whose book is built: ``root``, or the tree this package sits in, or the
    current folder (whichever has ``notebooks/``)."""
    cands = [Path(root)] if root is not None else [_HERE.parents[1], Path.cwd()]
    for c in cands:
        if (c / "notebooks").is_dir():
            return c.resolve()
    raise BookError(f"no notebooks/ folder in {cands[0]} (pass --root, the course's top folder)")


def chapters(root: Path) -> list[Path]:
    """The chapter notebooks of ``root``, in order (a repeated number is an error)."""
    nbs = sorted((root / "notebooks").glob(CHAPTER_GLOB))
    if not nbs:
        raise BookError(f"no chapter notebooks ({CHAPTER_GLOB}) in {root / 'notebooks'}")
    seen: dict[str, Path] = {}
    for nb in nbs:
        number = nb.name.split("_", 1)[0]          # "03", or "03b" for a chapter beside 03
        if number in seen:
            raise BookError(f"two chapters numbered {number}: {seen[number].name}, {nb.name}")
        seen[number] = nb
    return nbs


def _heading_of(cells: list, index: int) -> str:
    for cell in reversed(cells[:index]):
        if cell.get("cell_type") == "markdown":
            for line in reversed("".join(cell.get("source", [])).splitlines()):
                if line.startswith("#"):
                    return line.lstrip("#").strip()
    return ""


def _where(rel: str, cells: list, i: int) -> str:
    cell = cells[i]
    cid = cell.get("id")
    head = _heading_of(cells, i)
    return (f"{rel}, cell {i + 1} of {len(cells)}" + (f" (id {cid})" if cid else "")
            + (f", under '{head}'" if head else ""))


def check_notebook(path: Path, rel: str | None = None, allow_unexecuted: bool = False) -> list[str]:
    """Everything that keeps ``path`` from being a chapter (empty list: fine).

    - a code cell never executed (``execution_count`` null, so no stored output), unless
      ``allow_unexecuted`` (a notebook with no executed cell at all is one problem);
    - a stored error output (a cell that failed when the notebook was executed), unless the
      cell is tagged ``raises-exception``;
    - a stored figure that is empty or not the image its type says;
    - a markdown image (``![..](file)``) whose file does not exist.
    """
    rel = rel or str(path)
    try:
        nb = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return [f"{rel}: not a readable notebook ({exc})"]
    if not (isinstance(nb, dict) and isinstance(nb.get("cells"), list) and nb.get("nbformat") == 4):
        return [f"{rel}: not a notebook of format 4 (no 'cells' list or 'nbformat': 4)"]
    # read as JSON (nbformat's import costs seconds; myst-nb reads each chapter with nbformat)
    for i, c in enumerate(nb["cells"]):
        if not isinstance(c, dict) or c.get("cell_type") not in ("code", "markdown", "raw"):
            return [f"{rel}, cell {i + 1}: not a notebook cell"]
        c["source"] = "".join(c.get("source", [])) if isinstance(c.get("source"), list) else c.get("source", "")
    cells = nb["cells"]
    problems: list[str] = []
    code = [i for i, c in enumerate(cells) if c["cell_type"] == "code" and c["source"].strip()]
    unexec = [i for i in code if cells[i].get("execution_count") is None]
    if unexec and not allow_unexecuted:
        if len(unexec) == len(code):
            problems.append(f"{rel}: no stored outputs (none of its {len(code)} code cells was executed); "
                            f"execute it (jupyter nbconvert --to notebook --execute --inplace {rel}) "
                            f"or build with --allow-unexecuted")
        else:
            for i in unexec:
                problems.append(f"{_where(rel, cells, i)}: not executed (no stored output); re-execute "
                                f"the notebook")
    for i, cell in enumerate(cells):
        if cell["cell_type"] == "code":
            tags = cell.get("metadata", {}).get("tags", [])
            for out in cell.get("outputs", []):
                if out.get("output_type") == "error" and "raises-exception" not in tags:
                    problems.append(f"{_where(rel, cells, i)}: failed when the notebook was executed: "
                                    f"{out.get('ename', 'error')}: {out.get('evalue', '')}".rstrip())
                for mime in _IMAGE_MIMES:
                    data = out.get("data", {}).get(mime)
                    if data is None:
                        continue
                    raw = data if isinstance(data, str) else "".join(data)
                    if mime == "image/svg+xml":
                        ok = "<svg" in raw
                    else:
                        try:
                            blob = base64.b64decode(raw, validate=False)
                        except ValueError:
                            blob = b""
                        ok = blob.startswith(_MAGIC[mime])
                    if not ok:
                        problems.append(f"{_where(rel, cells, i)}: empty or broken figure ({mime})")
        elif cell["cell_type"] == "markdown":
            for m in re.finditer(r"!\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)|<img[^>]+src=[\"']([^\"']+)",
                                 cell["source"]):
                target = unquote(m.group(1) or m.group(2))
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):
                    if target.startswith("attachment:") and target[11:] not in cell.get("attachments", {}):
                        problems.append(f"{_where(rel, cells, i)}: missing attachment {target}")
                    continue
                if not (Path(path).parent / target.split("#")[0]).is_file():
                    problems.append(f"{_where(rel, cells, i)}: missing figure {target}")
    return problems


# --- MathJax -------------------------------------------------------------------------------------

#: the parts of MathJax 3's es5 distribution the book uses (TeX input, CommonHTML output, menu)
_MATHJAX_PARTS = ("tex-chtml.js", "input/tex", "output/chtml", "a11y", "ui", "adaptors")


def mathjax_source() -> Path:
    """The folder of a local MathJax 3 (with ``tex-chtml.js``).

    ``$ADMIT_COURSE_MATHJAX`` if set; else the copy the package ``sphinx-mathjax-offline`` (made
    for serving MathJax 3 with a Sphinx build, pinned in environment.txt) ships under
    ``sphinx-mathjax-offline/static/mathjax``.
    """
    from importlib import metadata

    env = os.environ.get("ADMIT_COURSE_MATHJAX")
    if env:
        p = Path(env)
        if not (p / "tex-chtml.js").is_file():
            raise BookError(f"$ADMIT_COURSE_MATHJAX={env} has no tex-chtml.js")
        return p
    try:
        dist = metadata.distribution("sphinx-mathjax-offline")
    except metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        cand = Path(dist.locate_file("sphinx-mathjax-offline")) / "static" / "mathjax"
        if (cand / "tex-chtml.js").is_file():
            return cand
    raise BookError("no local MathJax 3 found (the book renders math offline): install "
                    "sphinx-mathjax-offline (pip install -r environment.txt) or set "
                    "ADMIT_COURSE_MATHJAX to a MathJax 3 folder holding tex-chtml.js")


def _copy_mathjax(dest: Path) -> None:
    src = mathjax_source()
    for part in _MATHJAX_PARTS:
        s = src / part
        if s.is_dir():
            shutil.copytree(s, dest / part)
        elif s.is_file():
            (dest / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(s, dest / part)
    lic = src.parent / "LICENSE"
    if lic.is_file():
        shutil.copy2(lic, dest / "LICENSE")


# --- the landing page ----------------------------------------------------------------------------

def _readme_parts(root: Path) -> tuple[str, str, str]:
    """The README's title, its introduction (up to its first ``##`` section) and the block
    diagram's chain (``*Kinect skeleton → ... *``)."""
    readme = root / "README.md"
    if not readme.is_file():
        raise BookError(f"no README.md in {root} (the landing page is the README's introduction)")
    text = readme.read_text(encoding="utf-8")
    lines = text.splitlines()
    title = next((l for l in lines if l.startswith("# ")), "# admit-course")
    body = text.split(title, 1)[1] if title in text else text
    intro = re.split(r"^## ", body, maxsplit=1, flags=re.MULTILINE)[0].strip()
    m = re.search(r"block diagram[^:]*:\s*\*([^*]+→[^*]+)\*", intro, re.DOTALL)
    chain = " ".join(m.group(1).split()) if m else ""
    return title, intro, chain


def _split_top(chain: str, sep: str = "→") -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in chain:
        depth += ch == "("
        depth -= ch == ")"
        if ch == sep and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    parts.append(cur.strip())
    return [p for p in parts if p]


_SYMBOLS = {"τ̂": r"\hat{\tau}", "q̇": r"\dot{q}", "τ": r"\tau", "q": "q", "ρ": r"\rho"}


def _mathtext(label: str) -> str:
    """``q_d`` -> ``$q_{d}$``, ``τ̂_ext`` -> ``$\\hat{\\tau}_{ext}$``; words stay words."""
    def sym(m):
        base, sub = m.group(1), m.group(2)
        return "$" + _SYMBOLS[base] + (f"_{{{sub}}}" if sub else "") + "$"
    return re.sub(r"(?<![\w$])(τ̂|q̇|τ|ρ|q)(?:_(\w+))?(?![\w\u0302\u0307])", sym, label)


def block_diagram(chain: str, path: Path) -> None:
    """Draw the README's block diagram (its chain of stages, ``a → b (← side input) → c``) as SVG.

    Short stages (``q_d``, ``τ``) are signals, written on the arrow between two blocks; a
    stage's parenthesis is its side input (``← ...``) or output (``→ ...``), drawn below it.
    """
    import textwrap

    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    stages = []
    for part in _split_top(chain):
        m = re.match(r"^(.*?)\s*\((.*)\)\s*$", part)
        label, side = (m.group(1), m.group(2)) if m else (part, "")
        stages.append((label.strip(), side.strip()))
    blocks: list[dict] = []
    pending = []
    for label, side in stages:
        if len(label.replace(" ", "")) <= 4 and not side:
            pending.append(label)
            continue
        blocks.append({"label": label, "side": side, "signal_in": ", ".join(pending)})
        pending = []
    n = max(len(blocks), 1)
    fig = Figure(figsize=(2.15 * n, 3.0))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, n)
    ax.set_ylim(0, 1)
    ax.axis("off")
    w, h, y = 0.80, 0.40, 0.54
    for i, b in enumerate(blocks):
        cx = i + 0.5
        ax.add_patch(FancyBboxPatch((cx - w / 2, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.04",
                                    fc="#e8f0fb", ec="#2a5599", lw=1.4))
        ax.text(cx, y + h / 2, _mathtext(textwrap.fill(b["label"], 16)), ha="center", va="center",
                fontsize=13)
        if i > 0:
            arrow = FancyArrowPatch((cx - 1 + w / 2 + 0.02, y + h / 2), (cx - w / 2 - 0.02, y + h / 2),
                                    arrowstyle="-|>", mutation_scale=14, lw=1.3, color="#333333")
            ax.add_patch(arrow)
            if b["signal_in"]:
                ax.text(cx - 0.5, y + h / 2 + 0.05, _mathtext(b["signal_in"]), ha="center", va="bottom",
                        fontsize=16)
        if b["side"]:
            side = b["side"]
            incoming = side.startswith("←")
            text = side.lstrip("←→ ").strip()
            ax.text(cx, 0.12, _mathtext(textwrap.fill(text, 24)), ha="center",
                    va="center", fontsize=12, color="#333333",
                    bbox=dict(boxstyle="round,pad=0.3", fc="#fff7e6", ec="#c08a2c", lw=0.9))
            start, end = ((cx, 0.24), (cx, y - 0.02)) if incoming else ((cx, y - 0.02), (cx, 0.24))
            ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=12, lw=1.1,
                                         color="#c08a2c"))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="svg", metadata={"Date": None})


def _landing_page(root: Path, nbs: list[Path], errata: list[Path], unexecuted: list[str],
                  static: Path) -> str:
    title, intro, chain = _readme_parts(root)
    tmpl = (_HERE / "index.md").read_text(encoding="utf-8")
    if chain:
        block_diagram(chain, static / "block_diagram.svg")
    else:
        tmpl = re.sub(r"```\{figure\} _static/block_diagram\.svg.*?```\n", "", tmpl, flags=re.DOTALL)
    note = ""
    if unexecuted:
        which = ("all of them" if len(unexecuted) == len(nbs)
                 else ", ".join(f"`{u}`" for u in unexecuted))
        note = ("```{note}\nThis book was built from notebooks without stored outputs (" + which
                + "; the student release has none): their code is shown, not its results. Execute a "
                  "notebook (open it in Jupyter and run it) to see its figures and tables.\n```")
    outputs = ("the outputs stored when it was last executed (figures, tables, the capstone's "
               "animation and its interactive 3-D replay); nothing is re-executed to build the book") if not unexecuted else \
              "its code (the notebooks were not executed when the book was built)"
    subs = {
        "title": title,
        "note": note,
        "intro": intro,
        "diagram_alt": chain.replace("\n", " ") or "block diagram",
        "outputs": outputs,
        "chapters": "\n".join(nb.relative_to(root).with_suffix("").as_posix() for nb in nbs),
        "errata": "\n".join(p.relative_to(root).with_suffix("").as_posix() for p in errata),
    }
    return re.sub(r"\{\{(\w+)\}\}", lambda m: subs[m.group(1)], tmpl)


# --- staging ---------------------------------------------------------------------------------------

def _errata_files(root: Path) -> list[Path]:
    top = root / "notebooks" / "ERRATA.md"
    return ([top] if top.is_file() else []) + sorted((root / "notebooks" / "errata").glob("*.md"))


def stage(root: Path, src: Path, allow_unexecuted: bool = False) -> dict:
    """Write the book's Sphinx sources for the course tree ``root`` into ``src``.

    The chapters, the errata and the instructors' guide are copied under the paths they have in
    the course (so their relative links hold); ``index.md`` (the landing page: the README's
    introduction and its block diagram) and ``equations.md`` (:mod:`admit_course.book.equations`)
    are generated; ``conf.py`` and the local MathJax go beside them.
    """
    from .equations import index_markdown
    from .replays import REPLAY_FOLDER, write_replays

    nbs = chapters(root)
    problems = []
    unexecuted = []
    for nb in nbs:
        rel = nb.relative_to(root).as_posix()
        found = check_notebook(nb, rel, allow_unexecuted=allow_unexecuted)
        problems += found
        if allow_unexecuted and _unexecuted(nb):
            unexecuted.append(nb.name)
    if problems:
        raise BookError("the notebooks cannot make a book:\n  " + "\n  ".join(problems))
    errata = _errata_files(root)
    docs = errata + [p for p in (root / "docs" / "notation.md", root / "docs" / "instructors.md") if p.is_file()]
    src.mkdir(parents=True, exist_ok=True)
    for p in nbs + docs:
        dest = src / p.relative_to(root)
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, dest)
    # files the chapters and docs may show (images beside them), never other notebooks or pages
    for folder in (root / "notebooks", root / "docs"):
        for p in folder.rglob("*"):
            if (p.is_file() and p.suffix.lower() in {".png", ".gif", ".jpg", ".jpeg", ".svg"}
                    and ".ipynb_checkpoints" not in p.parts):
                dest = src / p.relative_to(root)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(p, dest)
    static = src / "_static"
    _copy_mathjax(static / "mathjax")
    # the chapters' 3-D replays, drawn from the runs their stored outputs carry (copied as they are
    # into the site by html_extra_path, beside the chapters)
    extra = src / EXTRA
    extra.mkdir(parents=True, exist_ok=True)
    replays = []
    for nb in nbs:
        rel = nb.relative_to(root).as_posix()
        try:
            replays += write_replays(nb, extra / "notebooks" / REPLAY_FOLDER, rel)
        except ValueError as exc:
            raise BookError(f"the notebooks cannot make a book:\n  {exc}") from None
    landing = _landing_page(root, nbs, errata, unexecuted, static)
    for page in ("notation", "instructors"):       # the reference pages the course has
        if not (root / "docs" / f"{page}.md").is_file():
            landing = landing.replace(f"docs/{page}\n", "")
    (src / "index.md").write_text(landing, encoding="utf-8")
    (src / "equations.md").write_text(index_markdown(root, nbs, [p for p in errata if p.parent.name == "errata"]),
                                      encoding="utf-8")
    shutil.copy2(_HERE / "conf.py", src / "conf.py")
    return {"chapters": [nb.name for nb in nbs], "unexecuted": unexecuted,
            "docs": [p.relative_to(root).as_posix() for p in docs],
            "replays": [Path(r["path"]).relative_to(extra).as_posix() for r in replays]}


def _unexecuted(nb: Path) -> bool:
    data = json.loads(nb.read_text(encoding="utf-8"))
    return any(c.get("cell_type") == "code" and "".join(c.get("source", [])).strip()
               and c.get("execution_count") is None for c in data.get("cells", []))


# --- Sphinx ---------------------------------------------------------------------------------------

def _cell_of_line(nb_path: Path, line: int) -> str:
    """The cell a myst-nb warning's line falls in: myst-nb numbers the lines of cell ``i``
    (0-based) from ``(i + 1) * 10000 + 1``."""
    try:
        cells = json.loads(nb_path.read_text(encoding="utf-8")).get("cells", [])
    except (OSError, ValueError):
        return ""
    i = line // 10000 - 1
    if not 0 <= i < len(cells):
        return ""
    c = cells[i]
    return (f"cell {i + 1} of {len(cells)} ({c.get('cell_type', '?')}"
            + (f", id {c['id']}" if c.get("id") else "") + f", line {max(line % 10000 - 1, 1)})")


def _explain(warnings: str, src: Path, root: Path) -> list[str]:
    out = []
    for line in warnings.splitlines():
        line = line.replace(str(src) + os.sep, "")
        if line.startswith("index.md:"):
            line = "index.md (the landing page, from README.md's introduction):" + line[len("index.md:"):]
        m = re.match(r"^(notebooks/[^:]+\.ipynb):(\d+):(.*)$", line)
        if m:
            where = _cell_of_line(root / m.group(1), int(m.group(2)))
            line = f"{m.group(1)}, {where}:{m.group(3)}" if where else line
        out.append(line)
    return [l for l in out if l.strip()]


def run_sphinx(src: Path, html: Path, doctrees: Path, root: Path, jobs: int | str = 1) -> None:
    warn = src.parent / "sphinx-warnings.txt"
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", "-n",
           "-j", str(jobs), "-w", str(warn), "-d", str(doctrees), str(src), str(html)]
    env = dict(os.environ, PYTHONHASHSEED="0", MPLBACKEND="Agg")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    warnings = warn.read_text(encoding="utf-8") if warn.is_file() else ""
    if proc.returncode != 0:
        lines = _explain(warnings or proc.stderr, src, root)
        if not lines:
            lines = (proc.stderr or proc.stdout).strip().splitlines()[-20:]
        raise BookError("Sphinx failed (warnings are errors):\n  " + "\n  ".join(lines))


# --- checks of the built site ----------------------------------------------------------------------

class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.imgs: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if a.get("name") and tag == "a":
            self.ids.add(a["name"])
        if tag == "img" and a.get("src"):
            self.imgs.append(a["src"])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        if tag == "link" and a.get("href") and a.get("rel") == "stylesheet":
            self.links.append(a["href"])
        if tag == "script" and a.get("src"):
            self.links.append(a["src"])


def _local(url: str) -> bool:
    s = urlsplit(url)
    return not s.scheme and not s.netloc and not url.startswith(("mailto:", "javascript:"))


def check_site(html: Path, docs: list[str]) -> list[str]:
    """Everything wrong with the built site ``html`` (empty list: fine): a page of ``docs``
    missing, an image that is not a non-empty file, an internal link (or stylesheet, script)
    to a missing file or anchor, a resource on another host."""
    problems = []
    for d in docs:
        if not (html / f"{d}.html").is_file():
            problems.append(f"page {d}.html was not written")
    parsed: dict[Path, _Links] = {}

    def parse(p: Path) -> _Links:
        if p not in parsed:
            ln = _Links()
            ln.feed(p.read_text(encoding="utf-8", errors="replace"))
            parsed[p] = ln
        return parsed[p]

    pages = sorted(p for p in html.rglob("*.html") if "_static" not in p.relative_to(html).parts)
    for page in pages:
        rel = page.relative_to(html).as_posix()
        ln = parse(page)
        for src in ln.imgs:
            if src.startswith("data:"):
                if len(src.split(",", 1)[-1]) < 16:
                    problems.append(f"{rel}: empty inline image")
                continue
            if not _local(src):
                problems.append(f"{rel}: image from another host: {src}")
                continue
            f = (page.parent / unquote(urlsplit(src).path)).resolve()
            if not f.is_file() or f.stat().st_size == 0:
                problems.append(f"{rel}: image {src} is missing or empty")
        for href in ln.links:
            if not _local(href):
                continue
            parts = urlsplit(href)
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            if not target.is_file():
                problems.append(f"{rel}: link {href} points at a missing file")
                continue
            if parts.fragment and target.suffix == ".html":
                if unquote(parts.fragment) not in parse(target).ids:
                    problems.append(f"{rel}: link {href}: no anchor #{parts.fragment}")
    return problems


# --- the output folder -----------------------------------------------------------------------------

def _prepare_out(out: Path, root: Path) -> Path:
    """Check that ``out`` can receive a book and make the temporary folder beside it."""
    out = Path(os.path.abspath(out))
    if out == root or out in root.parents:
        raise BookError(f"--out {out} would replace the course tree; choose a folder of its own")
    if out.exists() and not out.is_dir():
        raise BookError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise BookError(f"--out {out} is not empty and holds no book built by this command "
                        f"(no {MARKER}); choose a new or empty folder")
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BookError(f"--out {out}: cannot create {parent}: {exc.strerror or exc}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise BookError(f"--out {out}: {parent} is not writable")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.building-", dir=parent))
    except OSError as exc:
        raise BookError(f"--out {out}: cannot write in {parent}: {exc.strerror or exc}") from None
    return tmp


def _swap_in(html: Path, out: Path) -> None:
    """Rename ``html`` to ``out``; a previous book at ``out`` is renamed away first and removed
    after (so ``out`` is always either the old book or the new one)."""
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}-{time.monotonic_ns()}"
        os.rename(out, old)
    try:
        os.rename(html, out)
    except OSError:
        if old is not None:
            os.rename(old, out)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _fingerprint(root: Path, files: list[str]) -> dict[str, str]:
    return {f: hashlib.sha256((root / f).read_bytes()).hexdigest()[:16] for f in files}


def build_book(out: Path | str, root: Path | str | None = None, allow_unexecuted: bool = False,
               jobs: int | str = 1, log=print) -> BookResult:
    """Build the book of the course tree ``root`` (default :func:`course_root`) into ``out``.

    Raises :class:`BookError` with every problem found (nothing is written to ``out`` then).
    """
    t0 = time.perf_counter()
    root = course_root(root)
    out = Path(os.path.abspath(out))
    tmp = _prepare_out(out, root)
    try:
        src, html, doctrees = tmp / "src", tmp / "html", tmp / "doctrees"
        info = stage(root, src, allow_unexecuted=allow_unexecuted)
        log(f"book: {len(info['chapters'])} chapters staged from {root}; running Sphinx ...")
        run_sphinx(src, html, doctrees, root, jobs=jobs)
        docs = (["index", "equations"] + [f"notebooks/{Path(c).stem}" for c in info["chapters"]]
                + [str(Path(d).with_suffix("").as_posix()) for d in info["docs"]])
        problems = check_site(html, docs)
        if problems:
            raise BookError("the built site is incomplete:\n  " + "\n  ".join(problems))
        for junk in (".buildinfo", ".buildinfo.bak"):
            (html / junk).unlink(missing_ok=True)
        files = [f"notebooks/{c}" for c in info["chapters"]] + info["docs"] + ["README.md"]
        (html / MARKER).write_text(json.dumps({
            "built_from": str(root), "allow_unexecuted": allow_unexecuted,
            "unexecuted": info["unexecuted"], "sources": _fingerprint(root, files)}, indent=1) + "\n")
        pages = sum(1 for p in html.rglob("*.html") if "_static" not in p.relative_to(html).parts
                    and p.relative_to(html).as_posix() not in info["replays"])
        _swap_in(html, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return BookResult(out, pages, time.perf_counter() - t0, info["chapters"], info["unexecuted"], info["replays"])
