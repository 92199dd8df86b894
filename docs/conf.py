"""Sphinx configuration of pantosim's documentation site.

The pages are Markdown (MyST). The case-file, output and preset references are generated from
the code into ``reference/_generated/`` at every build (``pantosim.reference``), so that they
cannot drift; the command line comes from click (sphinx-click), the Python API from the
numpy-style docstrings (autodoc and numpydoc). Build with warnings as errors:
``sphinx-build -W --keep-going -b html docs docs/_build/html``.
"""

from pathlib import Path

from pantosim import __version__
from pantosim.reference import PAGES

project = "pantosim"
author = "the pantosim developers"
copyright = "2026, the pantosim developers"  # noqa: A001 (Sphinx's name)
release = version = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc", "sphinx_click"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
myst_enable_extensions = ["colon_fence", "deflist"]  # formulas in Unicode: the site reads offline
myst_heading_anchors = 3
smartquotes = False  # "--set" stays two hyphens, quotes stay straight (they are code more often than prose)
numpydoc_show_class_members = False
autodoc_member_order = "bysource"
autodoc_typehints = "signature"


html_theme = "pydata_sphinx_theme"
html_title = f"pantosim {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2, "secondary_sidebar_items": ["page-toc"]}
html_static_path = []

GENERATED = Path(__file__).parent / "reference" / "_generated"


def _write_generated(app):
    GENERATED.mkdir(parents=True, exist_ok=True)
    for name, page in PAGES.items():
        target = GENERATED / name
        text = page()
        if not target.exists() or target.read_text(encoding="utf-8") != text:  # unchanged: no rebuild
            target.write_text(text, encoding="utf-8")


def setup(app):
    app.connect("builder-inited", _write_generated)
