"""The course as a book: every notebook a chapter, with its stored outputs, built by Sphinx.

- :mod:`admit_course.book.build`: the checks of the notebooks, the staging of the book's sources
  (chapters, errata, the instructors' guide, the landing page from the README, the equation
  index) and the Sphinx build into a temporary folder beside ``--out``, renamed into place;
- :mod:`admit_course.book.equations`: the chapter-to-equation index, scanned from the notebooks'
  markdown ("eq. (N)", "eqs. (N)–(M)", ...) and the errata entries (E*.*);
- ``conf.py``: the Sphinx configuration (myst-nb with ``nb_execution_mode = "off"``,
  sphinx-book-theme, MathJax from a local copy), copied into the staged sources;
- ``index.md``: the landing page's template.

``python -m admit_course book --out DIR`` runs it (:mod:`admit_course.commands.book`).
"""
