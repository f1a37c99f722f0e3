"""Sphinx configuration: the docs/ pages (Markdown, MyST) and the API
reference from the docstrings (autodoc + napoleon, numpydoc style).

Build: ``sphinx-build -W -b html docs docs/_build/html`` (tests/test_docs.py
does this with warnings as errors)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

project = "mgtool"
author = "mgtool developers"
copyright = "mgtool developers, MIT license"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "tutorial/*.py"]
myst_heading_anchors = 3

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}

html_theme = "alabaster"
html_title = "mgtool"
