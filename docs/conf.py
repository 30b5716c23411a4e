"""Sphinx configuration of the wmrdyn site: the guides, the tutorial, the gallery and the API reference.

Build it with ``python -m sphinx -W -b html docs docs/_build/html`` (``tests/test_docs.py`` builds a copy,
warnings as errors). What it is made of:

- the guides, Markdown files read by ``myst-parser`` (``getting-started.md``, ``batch.md``, ...), and
  ``index.md``, which lists them;
- the gallery, made by ``sphinx-gallery`` from ``examples/plot_*.py`` at the top of the repository: each
  example is run and its figures are kept, into ``auto_examples/`` (generated, not in the repository);
- the API reference under ``api/``: a page per top-level name, generated into ``api/generated/`` at build
  time (autosummary) from the lists in ``api/wmrdyn.rst``, and a page per public module in
  ``api/modules/`` (``engine.protocol.rst`` documents ``wmrdyn.engine.protocol``), which take their
  members from each module's ``__all__``. The docstrings are numpydoc's; ``_ext/wmrdyn_docstrings.py``
  renders their plain-text formulas.
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
# Document the checkout this file belongs to, not whatever wmrdyn happens to be installed.
_SRC = HERE.parent / "src"
if (_SRC / "wmrdyn" / "__init__.py").is_file():
    sys.path.insert(0, str(_SRC))

import wmrdyn  # noqa: E402

project = "wmrdyn"
author = "the wmrdyn authors"
copyright = "the wmrdyn authors"
release = version = wmrdyn.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "wmrdyn_docstrings",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["api/_templates"]
exclude_patterns = ["_build", "_ext", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip"]
html_theme = "alabaster"
html_title = f"wmrdyn {version}"
html_static_path = []
html_theme_options = {"description": "Dynamics of wheeled mobile robots", "fixed_sidebar": True}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}

# -- the guides (Markdown) ----------------------------------------------------------------------------
# GitHub's anchors for the headings, so that the guides' links (file.md#a-heading) work on the site too
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
myst_fence_as_directive = ["math"]  # GitHub's ```math blocks (equations.md)

# -- the gallery ----------------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples"),
    "gallery_dirs": str(HERE / "auto_examples"),
    "filename_pattern": r"/plot_",  # run every example (each is a plot_*.py)
    "within_subsection_order": "gallery_order.ExampleOrder",  # _ext/gallery_order.py
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,  # an example that fails fails the build
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "show_signature": False,
    "min_reported_time": 1,
}

# -- the API reference ------------------------------------------------------------------------------------
# autodoc: members in source order, no import mocking
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections give the types (and a builtin like ``type`` in an
# annotation would be cross-referenced to every ``.type`` property)
autodoc_mock_imports = []
autodoc_default_options = {"members": True}

# autosummary: one page per public top-level name, written at build time into api/generated/ from the
# lists of api/wmrdyn.rst, the one file with autosummary tables that make pages (naming it spares
# autosummary a scan of every page and of every documented object's docstring for more)
autosummary_generate = ["api/wmrdyn.rst"]
autosummary_imported_members = False

# numpydoc: render the sections; members are listed by autodoc (no extra member tables, no
# per-docstring validation)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True
