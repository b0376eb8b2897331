"""One training run from start (or resume) to the final files:
:func:`train`, the entry point of ``velogym train`` for one seed."""

from __future__ import annotations

import time
from collections.abc import Callable

from velogym.train.checkpoints import check_dir
from velogym.train.config import (
    ALGORITHMS,
    BACKENDS,
    SUITE,
    TASKS,
    VALIDATION_SEEDS,
    TrainConfig,
    TrainingError,
    TrainResult,
    require_sb3,
)
from velogym.train.files import write_json
from velogym.train.trainer import Stop, Trainer, route_signals

__all__ = ["train", "trainer_class"]


def trainer_class(cfg: TrainConfig) -> type[Trainer]:
    """The trainer of ``cfg.backend`` after checking the options that pick it
    (:class:`~velogym.train.config.TrainingError` with the install hint when its library is missing)."""
    if cfg.task not in TASKS:
        raise TrainingError(f"--task {cfg.task!r} is not one of {', '.join(TASKS)}")
    if cfg.algo not in ALGORITHMS:
        raise TrainingError(f"--algo {cfg.algo!r} is not one of {', '.join(ALGORITHMS)}")
    if cfg.backend not in BACKENDS:
        raise TrainingError(f"--backend {cfg.backend!r} is not one of {', '.join(BACKENDS)}")
    if cfg.backend == "rllib":
        if cfg.algo != "ppo":
            raise TrainingError(f"--algo {cfg.algo} --backend rllib: the RLlib backend trains "
                                "PPO only; give --algo ppo, or --backend sb3 for "
                                f"{cfg.algo.upper()}")  # fmt: skip
        if cfg.envs is not None:
            raise TrainingError(f"--envs {cfg.envs} --backend rllib: give the batch as "
                                "--env-runners K --envs-per-runner M")  # fmt: skip
        from velogym.train import rllib

        rllib.require_rllib()
        from velogym.train.rllib_backend import RLlibTrainer

        return RLlibTrainer
    for option, value in (("--env-runners", cfg.env_runners),
                          ("--envs-per-runner", cfg.envs_per_runner)):  # fmt: skip
        if value is not None:
            raise TrainingError(f"{option} {value} is an option of --backend rllib; with "
                                f"--backend {cfg.backend} give the batch as --envs")  # fmt: skip
    if cfg.ray_address is not None:
        raise TrainingError(f"--ray {cfg.ray_address} is an option of --backend rllib: "
                            "{cfg.backend} trains in this process")  # fmt: skip
    require_sb3()
    if cfg.backend == "sbx":
        from velogym.train.sbx_backend import SBXTrainer, require_sbx

        require_sbx()
        return SBXTrainer
    from velogym.train.sb3_backend import SB3Trainer

    return SB3Trainer


def train(cfg: TrainConfig, *, say: Callable[[str], None] = print) -> TrainResult:
    """Train (or resume) as ``velogym train`` does; see the module docs.
    Bad input raises :class:`~velogym.train.config.TrainingError` before anything is written."""
    trainer_cls = trainer_class(cfg)
    ckpt = check_dir(cfg, trainer_cls.default_env_kwargs(cfg))
    trainer = trainer_cls(cfg, say)
    try:
        trainer.setup(ckpt)
        trainer.validation.run_references()
        cfg.out.mkdir(parents=True, exist_ok=True)
        trainer.prepare_log()
        trainer.t0 = time.perf_counter()
        if ckpt is not None:
            trainer.last_checkpoint_steps = trainer.done
            trainer.latest = ckpt.path
            trainer.last_eval_steps = int(trainer.rows[-1]["steps"]) if trainer.rows else None
            trainer.note(f"resuming {cfg.out} at step {trainer.done:,} (checkpoint "
                         f"{ckpt.path.name}; {trainer.log_rows} log rows kept)")  # fmt: skip
        stop = Stop()
        trainer.stop = stop
        trainer.open_bar()
        try:
            with route_signals(stop):
                if trainer.done == 0:
                    trainer.evaluate_and_checkpoint()  # the untrained policy: the first point
                if not stop():
                    trainer.learn(stop)
                steps = trainer.steps()
                if stop():
                    trainer.checkpoint()
                else:
                    trainer.evaluate_and_checkpoint()
                if trainer.rows and trainer.plotted_rows != len(trainer.rows):
                    trainer.plot()  # the curve is redrawn at most every PLOT_EVERY_S, and at the end
        finally:
            trainer.close_bar()
        result = TrainResult(cfg.out, steps, trainer.wall(), rows=trainer.rows)
        if stop():
            result.stopped_by = stop.signum
            return result
        finish(trainer, result, evaluate=cfg.final_evaluation)
        return result
    finally:
        trainer.close()


def finish(trainer: Trainer, result: TrainResult, *, evaluate: bool = True) -> None:
    """The final files (the model, ``policy.npz``, ``velogym.json``) and, with
    ``evaluate``, the evaluation on the suite's test seeds (``evaluate/``)."""
    from velogym import evaluation
    from velogym.policies.loading import reference

    out, cfg = trainer.out, trainer.cfg
    evaluated = trainer.final_files()
    meta = {"task": cfg.task, "task_version": trainer.task_version, "algorithm": cfg.algo.upper(), "backend": trainer.backend,
            "env_kwargs": trainer.env_kwargs, "train_reward": trainer.train_reward,
            "train_reward_until": trainer.train_reward_until,
            "train_profile": trainer.train_profile,
            "train_profile_from": [list(stage) for stage in trainer.train_profile_from],
            "warm_start": trainer.warm_start, "steps": result.steps, "seed": trainer.seed, **trainer.run_info(),
            "hyperparameters": trainer.hp, "wall_s": round(result.wall_s, 3),
            "validation": {"suite": SUITE, "seeds": [str(s) for s in VALIDATION_SEEDS]},
            "versions": trainer.versions()}  # fmt: skip
    write_json(out / "velogym.json", meta)
    if not evaluate:
        return
    ev = evaluation.evaluate(cfg.task, [evaluated, reference(cfg.task, trainer.task_version)],
                             quiet=cfg.quiet,
                             version=trainer.task_version)  # fmt: skip
    evaluation.write_outputs(ev, out / "evaluate")
    result.table = evaluation.summary_table(ev)
