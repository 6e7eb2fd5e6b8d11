"""Sphinx configuration of the orthorobots documentation.

Build (CI does it with warnings as errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The numbers the pages quote are in ``docs/_generated/`` (written by ``python scripts/doc_numbers.py``, checked by
its ``--check`` mode); the CLI reference is generated from the real parser, the API reference by autodoc.
"""

import orthorobots

project = "orthorobots"
author = "orthorobots developers"
copyright = "orthorobots developers"
release = orthorobots.__version__
version = release

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
]

# The CLI's help texts write options as --name: keep them, not en dashes.
smartquotes = False
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# _generated/ holds includes, not pages; the notes of the first releases are folded into the pages.
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# The API reference: one page per public module of the public subpackages (api.rst), generated at build time.
autosummary_generate = True
autosummary_ignore_module_all = True
# Which members: docs/_templates/autosummary/module.rst (a module page shows its public members).
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "pydata_sphinx_theme"
html_title = f"orthorobots {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "header_links_before_dropdown": 6,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
# The narrative pages have no sub-pages: no section navigation beside them (the API pages keep theirs).
html_sidebars = {page: [] for page in ("index", "getting-started", "studio", "cli", "design-guide", "method",
                                       "verification", "performance", "architecture")}
html_static_path = []
