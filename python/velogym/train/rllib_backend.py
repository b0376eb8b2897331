"""``velogym train --backend rllib``: RLlib PPO on the native vector env, with
the folder, the log, validation, checkpoints and resumption of ``velogym train``.

    velogym train --task ride --algo ppo --backend rllib --env-runners 2 --envs-per-runner 64 \\
        --steps 3000000 --out runs/ride-rllib

Needs the ``ray`` extra (``pip install 'velogym[ray]'``). Everything that
does not depend on the library is :mod:`velogym.train`'s (the same
``log.csv`` columns, validation split, learning curve, refusals and final
evaluation); what differs:

| part | how |
| --- | --- |
| Ray | ``--ray ADDRESS``: the env runners run on that cluster (``host:port`` of its head node, ``auto``; see README "Many machines"), the learner in this process; without it the cluster ``RAY_ADDRESS`` names, else a local runtime (no dashboard, at least 1 + ``--env-runners`` logical CPUs) started for the run and shut down at the end; a runtime the caller initialized (``ray.init``) is used as it is |
| the batch | ``--env-runners K`` remote env runners (default 1; 0 samples in this process) of ``--envs-per-runner M`` sub-envs each (default 16: one runner of 16 is SB3's default batch); the learner runs in this process with ``--torch-threads`` threads |
| the config | :func:`~velogym.train.rllib.ppo_config` with ``--env-kwargs`` over ``{"action_mode": ..., "normalize": true}`` and ``--set`` over :data:`~velogym.train.rllib.PPO_DEFAULTS` (RLlib's names: ``--set lr=1e-4``); sub-env ``i`` of runner ``w`` is seeded ``seed + w * M + i``, after a resume at step n ``seed + n + w * M + i`` |
| an iteration | ``Algorithm.train()``: ``train_batch_size_per_learner`` env-steps (default 256 per sub-env), then the update; validation and checkpoints happen between iterations, and Ctrl-C stops after the running one |
| checkpoints | ``checkpoints/step-<n>/``: ``rllib/`` (``Algorithm.save_to_path``: the module, the optimizer, the env runners' and connectors' states, the step count) and ``checkpoint.json`` (as SB3's, ``backend`` ``rllib``, ``env_runners`` and ``envs_per_runner``); ``--resume`` builds the algorithm anew and restores it, refusing a checkpoint whose step count disagrees with its ``checkpoint.json`` |
| the end | ``policy.npz`` (:func:`~velogym.train.rllib.export`), ``velogym.json`` and ``evaluate/`` (``velogym evaluate`` of ``policy.npz`` against the task's fuzzy baseline and ``constant``); no ``model.zip``: the last checkpoint's ``rllib/`` is the trained algorithm |
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from velogym.cluster import ClusterError
from velogym.train import rllib
from velogym.train.checkpoints import Checkpoint
from velogym.train.config import TrainConfig, TrainingError
from velogym.train.files import copy_atomic
from velogym.train.trainer import Stop, Trainer

__all__ = ["RLlibTrainer"]


class RLlibTrainer(Trainer):
    """RLlib PPO for :func:`~velogym.train.run.train` (see the module docs)."""

    backend = "rllib"

    @classmethod
    def default_env_kwargs(cls, cfg: TrainConfig) -> dict[str, Any]:
        return {**super().default_env_kwargs(cfg), "normalize": True}

    def configure(self, meta: Mapping[str, Any] | None) -> None:
        cfg = self.cfg
        if meta is None:
            self.env_runners = (rllib.DEFAULT_ENV_RUNNERS if cfg.env_runners is None
                                else cfg.env_runners)  # fmt: skip
            self.envs_per_runner = (rllib.DEFAULT_ENVS_PER_RUNNER if cfg.envs_per_runner is None
                                    else cfg.envs_per_runner)  # fmt: skip
            try:
                self.hp = rllib.ppo_hyperparameters(self.env_runners, self.envs_per_runner,
                                                    cfg.overrides or {})  # fmt: skip
            except rllib.RLlibError as err:
                raise TrainingError(f"--set: {err}") from None
        else:
            self.env_runners = int(meta["env_runners"])
            self.envs_per_runner = int(meta["envs_per_runner"])
            self.hp = dict(meta["hyperparameters"])
        self.envs = max(self.env_runners, 1) * self.envs_per_runner

    def build(self, ckpt: Checkpoint | None) -> None:
        import torch

        cfg = self.cfg
        torch.set_num_threads(int(cfg.torch_threads))
        self._steps = self.done
        self.algo: Any = None
        try:
            # Fresh episodes after a resume, not a replay of the first ones.
            config = rllib.ppo_config(cfg.task, version=self.task_version,
                                      env_runners=self.env_runners,
                                      envs_per_runner=self.envs_per_runner,
                                      env_kwargs=self.train_env_kwargs(),
                                      seed=self.seed + self.done, hyperparameters=self.hp)  # fmt: skip
        except rllib.RLlibError as err:
            given = "--env-kwargs / --reward" if self.train_reward else "--env-kwargs"
            raise TrainingError(f"{given}: {err}") from None
        try:
            self.started_ray = rllib.ensure_ray(1 + self.env_runners, address=cfg.ray_address)
        except ClusterError as err:
            raise TrainingError(str(err)) from None
        self.algo = config.build_algo()
        if ckpt is not None:
            self._restore(ckpt)

    def _restore(self, ckpt: Checkpoint) -> None:
        from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

        hint = "; remove that folder to resume from the previous checkpoint, or give another --out"
        try:
            # RLlib takes absolute paths only ("URI has empty scheme" for a relative one).
            self.algo.restore_from_path(str((ckpt.path / "rllib").resolve()))
        except Exception as err:
            raise TrainingError(f"checkpoint {ckpt.path} is corrupt: rllib/ does not restore "
                                f"({type(err).__name__}: {' '.join(str(err).split())[:300]})"
                                f"{hint}") from None  # fmt: skip
        key = (ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME)
        restored = int(self.algo.metrics.peek(key, default=0))
        if restored != self.done:
            raise TrainingError(f"checkpoint {ckpt.path} is corrupt: rllib/ has {restored} steps, "
                                f"checkpoint.json {self.done}{hint}")  # fmt: skip

    def steps(self) -> int:
        return self._steps

    def policy(self) -> Any:
        """The actor in numpy (:func:`~velogym.train.rllib.to_mlp_policy`): the env
        runners' module, which holds the learner's weights after each update."""
        return rllib.to_mlp_policy(self.algo, task=self.cfg.task, env_kwargs=self.env_kwargs,
                                   num_timesteps=self._steps,
                                   task_version=self.task_version)  # fmt: skip

    def save_into(self, folder: Path) -> None:
        self.algo.save_to_path(str((folder / "rllib").resolve()))

    def learn(self, stop: Stop) -> None:
        from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

        done_evals = self.done // self.eval_every
        while self._steps < self.cfg.steps and not stop():
            runners = self.algo.train()[ENV_RUNNER_RESULTS]
            self._steps = int(runners[NUM_ENV_STEPS_SAMPLED_LIFETIME])
            self.add_train_episodes(runners.get(rllib.EPISODE_RETURN_SUM, 0.0),
                                    runners.get(rllib.EPISODE_COUNT, 0))  # fmt: skip
            self.tick(self._steps)
            if self._steps // self.eval_every > done_evals:
                done_evals = self._steps // self.eval_every
                self.evaluate_and_checkpoint()

    def export_policy(self, path: Path) -> None:
        rllib.export(self.algo, path, task=self.cfg.task, env_kwargs=self.env_kwargs,
                     num_timesteps=self._steps, task_version=self.task_version)  # fmt: skip

    def final_files(self) -> str:
        path = self.out / "policy.npz"
        copy_atomic(self.latest / "policy.npz", path)
        return str(path)

    def run_info(self) -> dict[str, Any]:
        return {"envs": self.envs, "env_runners": self.env_runners,
                "envs_per_runner": self.envs_per_runner}  # fmt: skip

    def describe(self) -> str:
        k = self.env_runners
        runners = f"{k} env runner{'s' if k > 1 else ''}" if k else "a local env runner"
        return f"RLlib PPO, {runners} x {self.envs_per_runner} envs"

    def versions(self) -> dict[str, str]:
        import gymnasium
        import ray
        import torch

        import velogym

        return {"velogym": velogym.__version__, "ray": ray.__version__, "torch": torch.__version__,
                "gymnasium": gymnasium.__version__}  # fmt: skip

    def close(self) -> None:
        super().close()
        if getattr(self, "algo", None) is not None:
            self.algo.stop()
            self.algo = None
        if getattr(self, "started_ray", False):
            import ray

            ray.shutdown()
            self.started_ray = False
