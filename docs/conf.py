"""Sphinx configuration of the fishocp documentation.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (warnings are errors).
Nothing is downloaded: no intersphinx, furo's bundled assets only.

The gallery (sphinx-gallery, from ``examples/``) executes only the fast examples listed in
``GALLERY_RUN`` below (each a few seconds); the slow ones (minimum-time OCPs, NMPC tracking,
Monte Carlo heading control, tomography campaigns) are rendered as code without running them.
``FISHOCP_DOCS_GALLERY=0`` runs none of them.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import fishocp  # noqa: E402

project = "fishocp"
author = "the fishocp authors"
copyright = "the fishocp authors"  # noqa: A001 - Sphinx's name
version = release = fishocp.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "fishocp_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store", "**/GALLERY_HEADER.rst", "sg_execution_times.rst"]
templates_path = ["_templates"]
nitpicky = False

# --- HTML ------------------------------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"fishocp {release}"
html_static_path: list[str] = []
html_last_updated_fmt = None  # no build date: the same sources give the same pages
html_show_sourcelink = False
# A few docstrings use :math:; MathJax (sphinx.ext.mathjax's default) is loaded by the reader's browser, never
# fetched by the build.

# --- API reference ---------------------------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": False, "inherited-members": False}
autodoc_typehints = "none"
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False

# --- Markdown --------------------------------------------------------------------------------------------------------
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

# --- gallery ---------------------------------------------------------------------------------------------------------
# Executed during the build: only these fast examples (seconds each).  Every other example is shown, not run.
GALLERY_RUN = ("02_gain_synthesis", "04_fish2d")
_run = os.environ.get("FISHOCP_DOCS_GALLERY", "1") != "0"
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": "/(" + "|".join(GALLERY_RUN) + r")\.py$" if _run else r"^$",
    "ignore_pattern": r"(/own_vehicle/|__init__|/out/)",
    "image_scrapers": ("fishocp_docs.png_scraper",),
    "plot_gallery": True,
    "download_all_examples": False,
    "write_computation_times": False,
    "min_reported_time": 10**9,
    "show_memory": False,
    "show_signature": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "capture_repr": (),
}
