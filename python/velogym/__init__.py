"""velogym: a bicycle-riding simulator (Parks 2010) with a Rust core.

The model, the fuzzy controllers and the environment logic live in the
compiled extension ``velogym._core``; this package adds the Python-facing
API, the Gymnasium environments, the command line (``velogym``) and the
plots. Importing it registers ``velogym/Cadence-v1``, ``velogym/Shift-v1``
and ``velogym/Ride-v1``, and their ``-v2`` and ``-v3`` versions (single envs and native
vector envs); the version history of the tasks is in :mod:`velogym.envs.tasks`.
"""

import gymnasium

from velogym import _core, suites
from velogym._core import (
    DEFAULT_MAX_EPISODE_STEPS,
    EPISODE_STAT_KEYS,
    PRESETS,
    TRACE_COLUMNS,
    EnvError,
    ScenarioError,
    StatsError,
    __version__,
)
from velogym.envs.tasks import CadenceEnv, RideEnv, ShiftEnv
from velogym.envs.vector import CadenceVectorEnv, RideVectorEnv, ShiftVectorEnv, VectorEnv
from velogym.evaluation import metrics
from velogym.sim.simulation import power_curves, simulate

#: Control steps before truncation in the registered tasks (600 s at 0.1 s),
#: the core's default horizon.
MAX_EPISODE_STEPS = DEFAULT_MAX_EPISODE_STEPS

#: The task versions registered (``velogym/<Task>-v<version>``).
TASK_VERSIONS = tuple(_core.TASK_VERSIONS)

for _name in ("Cadence", "Shift", "Ride"):
    for _version in TASK_VERSIONS:
        _id = f"velogym/{_name}-v{_version}"
        if _id not in gymnasium.registry:
            gymnasium.register(
                id=_id,
                entry_point=f"velogym.envs:{_name}Env",
                vector_entry_point=f"velogym.vector:{_name}VectorEnv",
                max_episode_steps=MAX_EPISODE_STEPS,
                kwargs={} if _version == 1 else {"version": _version},
            )

__all__ = [
    "EPISODE_STAT_KEYS",
    "MAX_EPISODE_STEPS",
    "PRESETS",
    "TASK_VERSIONS",
    "TRACE_COLUMNS",
    "CadenceEnv",
    "CadenceVectorEnv",
    "EnvError",
    "RideEnv",
    "RideVectorEnv",
    "ScenarioError",
    "ShiftEnv",
    "ShiftVectorEnv",
    "StatsError",
    "VectorEnv",
    "__version__",
    "metrics",
    "power_curves",
    "simulate",
    "suites",
]
