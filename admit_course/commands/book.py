"""``python -m admit_course book --out DIR [--allow-unexecuted] [--root ROOT] [--jobs N]``.

Builds the course as a book (Sphinx, myst-nb, sphinx-book-theme): the landing page is the README's
introduction with its block diagram, then every notebook of ``notebooks/`` in order as a chapter
with its *stored* outputs (figures, tables, the capstone's animation; nothing is executed), the
equation index (generated from the notebooks and the errata), the errata and the instructors'
guide. Math is rendered by a local MathJax; the site loads nothing from the network.

The build fails, exit status 2, naming the notebook and the cell, if a chapter has a cell that was
never executed (``--allow-unexecuted`` accepts that: the student release's notebooks have no
stored outputs), a stored error, an empty or missing figure; and on any Sphinx warning (a broken
cross-reference, a missing image). ``DIR`` is replaced only when the new book is complete (built
beside it, then renamed), and only if it is empty or a book built by this command.
See :mod:`admit_course.book.build`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from admit_course.commands import folder

HELP = "the course as a book (HTML): every notebook a chapter with its stored outputs, errata, equation index"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=folder, required=True, help="output folder of the HTML book")
    parser.add_argument("--root", type=Path, default=None,
                        help="the course's top folder (default: the tree this package is in)")
    parser.add_argument("--allow-unexecuted", action="store_true",
                        help="accept notebooks without stored outputs (the student release): "
                             "their chapters show the code only")
    parser.add_argument("--jobs", type=_jobs, default="1", help="Sphinx processes (a number or 'auto'; default 1)")


def _jobs(value: str) -> str:
    """``--jobs``: ``auto`` or a whole number >= 1, checked before anything is staged."""
    if value == "auto" or (value.isdigit() and int(value) >= 1):
        return value
    raise argparse.ArgumentTypeError(f"must be a whole number >= 1 or 'auto', got {value!r}")


def run(args) -> int:
    try:
        from admit_course.book.build import BookError, build_book
    except ModuleNotFoundError as exc:  # pragma: no cover - environment without Sphinx
        raise RuntimeError(f"the book needs {exc.name} (pip install -r environment.txt)") from None
    import importlib.util

    missing = [m for m in ("sphinx", "myst_nb", "sphinx_book_theme") if importlib.util.find_spec(m) is None]
    if missing:
        raise RuntimeError(f"the book needs {', '.join(missing)} (pip install -r environment.txt)")
    try:
        res = build_book(args.out, root=args.root, allow_unexecuted=args.allow_unexecuted, jobs=args.jobs)
    except BookError as exc:
        raise RuntimeError(f"book not built: {exc}") from None
    extra = ""
    if res.unexecuted:
        extra = "; without stored outputs: " + ("every chapter" if len(res.unexecuted) == len(res.chapters)
                                                 else ", ".join(res.unexecuted))
    print(f"book: {res.pages} pages ({len(res.chapters)} chapters) -> {res.out}/index.html "
          f"in {res.seconds:.0f} s{extra}")
    return 0
