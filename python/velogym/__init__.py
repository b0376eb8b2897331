"""velogym: a bicycle-riding simulator (Parks 2010) with a Rust core.

The model, the fuzzy controllers and the environment logic live in the
compiled extension ``velogym._core``; this package adds the Python-facing
API, the command line (``velogym``) and the plots.
"""

from velogym._core import PRESETS, TRACE_COLUMNS, ScenarioError, __version__
from velogym.simulation import power_curves, simulate

__all__ = [
    "PRESETS",
    "TRACE_COLUMNS",
    "ScenarioError",
    "__version__",
    "power_curves",
    "simulate",
]
