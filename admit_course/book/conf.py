"""Sphinx configuration of the course's book (copied into the staged sources as ``conf.py``).

Nothing is executed (``nb_execution_mode = "off"``: the chapters show the outputs stored in the
executed notebooks) and nothing is fetched from the network when a page is read: MathJax is the
local copy staged under ``_static/mathjax`` (:func:`admit_course.book.build.mathjax_source`), the
theme's fonts and styles are its own files, and every theme option that would load a remote
resource (version switcher, analytics, launch buttons, repository and icon links) is off.
"""
project = "admit-course"
author = "the admit-course authors"
copyright = "the admit-course authors (MIT); the Baxter model © Rethink Robotics (BSD)"
language = "en"

extensions = ["myst_nb"]
root_doc = "index"
exclude_patterns = ["_build", "_extra", "**/.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]

# --- notebooks: the stored outputs, never a new execution ------------------------------------
nb_execution_mode = "off"
nb_execution_raise_on_error = True
nb_merge_streams = True
nb_output_stderr = "show"
nb_ipywidgets_js = {}          # no widget manager from a CDN (the chapters have no widgets)
nb_render_image_options = {}

# --- markdown: the notebooks' math and headings ---------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_dmath_double_inline = True
myst_heading_anchors = 3

# --- math: MathJax 3 from the staged local copy ---------------------------------------------
mathjax_path = "mathjax/tex-chtml.js"      # relative: inside _static/

# --- HTML ---------------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_title = "admit-course: force-sensorless admittance control with RBF networks"
html_static_path = ["_static"]
# copied as they are, beside the chapters: the 3-D replays drawn from the runs the chapters store
html_extra_path = ["_extra"]
html_copy_source = True           # the download button offers the chapter's notebook
html_show_sourcelink = False
html_last_updated_fmt = None
html_theme_options = {
    # sphinx-book-theme
    "home_page_in_toc": True,
    "show_navbar_depth": 1,
    "use_download_button": True,
    "use_fullscreen_button": True,
    "use_repository_button": False,
    "use_issues_button": False,
    "use_edit_page_button": False,
    "use_source_button": False,
    "launch_buttons": {},
    "repository_url": "",
    "show_toc_level": 2,
    # pydata-sphinx-theme: nothing remote
    "icon_links": [],
    "analytics": {},
    "switcher": None,
    "check_switcher": False,
    "show_version_warning_banner": False,
    "navbar_persistent": [],
    "primary_sidebar_end": [],
    "footer_start": ["copyright"],
    "footer_end": [],
}
suppress_warnings = []
# the colour scheme a first visit starts with (an empty one is a console error in the theme's JS)
html_context = {"default_mode": "auto"}
