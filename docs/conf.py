"""Sphinx configuration of velogym's documentation (``make docs``)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "velogym"
author = "velogym developers"
copyright = "2026, velogym developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "velogym_tables",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
html_theme = "furo"
html_title = "velogym"

# The API reference follows the package's grouping; type hints stay in the
# signatures' text (no cross-references into numpy or gymnasium, which are
# not documented here).
autodoc_typehints = "none"
# Each object once, where it is defined (not where a module re-exports it),
# with its own docstring (not one inherited from gymnasium's classes).
autodoc_inherit_docstrings = False
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
# -n checks every document, label, heading anchor and toctree reference. The
# docstrings' Python cross-references name objects by the paths users import
# them from (the old module paths, bare names, other libraries), which the
# reference, documenting each object once where it is defined, does not all
# hold: those are not checked.
nitpick_ignore_regex = [(r"py:.*", r".*")]


def _figures(app):
    """Figures drawn by the build, never pasted: the example ride of
    ``examples/hilly_ride.toml`` (``velogym simulate``) and the thesis's power
    curves (``velogym power-curve``), into docs/_generated/ (not committed)."""
    import matplotlib

    matplotlib.use("Agg")
    import velogym
    from velogym.sim.plots import power_curve_figure, save_figure, trace_figure

    out = Path(app.srcdir) / "_generated"
    out.mkdir(exist_ok=True)
    root = Path(app.srcdir).parent
    trace = velogym.simulate(str(root / "examples" / "hilly_ride.toml"))
    save_figure(trace_figure(trace, "examples/hilly_ride.toml"), out / "hilly_ride.png")
    save_figure(power_curve_figure(*velogym.power_curves()), out / "power_curves.png")


def setup(app):
    app.connect("builder-inited", _figures)
