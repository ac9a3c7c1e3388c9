"""Sphinx configuration of the catenary_pin documentation site.

Build it with ``python scripts/build_docs.py [--out DIR]``: the script stages this folder and the
notebooks (``notebooks/*.ipynb``, copied into ``gallery/``) into a temporary source folder, runs
Sphinx with warnings as errors and checks the internal links of the result. The notebooks are
executed by myst-nb through jupyter-cache; the script points ``CATENARY_DOCS_CACHE`` at a cache
folder keyed by the package's sources, so a change of the library executes them again.
"""

from __future__ import annotations

import importlib.util
import os

import catenary_pin

project = "catenary_pin"
author = "the catenary_pin authors"
copyright = "the catenary_pin authors"  # noqa: A001 - Sphinx's name
release = version = catenary_pin.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_autodoc_typehints",
]
# MathJax from the site itself when the package that bundles it is installed (the page then shows
# its math offline); otherwise Sphinx's default, MathJax from its CDN.
if importlib.util.find_spec("sphinx-mathjax-offline") is not None:
    extensions.append("sphinx-mathjax-offline")

root_doc = "index"
exclude_patterns = ["_build", "**.ipynb_checkpoints", "jupyter_execute"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}

# --- MyST ----------------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# --- the notebooks of the gallery -----------------------------------------------------------------
nb_execution_mode = os.environ.get("CATENARY_DOCS_EXECUTION", "cache")
nb_execution_cache_path = os.environ.get("CATENARY_DOCS_CACHE", "_build/.jupyter_cache")
nb_execution_timeout = int(os.environ.get("CATENARY_DOCS_CELL_TIMEOUT", "300"))  # s per cell
nb_execution_raise_on_error = True  # a failing notebook fails the build
nb_execution_show_tb = True
nb_merge_streams = True
nb_render_markdown_format = "myst"  # Markdown outputs (the notebooks' tables) with MyST's tables
nb_output_stderr = "remove"  # numba / dask chatter; errors still fail the build

# --- autodoc -------------------------------------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autoclass_content = "class"
typehints_fully_qualified = False


def typehints_formatter(annotation, config=None):
    """NumPy's types in a word: ``ndarray`` for any parametrised array, ``array-like`` for
    ``numpy.typing.ArrayLike`` (whose expansion is a union of private protocols)."""
    import numpy as np
    import numpy.typing as npt

    if annotation is npt.ArrayLike:
        return "array-like"
    if annotation is np.ndarray or getattr(annotation, "__origin__", None) is np.ndarray:
        return ":py:class:`~numpy.ndarray`"
    return None


# A function in the configuration cannot be pickled into the environment cache (the build always
# starts from a fresh one anyway): Sphinx says so once, which is not a warning about the site.
suppress_warnings = ["config.cache"]
always_document_param_types = False
# The return type in the signature: inserted as an :rtype: field it can land inside a NumPy-style
# Notes section and drop a line of the docstring (sphinx-autodoc-typehints 3.6).
typehints_document_rtype = False
typehints_use_signature_return = True
napoleon_google_docstring = True
napoleon_numpy_docstring = True
napoleon_use_ivar = True
napoleon_use_keyword = False  # "beta_step, beta_max: ..." (two names, one entry) kept whole
napoleon_attr_annotations = True

# Nitpicky: every cross-reference inside the project must resolve. Nothing is downloaded at build
# time, so the types of other libraries (numpy, Pinocchio, coal, Dask, matplotlib) and of the
# standard library have no inventory to resolve against: those are the only ones ignored.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(np|numpy|npt|pin|pinocchio|coal|hppfcl|dask|distributed|zarr|matplotlib|"
               r"mpl|meshcat|cvxpy|cp|clarabel|proxsuite|scipy|numba|pathlib|os|typing|"
               r"collections|concurrent|threading|argparse|dataclasses|enum|io|json)(\..*)?"),
    (r"py:data", r"Ellipsis"),
    (r"py:class", r"(Path|Any|Callable|Iterable|Iterator|Sequence|Mapping|ndarray|ArrayLike|"
                  r"NDArray|Figure|Axes|Client|Future|SE3|Model|Data|GeometryModel|"
                  r"optional|array-like|array_like|callable|sequence|iterable|"
                  r"default|shape|float64|int64|bool_)"),
]

# --- HTML ----------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"catenary_pin {release}"
html_static_path = ["_static"]
html_show_sourcelink = False
html_copy_source = False
# The self-contained scenario pages that scripts/build_docs.py writes (copied to the site's root)
html_extra_path = ["_extra"] if os.path.isdir(os.path.join(os.path.dirname(__file__), "_extra")) \
    else []


def setup(app):
    """The API pages and cross-reference rules of ``_api.py`` (next to this file)."""
    import sys

    sys.path.insert(0, os.path.dirname(__file__))
    import _api

    _api.setup(app)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
