"""Sphinx configuration: API reference from the docstrings, README design notes, example gallery."""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Document the checked-out source, whatever the environment has installed.
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import inspect  # noqa: E402
import re  # noqa: E402

import edmps_drake  # noqa: E402

project = "edmps-drake"
author = "edmps-drake developers"
copyright = "2026, edmps-drake developers"  # noqa: A001 (the name Sphinx reads)
release = edmps_drake.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "examples/README.rst"]

# --- API reference: one page per public name, generated from the modules' __all__ (or public names).
autosummary_generate = True
autosummary_ignore_module_all = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
autoclass_content = "both"
napoleon_google_docstring = True
napoleon_numpy_docstring = True  # learning/gmr.py is written numpy style
napoleon_use_rtype = False

# --- README sections as pages: docs/*.md include the README between two of its headings, so a renamed
# heading stops the build ("text not found") instead of leaving a page empty or stale.
myst_heading_anchors = 3
# The README's sections keep their own heading levels (### under a page's #); the README is not edited here.
suppress_warnings = ["myst.header"]

# --- Example gallery, executed at build time.
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "show_memory": False,
    "abort_on_example_error": True,
    # Every build runs every example, so that a change of the library that breaks one fails the build.
    "run_stale_examples": True,
}

html_theme = "furo"
html_title = f"edmps-drake {release}"
html_static_path: list[str] = []


# --- Docstring conventions of the code that reStructuredText reads otherwise.
# |x| is a norm or an absolute value in the docstrings (|g - y0|, |Δθ|), never an rST substitution: escape the
# bars outside inline literals, roles, literal blocks and math blocks (where they are meant as written).
_INLINE = re.compile(r"(``.*?``|:[\w:]+:`[^`]*`|`[^`]*`_?)")


def _escape_bars(line: str) -> str:
    parts = _INLINE.split(line)
    return "".join(part if i % 2 else part.replace("|", r"\|") for i, part in enumerate(parts))


def escape_norm_bars(app, what, name, obj, options, lines: list[str]) -> None:
    block_indent = None  # indentation of the line that opened a literal or directive block
    for k, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                continue
            block_indent = None
        if stripped == "|" or stripped.startswith(("| ", "+-", "+=", ">>>")):
            continue  # line blocks, grid tables, doctests
        lines[k] = _escape_bars(line)
        if stripped.endswith("::"):
            block_indent = indent


def drop_builtin_type_docs(app, what, name, obj, options, lines: list[str]) -> None:
    """A constant without a doc comment shows its value only, not the docstring of tuple or dict."""
    kind = type(obj)
    if what == "data" and kind.__module__ == "builtins" and kind.__doc__ is not None:
        if "\n".join(lines).strip() == inspect.cleandoc(kind.__doc__):
            lines[:] = []


def skip_third_party_members(app, what, name, obj, skip, options):
    """Leave out methods a base class from another library adds (scikit-learn's set_*_request)."""
    module = getattr(obj, "__module__", None) or ""
    if callable(obj) and module and not module.startswith("edmps_drake"):
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", drop_builtin_type_docs)
    app.connect("autodoc-process-docstring", escape_norm_bars)
    app.connect("autodoc-skip-member", skip_third_party_members)
