"""Sphinx configuration: MyST Markdown sources, the Read the Docs theme, API reference from docstrings."""

import sb3_hopper

project = "sb3-hopper"
author = "sb3-hopper developers"
release = version = sb3_hopper.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown"}
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
# The results folders and generated tables are included into pages, not pages of their own
exclude_patterns = ["_build", "results/*/**", "results/public_comparison.md", "results/report_table.md"]
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
html_theme = "sphinx_rtd_theme"
html_title = f"sb3-hopper {version}"
