"""Trained agents shipped with the package, run in numpy (no PyTorch).

| name | task | file | trained |
| --- | --- | --- | --- |
| ``agent-shift`` | Shift-v1 | ``shift-ppo.npz`` | SB3 PPO, 16 envs, seed 0: the checkpoint at 2 252 800 env-steps (about 6 minutes on the 2-core machine) of a 3 M-step run, chosen by its score on the validation seeds |

Use them by name anywhere a policy is taken::

    velogym evaluate --task shift --policy agent-shift --compare fuzzy-shift

``<name>-recorded.npz`` holds observations and the actions the trained SB3
model took on them (the shipped policy must act identically;
``tests/test_agents.py``), and ``<name>-log.csv`` the run's validation log.
``AGENTS.md`` beside this file says how each agent was trained.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: Shipped agents by name: (task, file in this folder).
AGENTS: dict[str, tuple[str, str]] = {
    "agent-shift": ("shift", "shift-ppo.npz"),
}


def path(name: str) -> Path:
    """The ``.npz`` file of the shipped agent ``name``."""
    _, file = AGENTS[name]
    return Path(str(resources.files(__name__).joinpath(file)))
