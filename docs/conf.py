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
# -n checks every document, label, heading anchor and toctree reference, and
# every Python cross-reference of the docstrings: each names the path where
# the reference documents its object (``~velogym.policies.mlp.MlpPolicy``),
# and names from other libraries are ``literal`` text (there is no network
# for intersphinx). What cannot resolve is listed here, each with its reason.
nitpick_ignore = [
    # Base classes from other libraries, shown by autodoc ("Bases: ..."):
    # not documented here, and no intersphinx inventory offline.
    ("py:class", "abc.ABC"),
    ("py:class", "gymnasium.core.Env"),
    ("py:class", "gymnasium.vector.vector_env.VectorEnv"),
    ("py:class", "stable_baselines3.common.vec_env.base_vec_env.VecEnv"),
]


def _keep_prose_before_a_colon(app, what, name, obj, options, lines):
    """Napoleon reads the first line of an attribute's docstring, ``X: text``,
    as the attribute's type ``X`` (Google style), and a dataclass field's
    docstring goes through it twice. velogym's ``#:`` comments are prose
    ("RLlib only: remote env runners (0: sampling in this process) ..."; the
    types are the annotations'), so each split is undone, the last first: the
    line reads as written, and no prose is rendered, or cross-referenced, as
    a type. Runs after napoleon (priority 600, napoleon's is 500)."""
    if what not in ("attribute", "data", "property"):
        return
    while True:
        types = [i for i, line in enumerate(lines) if line.startswith(":type: ")]
        if not types or not any(line.strip() for line in lines[: types[0]]):
            return
        prefix = lines[types[-1]][len(":type: ") :]
        del lines[types[-1]]
        while lines and not lines[-1].strip():
            lines.pop()
        first = next(i for i, line in enumerate(lines) if line.strip())
        lines[first] = f"{prefix}: {lines[first]}"


def _figures(app):
    """Figures drawn by the build, never pasted: the example ride of
    ``examples/hilly_ride.toml`` (``velogym simulate``) and the thesis's power
    curves (``velogym power-curve``), into docs/_generated/ (not committed). The
    agents' figures, which the README shows too, are committed under
    docs/figures/ by ``tools/agent_figures.py``."""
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
    app.connect("autodoc-process-docstring", _keep_prose_before_a_colon, priority=600)
