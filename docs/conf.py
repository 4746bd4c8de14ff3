"""Sphinx configuration of femfib's documentation (build: python -m sphinx -W -b html docs docs/_build/html)."""

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # gallery examples draw without a display
os.environ.setdefault("OMP_NUM_THREADS", "1")  # the examples' solves are small: one BLAS thread is fastest

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # autodoc and the gallery import the repository's femfib
sys.path.insert(0, str(DOCS / "_ext"))

import femfib  # noqa: E402

project = "femfib"
author = "the femfib authors"
copyright = "the femfib authors"
release = femfib.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the built site (_static/mathjax): math renders offline
    "sphinx.ext.viewcode",
    "scene_keys",
    "builtin_scenes",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = [
    "_build",
    "_generated",
    "Thumbs.db",
    ".DS_Store",
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "auto_examples/*.zip",
    "auto_examples/*.md5",
    "auto_examples/*.json",
    "examples/README.txt",
]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# autodoc: the public names of the top-level package, as they are documented in their docstrings
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
napoleon_google_docstring = True
napoleon_numpy_docstring = True

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",  # execute every example
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": False,
    "only_warn_on_example_error": False,
    "plot_gallery": "True",
    "show_memory": False,
}

html_theme = "pydata_sphinx_theme"
html_title = "femfib"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 8,
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False

suppress_warnings = []
