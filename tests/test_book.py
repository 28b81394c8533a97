"""The course as a book (``python -m admit_course book``), checked in a real browser.

The book is built once (module fixture) from the executed notebooks; then every page is loaded in
Debian's headless chromium, driven through the DevTools protocol (``websocket-client``), and each
page must have: no console error, no uncaught exception, no failed load and no request to another
host (the book works offline); math rendered (every Sphinx math element holds MathJax output, no
MathJax error, no raw ``$$``/``\\(``/``\\[`` in the text outside code); every image decoded by
the browser with a non-zero size and its file non-empty (the capstone's GIF with more than one
frame); every internal link to an existing file and anchor. Screenshots of the landing page and of
the capstone chapter are saved (their folder is printed, copies go to ``/tmp/book_screens/``).

Bad input fails the build naming the notebook and the cell (an unexecuted notebook, a stored
error, a missing figure, a broken cross-reference), an unwritable ``--out`` is refused before
building, and a failed build leaves the previous book untouched. The student release builds its
own book (``--allow-unexecuted``, from the stripped notebooks) with no solution text, hidden test
or stored output of the instructor's in it.

Skips where Sphinx (or myst-nb, sphinx-book-theme) is not importable, and the browser tests where
no chromium is installed.
"""
from __future__ import annotations

import base64
import html.parser
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_nb")
pytest.importorskip("sphinx_book_theme")

from admit_course.book.build import MARKER, BookError, build_book  # noqa: E402
from admit_course.book.replays import REPLAY_FOLDER, REPLAY_KEY, sampled_run  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCREENS = Path("/tmp/book_screens")
CHROMIUM = next((shutil.which(c) for c in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(c)), None)
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="no chromium installed")


def _chapters() -> list[Path]:
    return sorted((ROOT / "notebooks").glob("[0-9][0-9]*_*.ipynb"))


def _executed() -> bool:
    """The notebooks carry stored outputs (not so in the student release, which strips them)."""
    return any(c.get("execution_count") for nb in _chapters()
               for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code")


@pytest.fixture(scope="module")
def book(tmp_path_factory) -> Path:
    if not _executed():
        pytest.skip("notebooks without stored outputs (the student release): its book is built with "
                    "--allow-unexecuted")
    out = tmp_path_factory.mktemp("book") / "site"
    t0 = time.perf_counter()
    res = build_book(out, root=ROOT, log=lambda *a: None)
    print(f"\nbook built in {time.perf_counter() - t0:.1f} s: {res.pages} pages -> {out}")
    return out


# --- the site, read from disk --------------------------------------------------------------------

def test_every_chapter_errata_guide_and_index_are_pages(book):
    for nb in _chapters():
        assert (book / "notebooks" / f"{nb.stem}.html").is_file(), nb.name
    for p in ["index", "equations", "notebooks/ERRATA", "docs/instructors",
              *[f"notebooks/errata/{f.stem}" for f in (ROOT / "notebooks" / "errata").glob("*.md")]]:
        assert (book / f"{p}.html").is_file(), p
    assert (book / MARKER).is_file()
    # in order: the landing page's table of contents lists the chapters 00, 01, ... 09
    index = (book / "index.html").read_text()
    pos = [index.find(f'href="notebooks/{nb.stem}.html"') for nb in _chapters()]
    assert all(p > 0 for p in pos) and pos == sorted(pos)
    assert "block_diagram.svg" in index


def test_chapters_show_their_stored_outputs(book):
    """Every figure stored in a notebook is on its page (myst-nb renders stored outputs; the
    build executes nothing), the capstone's animation included."""
    for nb_path in _chapters():
        nb = json.loads(nb_path.read_text())
        n_fig = sum(1 for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
                    if any(k in o.get("data", {}) for k in ("image/png", "image/gif")))
        page = (book / "notebooks" / f"{nb_path.stem}.html").read_text()
        imgs = re.findall(r'<img[^>]+src="(\.\./_images/[^"]+)"', page)
        assert len(imgs) >= n_fig, f"{nb_path.name}: {n_fig} stored figures, {len(imgs)} on the page"
        if any("image/gif" in o.get("data", {}) for c in nb["cells"] for o in c.get("outputs", [])):
            assert any(i.endswith(".gif") for i in imgs), f"{nb_path.name}: the animation is missing"


def test_equation_index_is_generated_from_the_notebooks_and_errata(book):
    from admit_course.book.equations import parse_mentions

    page = (book / "equations.html").read_text()
    # every erratum entry of the errata lists is in the index, with a link to its entry
    entries = [m.group(1) for f in (ROOT / "notebooks" / "errata").glob("*.md")
               for m in re.finditer(r"^## (E\d+\.\d+):", f.read_text(), re.MULTILINE)]
    assert entries
    for e in entries:
        assert re.search(rf'href="notebooks/errata/\w+\.html#e{e[1:].replace(".", "-")}-[^"]*">'
                         rf'<span[^>]*>{re.escape(e)}</span>', page), e
    # an equation a chapter's heading names is indexed with a link into that chapter
    assert 'href="notebooks/04_admittance.html#' in page
    assert [m.labels for _, _, m in parse_mentions("eqs. (13)–(17) and eq. 21)")] == [
        ("13", "14", "15", "16", "17"), ("21",)]


def test_release_line_for_ci_is_documented():
    readme = (ROOT / "README.md").read_text()
    assert "## The course as a book" in readme and "--allow-unexecuted" in readme


# --- bad input -----------------------------------------------------------------------------------

def _tiny_course(tmp: Path, cells: list, name: str = "00_tiny.ipynb") -> Path:
    import nbformat as nbf

    root = tmp / "course"
    (root / "notebooks" / "errata").mkdir(parents=True)
    (root / "README.md").write_text("# tiny\n\nA course. As a block diagram, in words: *a → b → c*.\n\n"
                                    "Errata: [notebooks/ERRATA.md](notebooks/ERRATA.md).\n\n## Set up\n")
    (root / "notebooks" / "ERRATA.md").write_text("# Errata\n\n[list](errata/one.md)\n")
    (root / "notebooks" / "errata" / "one.md").write_text("# One\n\n## E1.1: eq. (3) — a sign\n\n"
                                                          "- **Printed:** x\n")
    nb = nbf.v4.new_notebook()
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.cells = cells
    nbf.write(nb, root / "notebooks" / name)
    return root


def _code(src, outputs=(), executed=True, tags=()):
    import nbformat as nbf

    c = nbf.v4.new_code_cell(src)
    c.execution_count = 1 if executed else None
    c.outputs = list(outputs)
    if tags:
        c.metadata["tags"] = list(tags)
    return c


def _md(src):
    import nbformat as nbf

    return nbf.v4.new_markdown_cell(src)


def _stdout(text):
    import nbformat as nbf

    return nbf.v4.new_output("stream", name="stdout", text=text)


def test_unexecuted_notebook_fails_naming_it(tmp_path):
    root = _tiny_course(tmp_path, [_md("# 00 Tiny"), _code("x = 1", executed=False)])
    with pytest.raises(BookError, match=r"notebooks/00_tiny\.ipynb: no stored outputs"):
        build_book(tmp_path / "out", root=root, log=lambda *a: None)
    assert not (tmp_path / "out").exists()
    # the student release's way: accepted, and said so on the landing page
    res = build_book(tmp_path / "out", root=root, allow_unexecuted=True, log=lambda *a: None)
    assert res.unexecuted == ["00_tiny.ipynb"]
    assert "without stored outputs" in (res.out / "index.html").read_text()


def test_partly_executed_and_failed_cells_are_named(tmp_path):
    import nbformat as nbf

    err = nbf.v4.new_output("error", ename="ZeroDivisionError", evalue="division by zero", traceback=[])
    root = _tiny_course(tmp_path, [_md("# 00 Tiny\n\n## 1. First"), _code("print(1)", [_stdout("1\n")]),
                                   _code("1/0", [err]), _code("y = 2", executed=False),
                                   _code("raise ValueError", [err], tags=["raises-exception"])])
    with pytest.raises(BookError) as info:
        build_book(tmp_path / "out", root=root, log=lambda *a: None)
    msg = str(info.value)
    assert re.search(r"00_tiny\.ipynb, cell 3 of 5 \(id [\w-]+\), under '1\. First': failed when the notebook "
                     r"was executed: ZeroDivisionError: division by zero", msg), msg
    assert "cell 4 of 5" in msg and "not executed" in msg
    assert "cell 5 of 5" not in msg        # a cell tagged raises-exception may store its error


def test_missing_figure_and_broken_reference_fail_naming_the_cell(tmp_path):
    root = _tiny_course(tmp_path, [_md("# 00 Tiny\n\n![a figure](figs/none.png)"), _code("x = 1")])
    with pytest.raises(BookError, match=r"00_tiny\.ipynb, cell 1 of 2 \(id [\w-]+\).*missing figure figs/none\.png"):
        build_book(tmp_path / "out", root=root, log=lambda *a: None)
    shutil.rmtree(tmp_path / "course")
    root = _tiny_course(tmp_path, [_md("# 00 Tiny"), _code("x = 1"),
                                   _md("## 1. More\n\nSee [the list](nowhere.md) and {ref}`no-such-label`.")])
    with pytest.raises(BookError) as info:
        build_book(tmp_path / "out", root=root, log=lambda *a: None)
    msg = str(info.value)
    assert re.search(r"notebooks/00_tiny\.ipynb, cell 3 of 3 \(markdown.*nowhere\.md", msg), msg
    assert "no-such-label" in msg
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out.building-*"))


def test_tiny_course_builds_its_output_folder_checked_first_and_replaced_atomically(tmp_path):
    root = _tiny_course(tmp_path, [_md("# 00 Tiny\n\nEq. (3), $x^2$."), _code("print(1)", [_stdout("1\n")])])
    (tmp_path / "file").write_text("x")
    t0 = time.perf_counter()
    with pytest.raises(BookError, match="cannot create|not writable|cannot write"):
        build_book(tmp_path / "file" / "book", root=root, log=lambda *a: None)
    assert time.perf_counter() - t0 < 5            # refused before anything was built
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(BookError, match="not empty and holds no book"):
        build_book(tmp_path / "other", root=root, log=lambda *a: None)
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"
    if os.geteuid() != 0:                            # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        try:
            with pytest.raises(BookError, match="not writable|cannot write"):
                build_book(ro / "book", root=root, log=lambda *a: None)
        finally:
            ro.chmod(0o755)
    # a rebuild replaces a book; a failed build leaves it as it was
    out = tmp_path / "out"
    res = build_book(out, root=root, log=lambda *a: None)
    assert (res.out / "notebooks" / "00_tiny.html").is_file() and res.unexecuted == []
    stamp = (out / MARKER).read_text()
    nb = root / "notebooks" / "00_tiny.ipynb"
    data = json.loads(nb.read_text())
    data["cells"][1]["execution_count"] = None
    nb.write_text(json.dumps(data))
    with pytest.raises(BookError):
        build_book(out, root=root, log=lambda *a: None)
    assert (out / MARKER).read_text() == stamp and (out / "index.html").is_file()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".out")) == []


def test_command_line_reports_a_bad_notebook(tmp_path):
    root = _tiny_course(tmp_path, [_md("# 00 Tiny"), _code("x = 1", executed=False)])
    proc = subprocess.run([sys.executable, "-m", "admit_course", "book", "--root", str(root),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "00_tiny.ipynb: no stored outputs" in proc.stderr


# --- the student release's own book -----------------------------------------------------------------

class _Text(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.parts: list[str] = []

    def handle_data(self, data):
        self.parts.append(data)


_MARKER = re.compile(r"^[ \t]*#[ \t]*(BEGIN|END)[ \t]+SOLUTION[ \t]*$", re.MULTILINE)


def _norm(text: str) -> str:
    return "\n".join(l.strip() for l in text.splitlines() if l.strip())


def test_student_release_builds_its_own_book_without_solutions(tmp_path):
    from admit_course.grading.release import EXERCISE_TAGS, HIDDEN_SENTINEL, solution_blocks

    if not (ROOT / "tests" / "exercises_hidden").is_dir():
        pytest.skip("not the instructor's tree (a release is built from it)")
    dest = tmp_path / "release"
    subprocess.run([sys.executable, "-m", "admit_course.grading", "release", str(dest)], check=True,
                   capture_output=True, text=True)
    out = tmp_path / "release-book"
    env = dict(os.environ, PYTHONPATH=str(dest), MPLBACKEND="Agg")
    # exactly what .ci/release_check runs in the release (its own copy of the package)
    proc = subprocess.run([sys.executable, "-m", "admit_course", "book", "--out", str(out),
                           "--allow-unexecuted"], cwd=dest, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / MARKER).read_text())["built_from"] == str(dest.resolve())
    for nb in _chapters():
        assert (out / "notebooks" / f"{nb.stem}.html").is_file()
    # nothing of the instructor's: no solution block, no hidden test, no stored output
    blocks = [(_norm(b), p.name) for p in sorted((ROOT / "admit_course" / "exercises").glob("ex*.py"))
              for b in solution_blocks(p.read_text()) if _norm(b)]
    assert blocks
    outputs = []      # what the solved exercise cells printed (and their code does not say)
    for nb in _chapters():
        cells = json.loads(nb.read_text())["cells"]
        code = "\n".join("".join(c["source"]) for c in cells)
        for c in cells:
            if set(c.get("metadata", {}).get("tags", [])) & set(EXERCISE_TAGS):
                for o in c.get("outputs", []):
                    text = "".join(o.get("text", "")) or "".join(o.get("data", {}).get("text/plain", ""))
                    outputs += [l.strip() for l in text.splitlines() if len(l.strip()) > 20
                                and l.strip() not in code]
    assert outputs, "the instructor's notebooks store the exercise cells' outputs"
    images = [p for p in (out / "_images").glob("*")] if (out / "_images").exists() else []
    assert [p.name for p in images] == ["block_diagram.svg"] or not images   # no stored figure
    for p in sorted(out.rglob("*")):
        if not p.is_file() or p.suffix not in {".html", ".txt", ".ipynb", ".js", ".md", ".json"}:
            continue
        raw = p.read_text(errors="replace")
        if p.suffix == ".html":
            t = _Text()
            t.feed(raw)
            raw = "".join(t.parts)
        text = _norm(raw)
        rel = p.relative_to(out)
        assert HIDDEN_SENTINEL not in raw, rel
        assert not _MARKER.search(raw), rel
        for b, origin in blocks:
            assert b not in text, f"solution of {origin} in {rel}"
        if "_static" not in rel.parts:
            for line in outputs:
                assert line not in raw, f"stored exercise output in {rel}: {line!r}"
        if p.suffix == ".ipynb":
            nb = json.loads(p.read_text())
            assert not any(c.get("outputs") for c in nb["cells"] if c["cell_type"] == "code"), rel


# --- in the browser -----------------------------------------------------------------------------------

class _Chromium:
    """Headless chromium and one page, driven through the DevTools protocol."""

    def __init__(self, profile: Path):
        import websocket  # websocket-client

        # chromium's own temporary files (its singleton socket's folder, which it leaves behind when
        # stopped) in a folder of their own, removed by close(); a short path under the system's
        # temporary folder, as a socket's path is limited to 107 bytes
        self.scratch = Path(tempfile.mkdtemp(prefix="admit_chromium_"))
        self.proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--mute-audio", f"--user-data-dir={profile}",
             "--remote-debugging-port=0", "--remote-allow-origins=*", "--window-size=1400,1800",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            env={**os.environ, "TMPDIR": str(self.scratch)})
        url = None
        deadline = time.time() + 30
        while time.time() < deadline and url is None:
            line = self.proc.stderr.readline()
            m = re.search(r"DevTools listening on (ws://\S+)", line)
            if m:
                url = m.group(1)
            elif not line and self.proc.poll() is not None:
                break
        if url is None:
            self.close()
            pytest.skip("chromium did not start its DevTools endpoint")
        self.ws = websocket.create_connection(url, timeout=60, suppress_origin=True)
        self.id = 0
        self.events: list[dict] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable", session=True)
        self.call("Emulation.setDeviceMetricsOverride", session=True, width=1400, height=1800,
                  deviceScaleFactor=1, mobile=False)

    def call(self, method: str, session: bool = False, **params):
        self.id += 1
        msg = {"id": self.id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self.id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, name: str, timeout: float = 30):
        deadline = time.time() + timeout
        for ev in self.events:
            if ev.get("method") == name:
                return ev
        while time.time() < deadline:
            self.ws.settimeout(max(deadline - time.time(), 0.1))
            try:
                ev = json.loads(self.ws.recv())
            except Exception:  # noqa: BLE001 - a timeout
                break
            self.events.append(ev)
            if ev.get("method") == name:
                return ev
        raise TimeoutError(name)

    def evaluate(self, expr: str):
        res = self.call("Runtime.evaluate", session=True, expression=expr, awaitPromise=True,
                        returnByValue=True, timeout=60000)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expr[:60]}: {res['exceptionDetails']}")
        return res["result"].get("value")

    def load(self, url: str) -> list[dict]:
        """Navigate to ``url``, wait for its load and for MathJax; the events it produced."""
        self.events = []
        self.call("Page.navigate", session=True, url=url)
        self.wait_event("Page.loadEventFired")
        self.evaluate("(window.MathJax && MathJax.startup && MathJax.startup.promise) "
                      "? MathJax.startup.promise.then(() => true) : Promise.resolve(false)")
        self.evaluate("new Promise(r => setTimeout(r, 150))")
        return list(self.events)

    def screenshot(self, path: Path) -> None:
        data = self.call("Page.captureScreenshot", session=True, format="png")["data"]
        path.write_bytes(base64.b64decode(data))

    def close(self):
        try:
            self.ws.close()
        except Exception:  # noqa: BLE001
            pass
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
        shutil.rmtree(self.scratch, ignore_errors=True)


_PAGE_FACTS = r"""
(() => {
  const skip = new Set(['PRE', 'CODE', 'SCRIPT', 'STYLE', 'MJX-CONTAINER', 'MJX-ASSISTIVE-MML', 'TEXTAREA']);
  const parts = [];
  const walk = (n) => {
    if (n.nodeType === Node.TEXT_NODE) { parts.push(n.textContent); return; }
    if (n.nodeType !== Node.ELEMENT_NODE || skip.has(n.tagName)) return;
    if (n.classList && (n.classList.contains('highlight') || n.classList.contains('output'))) return;
    for (const c of n.childNodes) walk(c);
  };
  walk(document.body);
  const math = Array.from(document.querySelectorAll('.math'));
  return {
    text: parts.join(''),
    math: math.length,
    mathRendered: math.filter(e => e.querySelector('mjx-container')).length,
    mjx: document.querySelectorAll('mjx-container').length,
    mathErrors: Array.from(document.querySelectorAll('mjx-merror')).map(e => e.textContent).slice(0, 5),
    images: Array.from(document.images).map(i => ({src: i.getAttribute('src'), url: i.src,
                                                  w: i.naturalWidth, h: i.naturalHeight, ok: i.complete})),
    links: Array.from(document.querySelectorAll('a[href], link[href]')).map(a => a.href),
    title: document.title,
  };
})()
"""


class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k == "id" or (tag == "a" and k == "name"):
                self.ids.add(v)


def _ids(path: Path, cache: dict) -> set:
    if path not in cache:
        p = _Ids()
        p.feed(path.read_text(errors="replace"))
        cache[path] = p.ids
    return cache[path]


def _problems(events: list[dict]) -> list[str]:
    out = []
    for ev in events:
        m, p = ev.get("method"), ev.get("params", {})
        if m == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append(f"uncaught: {d.get('exception', {}).get('description') or d.get('text')}")
        elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append("console.error: " + " ".join(str(a.get("value", a.get("description", "")))
                                                     for a in p.get("args", [])))
        elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            out.append(f"log error: {p['entry'].get('text')} {p['entry'].get('url', '')}")
        elif m == "Network.loadingFailed" and not p.get("canceled"):
            out.append(f"load failed: {p.get('errorText')} (request {p.get('requestId')})")
        elif m == "Network.requestWillBeSent":
            url = p.get("request", {}).get("url", "")
            if not url.startswith(("file://", "data:", "about:", "blob:")):
                out.append(f"network request: {url}")
    return out


@needs_chromium
def test_every_page_in_chromium(book, tmp_path_factory):
    from PIL import Image

    pytest.importorskip("websocket")
    shots = tmp_path_factory.mktemp("book_screens")
    pages = sorted(p for p in book.rglob("*.html") if "_static" not in p.relative_to(book).parts
                   and "_sources" not in p.relative_to(book).parts and REPLAY_FOLDER not in p.relative_to(book).parts)
    assert len(pages) >= len(_chapters()) + 6
    browser = _Chromium(tmp_path_factory.mktemp("chromium-profile"))
    with_math = {f"notebooks/{nb.stem}.html" for nb in _chapters()
                 if any("$" in "".join(c["source"]) for c in json.loads(nb.read_text())["cells"]
                        if c["cell_type"] == "markdown")}
    assert with_math
    ids: dict = {}
    failures: list[str] = []
    seen_gif = False
    try:
        for page in pages:
            rel = page.relative_to(book).as_posix()
            events = browser.load(page.as_uri())
            facts = browser.evaluate(_PAGE_FACTS)
            failures += [f"{rel}: {p}" for p in _problems(events)]
            # math: rendered by MathJax, none left raw, no TeX error
            if facts["math"]:
                if facts["mathRendered"] != facts["math"]:
                    failures.append(f"{rel}: {facts['math'] - facts['mathRendered']} of {facts['math']} "
                                    f"math elements not rendered")
                if facts["mathErrors"]:
                    failures.append(f"{rel}: MathJax errors {facts['mathErrors']}")
            for raw in ("$$", "\\(", "\\[", "\\begin{"):
                if raw in facts["text"]:
                    i = facts["text"].index(raw)
                    failures.append(f"{rel}: raw {raw!r} in the text: …{facts['text'][max(i - 40, 0):i + 40]!r}…")
            raw_tex = re.search(r"\$[^$\n]{0,120}?[\\_^{][^$\n]{0,120}?\$", facts["text"])
            if raw_tex:
                failures.append(f"{rel}: raw TeX in the text: {raw_tex.group()!r}")
            if rel in with_math and not facts["math"]:
                failures.append(f"{rel}: the chapter has math, the page none")
            # images: decoded by the browser, files non-empty
            for img in facts["images"]:
                if not img["ok"] or img["w"] == 0 or img["h"] == 0:
                    failures.append(f"{rel}: image {img['src']} not displayed")
                if img["url"].startswith("file://"):
                    f = Path(unquote(urlsplit(img["url"]).path))
                    if not f.is_file() or f.stat().st_size == 0:
                        failures.append(f"{rel}: image {img['src']} missing or empty")
                    elif f.suffix == ".gif":
                        seen_gif = True
                        with Image.open(f) as im:
                            if getattr(im, "n_frames", 1) < 2:
                                failures.append(f"{rel}: the animation {img['src']} has one frame")
            # internal links: the file, and the anchor in it
            for url in facts["links"]:
                s = urlsplit(url)
                if s.scheme != "file":
                    continue
                f = Path(unquote(s.path))
                if not f.exists():
                    failures.append(f"{rel}: link to missing {f.relative_to(book) if book in f.parents else f}")
                elif s.fragment and f.suffix == ".html" and unquote(s.fragment) not in _ids(f, ids):
                    failures.append(f"{rel}: link to missing anchor {f.name}#{s.fragment}")
            if rel in ("index.html", "notebooks/09_admittance_experiment.html"):
                if rel == "index.html":
                    assert facts["images"] and facts["images"][0]["src"].endswith("block_diagram.svg")
                else:
                    assert facts["mjx"] > 0
                name = "landing.png" if rel == "index.html" else "chapter09.png"
                browser.screenshot(shots / name)
                if rel != "index.html":        # and the capstone's animation, scrolled into view
                    browser.evaluate("document.querySelector('img[src$=\\'.gif\\']').scrollIntoView({block: 'center'})")
                    browser.evaluate("new Promise(r => setTimeout(r, 300))")
                    browser.screenshot(shots / "chapter09_animation.png")
    finally:
        browser.close()
    assert seen_gif, "no page shows the capstone's animation"
    assert not failures, "\n".join(failures[:40])
    SCREENS.mkdir(parents=True, exist_ok=True)
    for f in sorted(shots.glob("*.png")):
        assert f.stat().st_size > 10_000, f
        shutil.copy2(f, SCREENS / f.name)
    print(f"\nscreenshots: {shots} (copies in {SCREENS})")


# --- the capstone's interactive 3-D replay ----------------------------------------------------------

CAPSTONE = "09_admittance_experiment"


def _stored_replays(nb_path: Path) -> list[dict]:
    return [o["metadata"][REPLAY_KEY] for c in json.loads(nb_path.read_text())["cells"] if c["cell_type"] == "code"
            for o in c.get("outputs", []) if REPLAY_KEY in o.get("metadata", {})]


def test_capstone_chapter_links_its_replay_drawn_from_its_run(book):
    """The capstone chapter stores the run it shows (sampled ``q``, ``q_d``); the book draws the
    replay from it and the chapter's page links to it; the page loads nothing from anywhere."""
    from admit_course.experiments import load_config

    nb = ROOT / "notebooks" / f"{CAPSTONE}.ipynb"
    stored = _stored_replays(nb)
    assert len(stored) == 1, f"{nb.name}: {len(stored)} stored replays"
    data = stored[0]
    # a real capstone run: the configured arm and duration, the operator's wave moving the joints
    cfg = load_config("teleop")
    assert data["arm"] == cfg["arm"] and data["active"] == list(cfg["active"])
    run = sampled_run(data)
    assert abs(run.t[-1] - run.t[0] - cfg["duration"]) < 0.05
    assert run["q"].shape == (run.t.size, 7) and (np.ptp(run["q"], axis=0) >= 0.3).sum() >= 3
    page = (book / "notebooks" / f"{CAPSTONE}.html").read_text()
    href = f"{REPLAY_FOLDER}/{data['name']}"
    assert re.search(rf'<a class="admit-course-replay" href="{re.escape(href)}"', page), href
    replay = book / "notebooks" / href
    text = replay.read_text()
    assert replay.stat().st_size > 100_000 and "new MeshCat.Viewer" in text
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)    # self-contained
    # the scene's commands: each body's link, its placement and its joint, two paths, the animation
    assert text.count("handle_command_bytearray(new Uint8Array(b))") >= 3 * len(data["active"]) + 2 + 1


def test_a_stored_replay_becomes_a_page_and_a_broken_one_fails_naming_its_cell(tmp_path):
    """A tiny chapter whose output carries a replay's samples gets the page beside it, linked; samples
    that are not a replay's fail the build naming the notebook and the cell."""
    import nbformat as nbf

    from admit_course.book.replays import ReplayLink, replay_samples
    from admit_course.loop.simulate import SimResult

    t = np.arange(0.0, 1.0, 1e-3)
    q = 0.3 * np.sin(2 * np.pi * t)[:, None] * np.ones(7)
    joints = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]
    data = replay_samples(SimResult(t, {"q": q, "q_d": q}), "tiny_replay.html", "right", joints, "right_gripper")
    bundle, meta = ReplayLink(data, {"frames": 15, "bytes": 1e6})._repr_mimebundle_()
    out = nbf.v4.new_output("display_data", data=bundle, metadata=meta)
    root = _tiny_course(tmp_path, [_md("# 00 Tiny"), _code("show_replay(...)", [out])])
    res = build_book(tmp_path / "out", root=root, log=lambda *a: None)
    assert res.replays == [f"notebooks/{REPLAY_FOLDER}/tiny_replay.html"]
    page = (res.out / "notebooks" / "00_tiny.html").read_text()
    assert f'href="{REPLAY_FOLDER}/tiny_replay.html"' in page
    assert "new MeshCat.Viewer" in (res.out / res.replays[0]).read_text()
    shutil.rmtree(root)
    del meta[REPLAY_KEY]["q_d"]
    root = _tiny_course(tmp_path, [_md("# 00 Tiny"), _code("print(1)", [_stdout("1\n")]),
                                   _code("show_replay(...)", [nbf.v4.new_output("display_data", data=bundle,
                                                                                metadata=meta)])])
    with pytest.raises(BookError, match=r"notebooks/00_tiny\.ipynb, cell 3: not a replay's samples \(missing q_d\)"):
        build_book(tmp_path / "out2", root=root, log=lambda *a: None)


_SCENE = r"""
(() => {
  const gl = viewer.renderer.getContext();
  let meshes = 0, lines = 0;
  const run = viewer.scene.getObjectByName('run');
  if (run) run.traverse(o => { if (o.isMesh) meshes++; if (o.isLine) lines++; });
  return {webgl: gl ? gl.constructor.name : null, lost: gl ? gl.isContextLost() : true,
          width: viewer.renderer.domElement.width, meshes: meshes, lines: lines};
})()
"""


def _arm_pixels(png: Path) -> np.ndarray:
    """Where the screenshot shows the replay's arm: its red links (the sky, the grid and the paths
    are blue, grey or thin)."""
    from PIL import Image

    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > g + 60) & (r > b + 60)


#: seconds the replay test waits at most for the arm to move (one second on an idle machine)
PLAY_WAIT = 10


@needs_chromium
def test_capstone_replay_draws_in_chromium(book, tmp_path):
    """Headless chromium, offline: the replay page builds its WebGL scene (the arm's bodies and the
    gripper's two paths), draws the arm (red pixels on the screenshot) and plays the run (a tenth of
    the arm's pixels change between two screenshots, within PLAY_WAIT s: a page that does not play
    fails); the same page without its scene draws no arm, so the pixel check can fail."""
    pytest.importorskip("websocket")
    data = _stored_replays(ROOT / "notebooks" / f"{CAPSTONE}.ipynb")[0]
    replay = book / "notebooks" / REPLAY_FOLDER / data["name"]
    empty = tmp_path / "empty_replay.html"
    text = replay.read_text()
    empty.write_text(re.sub(r'fetch\("data:application/octet-binary;base64,[^"]*"\)[^\n]*\n', "", text))
    assert empty.stat().st_size < replay.stat().st_size
    browser = _Chromium(tmp_path / "profile")
    try:
        events = browser.load(replay.as_uri())
        browser.evaluate("new Promise(r => setTimeout(r, 1500))")
        problems = _problems(browser.events)
        scene = browser.evaluate(_SCENE)
        browser.screenshot(tmp_path / "replay_a.png")
        a = _arm_pixels(tmp_path / "replay_a.png")
        # the page plays the run in real time; a loaded machine renders fewer frames a second, so
        # the second screenshot is taken each second until the arm has moved (at most PLAY_WAIT s)
        for waited in range(1, PLAY_WAIT + 1):
            browser.evaluate("new Promise(r => setTimeout(r, 1000))")
            browser.screenshot(tmp_path / "replay_b.png")
            if int((a ^ _arm_pixels(tmp_path / "replay_b.png")).sum()) >= 0.1 * a.sum():
                break
        browser.load(empty.as_uri())
        browser.evaluate("new Promise(r => setTimeout(r, 1000))")
        browser.screenshot(tmp_path / "replay_empty.png")
    finally:
        browser.close()
    assert events and not problems, problems
    assert scene["webgl"] in ("WebGL2RenderingContext", "WebGLRenderingContext") and not scene["lost"], scene
    assert scene["meshes"] >= 2 * len(data["active"]) and scene["lines"] >= 2, scene
    b = _arm_pixels(tmp_path / "replay_b.png")
    moved = int((a ^ b).sum())
    print(f"\nreplay: {scene}; arm pixels {int(a.sum())} and {int(b.sum())} of {a.size}, {moved} changed in {waited} s; "
          f"without the scene: {int(_arm_pixels(tmp_path / 'replay_empty.png').sum())}")
    assert a.sum() >= 1e-3 * a.size and b.sum() >= 1e-3 * b.size          # the arm is drawn
    assert moved >= 0.1 * a.sum()                                       # and it moves: the run plays
    assert _arm_pixels(tmp_path / "replay_empty.png").sum() < 1e-4 * a.size
    SCREENS.mkdir(parents=True, exist_ok=True)
    shutil.copy2(tmp_path / "replay_a.png", SCREENS / "capstone_replay.png")
