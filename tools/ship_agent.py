"""Ship a checkpoint of a ``velogym train`` run (SB3) as a package agent.

    python tools/ship_agent.py RUN_DIR STEP STEM      e.g. out/train/ride-ppo 9502720 ride-ppo

writes into ``python/velogym/agents/``:

| file | holds |
| --- | --- |
| ``STEM.npz`` | the checkpoint's actor and observation statistics, run in numpy (``velogym.mlp_policy.export``) with the run's env kwargs |
| ``STEM-recorded.npz`` | :data:`RECORDED` raw observations of the validation episodes, ridden by the SB3 checkpoint itself (every :data:`STRIDE`-th step of each), and the SB3 model's deterministic actions on them |
| ``STEM-log.csv`` | the run's validation log |

``tests/test_agents.py`` then checks that the numpy actor takes the recorded
actions and gives the log row at ``STEP``. Set ``SELECTED_AT`` in
``velogym/agents/__init__.py`` to ``STEP`` and say in ``AGENTS.md`` how the run
was trained and the checkpoint chosen. Needs the ``train`` extra.
"""

from __future__ import annotations

import json
import pickle
import shutil
import sys
from pathlib import Path

import numpy as np
from velogym import mlp_policy, training
from velogym.evaluation import make_vec_env, run_first_episodes

AGENTS = Path(__file__).resolve().parents[1] / "python" / "velogym" / "agents"
#: Observations kept in ``STEM-recorded.npz``.
RECORDED = 800
#: Control steps between two recorded observations of an episode.
STRIDE = 250


def record(task: str, env_kwargs: dict, version: int, model,
           vecnormalize) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Raw observations of the validation episodes of ``velogym/<Task>-v<version>``
    under the SB3 model's deterministic policy, and its actions on them."""
    validation = training.Validation.build(task, env_kwargs, version)
    vec = make_vec_env(task, len(validation.seeds), env_kwargs, version=version)
    kept: list[np.ndarray] = []
    step = 0

    def actor(obs: np.ndarray, _starts: np.ndarray) -> np.ndarray:
        nonlocal step
        if step % STRIDE == 0:
            kept.append(np.array(obs, dtype=np.float32))
        step += 1
        actions, _ = model.predict(vecnormalize.normalize_obs(obs), deterministic=True)
        return actions

    run_first_episodes(vec, actor, validation.seeds, validation.options)
    vec.close()
    observations = np.concatenate(kept)[:RECORDED]
    if len(observations) < RECORDED:
        raise SystemExit(f"only {len(observations)} observations; lower STRIDE")
    actions, _ = model.predict(vecnormalize.normalize_obs(observations), deterministic=True)
    return observations, np.asarray(actions)


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    run, step, stem = Path(argv[0]), int(argv[1]), argv[2]
    meta = json.loads((run / "velogym.json").read_text())
    ckpt = run / "checkpoints" / f"step-{step:012d}"
    model = mlp_policy._load_model(ckpt / "model.zip", meta["algorithm"])
    with (ckpt / "vecnormalize.pkl").open("rb") as f:
        vecnormalize = pickle.load(f)
    out = AGENTS / f"{stem}.npz"
    version = int(meta.get("task_version", 1))
    mlp_policy.export(model, vecnormalize, out, task=meta["task"], env_kwargs=meta["env_kwargs"],
                      task_version=version)  # fmt: skip
    observations, actions = record(meta["task"], meta["env_kwargs"], version, model, vecnormalize)
    np.savez_compressed(AGENTS / f"{stem}-recorded.npz", observations=observations,
                        sb3_actions=actions)  # fmt: skip
    shutil.copyfile(run / "log.csv", AGENTS / f"{stem}-log.csv")
    print(f"{out}, {stem}-recorded.npz ({len(observations)} observations) and {stem}-log.csv "
          f"in {AGENTS}; now set SELECTED_AT[...] = {step:_} in velogym/agents/__init__.py, "
          "then run tools/readme_figures.py, tools/learning_curves.py and tools/agent_figures.py")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
