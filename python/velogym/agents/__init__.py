"""Trained agents shipped with the package, run in numpy (no PyTorch).

| name | task | file | trained |
| --- | --- | --- | --- |
| ``agent-shift`` | Shift-v1 | ``shift-ppo.npz`` | SB3 PPO, 16 envs, seed 0: the checkpoint at 2 252 800 env-steps (about 6 minutes on the 2-core machine) of a 3 M-step run, chosen by its score on the validation seeds |
| ``agent-ride-v3`` | Ride-v3 | ``ride-v3-ppo.npz`` | ``velogym train --recipe agent-ride-v3`` (:mod:`velogym.train.recipes`): SB3 PPO warm-started from ``pid-both-v3``, a 128-128 network, GAE lambda 0.99, a learning rate decaying from 1e-3, 16 M env-steps (about 6 minutes a seed on the 2-core machine), pid-both's 1.1 s dwell, the fine cadence error, the power error and the error integral observed, and in training a cost of three steps' reward for each step at full force and half the task's cost of a shift, on a curriculum from the stress tests' target cadences (the ``wide_cadence`` profile) to their whole distribution (``harsh``, from 10 M env-steps): seed 1 of a 3-seed sweep, its checkpoint at 11 501 568 env-steps the only one of the sweep the stress-aware rule (the stress goal's paired test) admits |
| ``agent-shift-v3`` | Shift-v3 | ``shift-v3-ppo.npz`` | ``velogym train --recipe agent-shift-v3``: SB3 PPO at ``velogym train``'s defaults, trained with shifts at almost no cost for 8 M env-steps, then on the task's own reward (``--reward-until``), holding threshold-shift's 1.1 s dwell: seed 1 of a 3-seed sweep (the best validation score), its checkpoint at 19 513 344 env-steps chosen by the sweep's rule |
| ``agent-ride`` | Ride-v1 | ``ride-ppo.npz`` | SB3 PPO, 16 envs, seed 0, grade look-ahead at 50-400 m, force changes of up to 0.3 a step in 31 levels, a training reward with costlier shifts and less weight on power, a linearly decaying learning rate: the checkpoint at 9 502 720 env-steps (19 minutes) of a 10 M-step run, the lowest validation cadence error among those shifting at most 70 % as often as fuzzy-both |

Use them by name anywhere a policy is taken::

    velogym evaluate --task shift --policy agent-shift --compare fuzzy-shift
    velogym evaluate --task ride --policy agent-ride --compare fuzzy-both
    velogym evaluate --task ride --policy agent-ride-v3 --compare pid-both fuzzy-both
    velogym evaluate --task shift --policy agent-shift-v3 --compare threshold-shift fuzzy-shift

``<name>-recorded.npz`` holds observations and the actions the trained SB3
model took on them (the shipped policy must act identically;
``tests/test_agents.py``), and ``<name>-log.csv`` the run's validation log;
``tools/ship_agent.py`` writes the three files from a run's checkpoint.
``AGENTS.md`` beside this file says how each agent was trained.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: Shipped agents by name: (task, file in this folder).
AGENTS: dict[str, tuple[str, str]] = {
    "agent-shift": ("shift", "shift-ppo.npz"),
    "agent-ride": ("ride", "ride-ppo.npz"),
    "agent-ride-v3": ("ride", "ride-v3-ppo.npz"),
    "agent-shift-v3": ("shift", "shift-v3-ppo.npz"),
}

#: The env-step of the training run's checkpoint each agent is (a row of its log).
SELECTED_AT: dict[str, int] = {
    "agent-shift": 2_252_800,
    "agent-ride": 9_502_720,
    "agent-ride-v3": 11_501_568,
    "agent-shift-v3": 19_513_344,
}


def log_path(name: str) -> Path:
    """The validation log of the training run of agent ``name``."""
    return path(name).with_name(path(name).stem + "-log.csv")


def path(name: str) -> Path:
    """The ``.npz`` file of the shipped agent ``name``."""
    _, file = AGENTS[name]
    return Path(str(resources.files(__name__).joinpath(file)))
