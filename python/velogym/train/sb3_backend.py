"""The Stable-Baselines3 backend of ``velogym train``: PPO or SAC on the
native batch (:func:`~velogym.train.sb3.make_sb3_vec_env`) in ``VecMonitor`` and
``VecNormalize``, in this process."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from velogym.train.checkpoints import Checkpoint, checkpoint_dirs
from velogym.train.config import (
    DEFAULT_ENVS,
    TrainingError,
    env_seed,
    hyperparameters,
    model_kwargs,
    randomization,
)
from velogym.train.files import copy_atomic
from velogym.train.trainer import Stop, Trainer

__all__ = ["SB3Trainer"]


class SB3Trainer(Trainer):
    """Stable-Baselines3 PPO / SAC on the native batch (see the module docs)."""

    backend = "sb3"
    switches_training_envs = True

    def configure(self, meta: Mapping[str, Any] | None) -> None:
        cfg = self.cfg
        if meta is None:
            self.envs = DEFAULT_ENVS[cfg.algo] if cfg.envs is None else cfg.envs
            self.hp = hyperparameters(cfg.algo, self.envs, cfg.overrides or {})
        else:
            self.envs, self.hp = int(meta["envs"]), dict(meta["hyperparameters"])

    def build(self, ckpt: Checkpoint | None) -> None:
        import torch
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

        from velogym.train.sb3 import make_sb3_vec_env

        cfg = self.cfg
        torch.set_num_threads(int(cfg.torch_threads))
        self.algo_cls = self.algorithm_class()
        try:
            base = make_sb3_vec_env(self.env_id(), num_envs=self.envs, threads=cfg.threads,
                                    **self.train_env_kwargs())  # fmt: skip
        except TypeError as err:
            raise TrainingError(f"--env-kwargs {json.dumps(cfg.env_kwargs)}: {err}") from None
        except ValueError as err:
            if not self.train_reward:
                raise
            raise TrainingError(f"--reward {json.dumps(self.train_reward)}: {err}") from None
        self.base = base
        monitored = VecMonitor(base)
        norm_reward = cfg.algo == "ppo"
        if ckpt is None:
            self.venv = VecNormalize(monitored, norm_obs=True, norm_reward=norm_reward,
                                     gamma=float(self.hp["gamma"]))  # fmt: skip
            try:
                self.model = self.algo_cls("MlpPolicy", self.venv, device="cpu", seed=self.seed,
                                           verbose=0, **self.model_kwargs())  # fmt: skip
            except (ValueError, AssertionError, TypeError) as err:
                raise TrainingError(f"{cfg.algo.upper()} refused the hyperparameters "
                                    f"{self.hp}: {err}") from None  # fmt: skip
        else:
            self.venv, self.model = self._load(ckpt, monitored, norm_reward)
            # Fresh episodes, not a replay of the first ones.
            self.model.set_random_seed(self.seed + self.done)
        # After SB3's own seeding (which seeds sub-env i with seed + i): streams that no
        # other seed's run and no resume of this one can overlap (config.env_seed).
        self.venv.seed(env_seed(self.seed, self.done))
        if ckpt is None and self.warm_start is not None:
            self.fit_teacher()

    def fit_teacher(self) -> None:
        """``--warm-start``: the new model fitted to the teacher's rides
        (:mod:`velogym.train.warm_start`) before PPO's first update."""
        from velogym.policies.baselines import PolicyError
        from velogym.train import warm_start

        settings = self.warm_start
        try:
            data = warm_start.collect(self.venv, self.base, settings["teacher"],
                                      int(settings["steps"]))  # fmt: skip
        except PolicyError as err:
            raise TrainingError(f"--warm-start {settings['teacher']}: {err}") from None
        losses = warm_start.fit(self.model, self.venv, data, epochs=int(settings["epochs"]),
                                seed=self.seed, task_shifts=self.cfg.task != "cadence")  # fmt: skip
        self.note(f"warm start: {settings['teacher']} rode {data.rewards.size:,} env-steps; "
                  f"fitted (actor loss {losses['actor']:.3f}, critic {losses['critic']:.3f})")  # fmt: skip

    def algorithm_class(self) -> Any:
        """The library's class of ``--algo``."""
        from stable_baselines3 import PPO, SAC

        return PPO if self.cfg.algo == "ppo" else SAC

    def model_kwargs(self) -> dict[str, Any]:
        """The constructor's arguments for the hyperparameters."""
        return model_kwargs(self.cfg.algo, self.hp)

    def _load(self, ckpt: Checkpoint, monitored: Any, norm_reward: bool) -> tuple[Any, Any]:
        from stable_baselines3.common.vec_env import VecNormalize

        hint = "; remove that folder to resume from the previous checkpoint, or give another --out"
        try:
            venv = VecNormalize.load(str(ckpt.path / "vecnormalize.pkl"), monitored)
        except Exception as err:
            raise TrainingError(f"checkpoint {ckpt.path} is corrupt: vecnormalize.pkl does not "
                                f"load ({type(err).__name__}: {err}){hint}") from None  # fmt: skip
        venv.training = True
        venv.norm_reward = norm_reward
        try:
            model = self.algo_cls.load(ckpt.path / "model.zip", env=venv, device="cpu")
        except Exception as err:
            raise TrainingError(f"checkpoint {ckpt.path} is corrupt: model.zip does not load as "
                                f"{self.cfg.algo.upper()} ({type(err).__name__}: "
                                f"{' '.join(str(err).split())[:300]}){hint}") from None  # fmt: skip
        if int(model.num_timesteps) != self.done:
            raise TrainingError(f"checkpoint {ckpt.path} is corrupt: model.zip has "
                                f"{model.num_timesteps} steps, checkpoint.json "
                                f"{self.done}{hint}")  # fmt: skip
        buffer = ckpt.path / "replay_buffer.pkl"
        if self.cfg.algo == "sac" and buffer.is_file():
            try:
                model.load_replay_buffer(buffer)
            except Exception as err:
                raise TrainingError(f"checkpoint {ckpt.path} is corrupt: replay_buffer.pkl does "
                                    f"not load ({type(err).__name__}: {err}){hint}") from None  # fmt: skip
        return venv, model

    def steps(self) -> int:
        return int(self.model.num_timesteps)

    def versions(self) -> dict[str, str]:
        import stable_baselines3
        import torch

        import velogym

        return {"velogym": velogym.__version__, "stable_baselines3": stable_baselines3.__version__,
                "torch": torch.__version__}  # fmt: skip

    def policy(self) -> Any:
        """The actor in numpy (``velogym.mlp_policy``, equal to SB3's
        ``predict`` to ~1e-7) with the VecNormalize statistics of now, frozen."""
        from velogym import mlp_policy

        return mlp_policy.from_model(self.model, self.venv, task=self.cfg.task,
                                     env_kwargs=self.env_kwargs,
                                     task_version=self.task_version)  # fmt: skip

    def save_into(self, folder: Path) -> None:
        self.model.save(folder / "model.zip")
        self.venv.save(folder / "vecnormalize.pkl")
        if self.cfg.algo == "sac":
            self.model.save_replay_buffer(folder / "replay_buffer.pkl")

    def checkpoint(self) -> None:
        super().checkpoint()
        # The replay buffer (megabytes) is kept in the latest checkpoint only.
        for s, p in checkpoint_dirs(self.out):
            if s != self.last_checkpoint_steps and (p / "replay_buffer.pkl").exists():
                (p / "replay_buffer.pkl").unlink()

    def learn(self, stop: Stop) -> None:
        from stable_baselines3.common.callbacks import BaseCallback

        trainer = self

        class Callback(BaseCallback):
            def _on_step(self) -> bool:
                infos = self.locals.get("infos") or ()
                for info in infos:
                    episode = info.get("episode")
                    if episode is not None:
                        trainer.add_train_episodes(float(episode["r"]), 1)
                trainer.tick(int(self.model.num_timesteps))
                return not stop()

            def _on_rollout_start(self) -> None:
                # After the previous update: the checkpoint has trained on every step it counts.
                steps = int(self.model.num_timesteps)
                trainer.switch_reward_when_due(steps)
                trainer.switch_profile_when_due(steps)
                if steps // trainer.eval_every > trainer.done_evals:
                    trainer.done_evals = steps // trainer.eval_every
                    trainer.evaluate_and_checkpoint()

        self.done_evals = self.done // self.eval_every
        remaining = self.cfg.steps - self.done
        if remaining > 0:
            self.model.learn(remaining, callback=Callback(), reset_num_timesteps=(self.done == 0),
                             progress_bar=False)  # fmt: skip

    def switch_reward(self) -> None:
        self.base.set_reward(None)
        self.note(f"step {self.steps():,}: training on the task's own reward from here on "
                  f"(--reward-until {self.train_reward_until})")  # fmt: skip

    def switch_profile(self, profile: str) -> None:
        self.base.set_randomization(randomization(profile))
        self.note(f"step {self.steps():,}: episodes drawn from the {profile} profile from here "
                  "on (--profile-from)")  # fmt: skip

    def export_policy(self, path: Path) -> None:
        from velogym import mlp_policy

        mlp_policy.export(self.model, self.venv, path, task=self.cfg.task,
                          env_kwargs=self.env_kwargs, task_version=self.task_version)  # fmt: skip

    def final_files(self) -> str:
        copy_atomic(self.latest / "model.zip", self.out / "model.zip")
        copy_atomic(self.latest / "vecnormalize.pkl", self.out / "vecnormalize.pkl")
        copy_atomic(self.latest / "policy.npz", self.out / "policy.npz")
        return str(self.out / "model.zip")
