"""Sphinx configuration of the snakeik API reference (numpydoc docstrings).

Build with warnings as errors (what ``.ci/run`` does)::

    python -m sphinx -W --keep-going -b html docs/api docs/_build/html
"""

from __future__ import annotations

import sys
from pathlib import Path

# Document the checkout's sources, whether or not the package is installed.
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))

import snakeik

project = "snakeik"
author = "the snakeik developers"
copyright = "2026, the snakeik developers"
release = snakeik.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

root_doc = "index"
exclude_patterns = ["_build"]
nitpicky = False

# autodoc: members follow each module's __all__, in source order; type hints stay in signatures
autodoc_default_options = {"members": True, "member-order": "bysource", "show-inheritance": True}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autosummary_generate = False

# numpydoc: no auto-generated member tables (autodoc already lists members)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"snakeik {release} API reference"
