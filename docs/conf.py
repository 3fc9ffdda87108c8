"""Sphinx configuration of the dualkin documentation.

Build (from the repository root, warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The API reference is generated from the docstrings (autosummary + numpydoc); the gallery
runs every ``examples/plot_*.py`` at build time (sphinx-gallery) and shows its figures; the
CLI reference is generated from the ``dualkin`` parser (``_dualkin_sphinx.py``, which also
turns API names in the guides into links); formulas are typeset by MathJax.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "src"))  # document (and run the gallery on) this checkout
sys.path.insert(0, str(DOCS))  # the gallery's figure scraper
os.environ.setdefault("MPLBACKEND", "Agg")

import dualkin  # noqa: E402

project = "dualkin"
author = "the dualkin developers"
copyright = "the dualkin developers, BSD-3-Clause"
release = dualkin.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",  # the theory's formulas, typeset in the browser
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "_dualkin_sphinx",  # the CLI reference from the parser; API names in guides as links
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "sg_execution_times.rst", "auto_examples/*.ipynb",
                    "**/*.md5", "**/*.pickle", "auto_examples/*.zip", "auto_examples/*.py"]
templates_path = ["_templates"]

# ---- API reference: one page per public name, from the numpydoc docstrings
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc "Parameters" sections say it better
numpydoc_show_class_members = False  # the class template lists the members itself
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# no network at build time: intersphinx only if explicitly asked for
intersphinx_mapping: dict[str, tuple[str, str | None]] = {}
if os.environ.get("DUALKIN_DOCS_INTERSPHINX"):
    intersphinx_mapping = {"python": ("https://docs.python.org/3", None),
                           "numpy": ("https://numpy.org/doc/stable", None)}

# ---- markdown guides (the same files read well on GitHub)
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "amsmath"]
myst_heading_anchors = 3

# ---- gallery: examples/plot_*.py run at build time
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "image_scrapers": ("matplotlib", "_gallery_scraper.scrape"),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "show_memory": False,
    "reset_modules": ("matplotlib",),
}

# ---- HTML
html_theme = "pydata_sphinx_theme"
html_title = f"dualkin {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    # the bar: Getting started, User guide, Gallery, API, CLI reference (the rest under them)
    "header_links_before_dropdown": 5,
    "navbar_align": "left",
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_context = {"default_mode": "light"}
# pages without sub-pages have no section navigation: no empty left sidebar there
html_sidebars = {"getting-started": [], "cli": []}
html_show_sourcelink = False
