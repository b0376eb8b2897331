"""RL Zoo (``rl_zoo3``) hyperparameter files for velogym's tasks, shipped in the package.

One file per algorithm, with an entry per task (``velogym/Cadence-v1``,
``velogym/Shift-v1``, ``velogym/Ride-v1``) holding ``velogym train``'s
defaults: the hyperparameters, the envs, the steps, the env kwargs (the
action mode, e.g. Ride's ``multi_discrete`` for PPO) and the observation
normalization. ``tools/zoo_hyperparams.py`` generates them from
:mod:`velogym.train`::

    python -m rl_zoo3.train --algo ppo --env velogym/Ride-v1 --gym-packages velogym \\
        --conf-file "$(python -c 'import velogym.zoo as z; print(z.path("ppo"))')"

``velogym evaluate --task ride --policy logs/ppo/velogym-Ride-v1_1/velogym-Ride-v1.zip``
then finds RL Zoo's ``velogym-Ride-v1/vecnormalize.pkl`` and ``args.yml``
(:mod:`~velogym.policies.model_files`).

MaskablePPO (sb3-contrib) has no file: velogym's tasks have no action
masks yet, so it would train as PPO does (and RL Zoo has no MaskablePPO).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["ALGORITHMS", "path"]

#: The algorithms with a file (``velogym train``'s).
ALGORITHMS = ("ppo", "sac")


def path(algo: str) -> Path:
    """The hyperparameter file of ``algo`` (``"ppo"`` or ``"sac"``)."""
    if algo not in ALGORITHMS:
        raise ValueError(
            f"no RL Zoo file for algorithm {algo!r}: there are {', '.join(ALGORITHMS)}"
        )
    return Path(str(resources.files(__name__).joinpath(f"{algo}.yml")))
