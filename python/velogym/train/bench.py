"""``velogym bench train``: the training throughput of each backend at its
default settings, side by side in one run: env-steps per second (whole
rollouts and their updates) and the share of the wall time spent stepping
the env (SB3; RLlib steps its envs in another process)."""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Sequence
from typing import Any

from velogym.train.config import (
    DEFAULT_ENVS,
    PPO_CLASSIC,
    default_action_mode,
    env_id,
    hyperparameters,
    model_kwargs,
    require_sb3,
)

__all__ = ["BENCH_CANDIDATES", "bench_sb3", "bench_training"]

#: What ``bench train`` measures: (name, backend, algorithm, envs, --set overrides).
BENCH_CANDIDATES: tuple[tuple[str, str, str, int, dict[str, Any]], ...] = (
    ("sb3 PPO (default)", "sb3", "ppo", DEFAULT_ENVS["ppo"], {}),
    (
        "sb3 PPO (classic: 16 x 256, 10 epochs)",
        "sb3",
        "ppo",
        16,
        {k: PPO_CLASSIC[k] for k in ("n_steps", "batch_size", "n_epochs")},
    ),
    ("sb3 SAC (default)", "sb3", "sac", DEFAULT_ENVS["sac"], {}),
    ("sbx PPO (default)", "sbx", "ppo", DEFAULT_ENVS["ppo"], {}),
    ("sbx SAC (default)", "sbx", "sac", DEFAULT_ENVS["sac"], {}),
    ("rllib PPO (default: 1 env runner x 16)", "rllib", "ppo", 16, {}),
)


def bench_sb3(task: str, algo: str, envs: int, overrides: dict[str, Any], seconds: float,
              seed: int, backend: str = "sb3") -> dict[str, Any]:  # fmt: skip
    """SB3's (or SBX's) training of ``algo`` for about ``seconds`` as ``velogym train`` builds it."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from velogym.train.sb3 import make_sb3_vec_env

    base = make_sb3_vec_env(
        env_id(task), num_envs=envs, action_mode=default_action_mode(task, algo)
    )
    spent = [0.0]
    inner = base.step_wait

    def timed() -> Any:
        t = time.perf_counter()
        try:
            return inner()
        finally:
            spent[0] += time.perf_counter() - t

    base.step_wait = timed  # type: ignore[method-assign]
    hp = hyperparameters(algo, envs, overrides)
    venv = VecNormalize(VecMonitor(base), norm_reward=algo == "ppo", gamma=hp["gamma"])
    if algo == "sac":
        hp = {**hp, "learning_starts": 0}  # the updates' cost from the first step
    if backend == "sbx":
        from sbx import PPO, SAC

        from velogym.train.sbx_backend import sbx_model_kwargs

        kwargs = sbx_model_kwargs(algo, hp)
    else:
        from stable_baselines3 import PPO, SAC

        kwargs = model_kwargs(algo, hp)
    cls = PPO if algo == "ppo" else SAC
    model = cls("MlpPolicy", venv, device="cpu", seed=seed, verbose=0, **kwargs)
    clock: dict[str, float] = {}

    class Budget(BaseCallback):
        """Times from after the first update (PyTorch's first calls, JAX's compilation)
        for about ``seconds``; PPO stops at a rollout's start, so that every counted
        rollout had its update, SAC (an update per vector step) at any step."""

        def start(self) -> None:
            clock["t0"], clock["start"] = time.perf_counter(), self.model.num_timesteps
            spent[0] = 0.0

        def over(self) -> bool:
            if time.perf_counter() - clock["t0"] < seconds:
                return False
            clock["steps"], clock["t1"] = self.model.num_timesteps, time.perf_counter()
            return True

        def _on_rollout_start(self) -> None:
            if algo != "ppo" or self.model.num_timesteps == 0:
                return
            if "t0" not in clock:
                self.start()
            else:
                self.over()

        def _on_step(self) -> bool:
            if algo == "sac" and self.n_calls == 3:  # two updates done
                self.start()
            elif algo == "sac" and "t0" in clock:
                self.over()
            return "t1" not in clock

    model.learn(10**12, callback=Budget())
    wall = clock["t1"] - clock["t0"]
    steps = clock["steps"] - clock["start"]
    return {"steps": int(steps), "seconds": wall, "steps_per_s": steps / wall,
            "env_share": spent[0] / wall}  # fmt: skip


def _bench_rllib(task: str, envs: int, seconds: float, seed: int) -> dict[str, Any]:
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    from velogym.train import rllib

    rllib.require_rllib()
    started = rllib.ensure_ray(2)
    algo = rllib.ppo_config(task, env_runners=1, envs_per_runner=envs, seed=seed).build_algo()
    try:
        key = (ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME)
        algo.train()  # warm-up: the runner's first sample, the learner's first update
        start, t0 = int(algo.metrics.peek(key)), time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            algo.train()
        wall, steps = time.perf_counter() - t0, int(algo.metrics.peek(key)) - start
    finally:
        algo.stop()
        if started:
            import ray

            ray.shutdown()
    return {"steps": steps, "seconds": wall, "steps_per_s": steps / wall, "env_share": None}


def bench_training(seconds: float = 20.0, task: str = "ride", seed: int = 0,
                   torch_threads: int = 1,
                   candidates: Sequence[tuple[str, str, str, int, dict[str, Any]]] = BENCH_CANDIDATES,
                   ) -> list[dict[str, Any]]:  # fmt: skip
    """Each candidate (:data:`BENCH_CANDIDATES`; RLlib's only with the ``ray``
    extra) trained for about ``seconds`` on ``task``: env-steps per second and
    the env's share of the time."""
    require_sb3()
    import torch

    torch.set_num_threads(int(torch_threads))
    results = []
    for name, backend, algo, envs, overrides in candidates:
        library = {"rllib": "ray.rllib", "sbx": "sbx", "sb3": "stable_baselines3"}[backend]
        if importlib.util.find_spec(library.partition(".")[0]) is None:
            continue  # an optional extra that is not installed
        if backend == "rllib":
            row = _bench_rllib(task, envs, seconds, seed)
        else:
            row = bench_sb3(task, algo, envs, overrides, seconds, seed, backend)
        results.append({"name": name, "backend": backend, "algo": algo, "envs": envs, **row})
    return results
