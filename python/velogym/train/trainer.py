"""What a training run does whatever the library: :class:`Trainer` (settings,
log, progress bar, validation, checkpoints, learning curve), which each
backend subclasses, and the Ctrl-C / SIGTERM handling (:class:`Stop`)."""

from __future__ import annotations

import abc
import contextlib
import csv
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from velogym import _core
from velogym.train.checkpoints import Checkpoint, checkpoint_name
from velogym.train.config import (
    CHECKPOINT_FORMAT,
    DEFAULT_EVAL_EVERY,
    DEFAULT_PROFILE,
    DEFAULT_SEED,
    DEFAULT_TASK_VERSION,
    LOG_COLUMNS,
    PLOT_EVERY_S,
    SUITE,
    VALIDATION_SEEDS,
    TrainConfig,
    TrainingError,
    check_task_version,
    default_action_mode,
    env_id,
    randomization,
)
from velogym.train.curves import learning_curve
from velogym.train.files import atomic_file, csv_line, readable, umask
from velogym.train.validation import Validation


def warm_start_settings(cfg: TrainConfig) -> dict[str, Any] | None:
    """``--warm-start`` / ``--warm-start-steps`` checked, as recorded in the metadata."""
    from velogym.policies.loading import BASELINES
    from velogym.train import warm_start

    if cfg.warm_start is None:
        if cfg.warm_start_steps is not None:
            raise TrainingError(f"--warm-start-steps {cfg.warm_start_steps}: give the teacher "
                                "too, --warm-start pid-both (or another baseline)")  # fmt: skip
        return None
    if cfg.backend != "sb3" or cfg.algo != "ppo":
        raise TrainingError(f"--warm-start {cfg.warm_start}: fits SB3 PPO's categorical or "
                            f"Gaussian head; give --algo ppo --backend sb3, not --algo "
                            f"{cfg.algo} --backend {cfg.backend}")  # fmt: skip
    teachers = [b for b in BASELINES if b != "constant"]
    if cfg.warm_start not in teachers:
        raise TrainingError(f"--warm-start {cfg.warm_start!r} is not one of "
                            f"{', '.join(teachers)}")  # fmt: skip
    steps = warm_start.DEFAULT_STEPS if cfg.warm_start_steps is None else cfg.warm_start_steps
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 10**8:
        raise TrainingError(f"--warm-start-steps {steps}: expected an integer in [1, 1e8]")
    return {"teacher": cfg.warm_start, "steps": steps, "epochs": warm_start.DEFAULT_EPOCHS}


class Stop:
    """SIGINT / SIGTERM: the first asks training to stop at the next step
    (a checkpoint is written); a second one interrupts at once."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None

    def handler(self, signum: int, _frame: Any) -> None:
        from velogym import output

        if self.signum is None:
            self.signum = signum
            return
        raise output.Interrupted(signum)


def route_signals(stop: Stop) -> contextlib.AbstractContextManager[None]:
    """SIGINT / SIGTERM inside the block go to ``stop``."""
    from velogym import output

    return output.handle_signals(handler=stop.handler)


class Trainer(abc.ABC):
    """What a training run does whatever the library: the settings (new or a
    checkpoint's), the log, the progress bar, validation, checkpoint folders
    and the learning curve. A backend fills in :meth:`configure` (the batch
    size and the hyperparameters), :meth:`build` (the env and the model, new
    or loaded), :meth:`steps`, :meth:`policy` (the deterministic actor as a
    numpy :class:`~velogym.policies.mlp.MlpPolicy`), :meth:`save_into` (a
    checkpoint's files), :meth:`learn` and :meth:`final_files`."""

    #: ``--backend`` (recorded in the checkpoints and ``velogym.json``).
    backend = ""
    #: Whether the backend can switch its training envs' reward and randomization
    #: (:meth:`switch_reward`, :meth:`switch_profile`).
    switches_training_envs = False

    def __init__(self, cfg: TrainConfig, say: Callable[[str], None]) -> None:
        self.cfg = cfg
        self.say = say
        self.out = cfg.out
        self.rows: list[dict[str, float]] = []
        self.bar: Any = None
        self.train_return_sum = 0.0
        self.train_episodes = 0
        self.last_checkpoint_steps: int | None = None
        self.last_eval_steps: int | None = None
        self.last_plot = -math.inf
        self.plotted_rows = -1
        self.envs = 0
        self.reward_switched = False
        #: Ctrl-C / SIGTERM asked for a stop (:func:`velogym.train.run.train` sets its :class:`Stop`).
        self.stop: Callable[[], bool] = lambda: False

    # -- what a backend provides -----------------------------------------------

    @classmethod
    def default_env_kwargs(cls, cfg: TrainConfig) -> dict[str, Any]:
        """The env kwargs a new run trains with before ``--env-kwargs``."""
        return {"action_mode": default_action_mode(cfg.task, cfg.algo)}

    @abc.abstractmethod
    def configure(self, meta: Mapping[str, Any] | None) -> None:
        """Set ``envs``, ``hp`` (and what else the backend records) from the
        options (``meta`` None) or from a checkpoint's metadata."""

    @abc.abstractmethod
    def build(self, ckpt: Checkpoint | None) -> None:
        """The training env and the model: new, or loaded from ``ckpt``."""

    @abc.abstractmethod
    def steps(self) -> int:
        """Env-steps trained so far (counting those before a resume)."""

    @abc.abstractmethod
    def policy(self) -> Any:
        """The deterministic policy as it is shipped: a numpy ``MlpPolicy``."""

    @abc.abstractmethod
    def save_into(self, folder: Path) -> None:
        """Write the backend's checkpoint files into ``folder``."""

    @abc.abstractmethod
    def export_policy(self, path: Path) -> None:
        """Write the deterministic policy as shipped (a :mod:`~velogym.policies.mlp`
        file: numpy only) to ``path``; every checkpoint holds one, so that any
        checkpoint can be selected and evaluated without the training library."""

    @abc.abstractmethod
    def learn(self, stop: Stop) -> None:
        """Train up to ``cfg.steps``, calling :meth:`evaluate_and_checkpoint`
        every ``eval_every`` steps; return early once ``stop()``."""

    @abc.abstractmethod
    def final_files(self) -> str:
        """Write the final model files (``policy.npz`` included) into ``out``;
        the policy spec that the final evaluation runs."""

    def run_info(self) -> dict[str, Any]:
        """The batch's size, as recorded in the metadata (beside ``envs``)."""
        return {"envs": self.envs}

    def describe(self) -> str:
        """The algorithm and the batch for the learning curve's title."""
        return f"{self.cfg.algo.upper()}, {self.envs} envs"

    @abc.abstractmethod
    def versions(self) -> dict[str, str]:
        """The versions of velogym and of the libraries that trained."""

    def close(self) -> None:
        """Release what the run built (here the validation env; a backend adds its own)."""
        validation = getattr(self, "validation", None)
        if validation is not None and validation.vec is not None:
            validation.vec.close()
            validation.vec = None

    # -- setup ---------------------------------------------------------------

    def setup(self, ckpt: Checkpoint | None) -> None:
        cfg = self.cfg
        if ckpt is None:
            self.seed = DEFAULT_SEED if cfg.seed is None else cfg.seed
            self.task_version = check_task_version(
                DEFAULT_TASK_VERSION if cfg.task_version is None else cfg.task_version
            )
            self.env_kwargs = {**self.default_env_kwargs(cfg), **(cfg.env_kwargs or {})}
            self.train_reward = dict(cfg.reward or {})
            self.train_reward_until = cfg.reward_until
            self.train_profile = cfg.profile or DEFAULT_PROFILE
            self.train_profile_from = tuple(cfg.profile_from or ())
            self.warm_start = warm_start_settings(cfg)
            self.done = 0
            self.wall_base = 0.0
            self.log_rows = 0
            self.resumes = 0
        else:
            m = ckpt.meta
            self.seed = int(m["seed"])
            self.task_version = int(m.get("task_version", 1))
            self.env_kwargs = dict(m["env_kwargs"])
            self.train_reward = dict(m.get("train_reward", {}))
            self.train_reward_until = m.get("train_reward_until")
            self.train_profile = str(m.get("train_profile", DEFAULT_PROFILE))
            self.train_profile_from = tuple((int(step), str(name))
                                            for step, name in m.get("train_profile_from", []))  # fmt: skip
            self.warm_start = m.get("warm_start")
            self.done, self.wall_base = int(m["steps"]), float(m["wall_s"])
            self.log_rows = int(m["log_rows"])
            self.resumes = int(m.get("resumes", 0)) + 1
        self.configure(None if ckpt is None else ckpt.meta)
        if cfg.eval_every is not None:
            self.eval_every = cfg.eval_every
        elif ckpt is not None and "eval_every" in ckpt.meta:
            self.eval_every = int(ckpt.meta["eval_every"])
        else:
            self.eval_every = DEFAULT_EVAL_EVERY[cfg.algo]
        if "reward" in self.env_kwargs:
            raise TrainingError("--env-kwargs: give the reward to train with as --reward "
                                f"{json.dumps(self.env_kwargs['reward'])}, so the validation and "
                                "the final evaluation keep the task's own reward")  # fmt: skip
        if "randomization" in self.env_kwargs:
            raise TrainingError("--env-kwargs: give the randomization to train with as --profile "
                                f"({', '.join(_core.RANDOMIZATION_PROFILES)}), so that it stays out "
                                "of the exported policy's env kwargs")  # fmt: skip
        self.check_reward_until()
        self.train_randomization = randomization(self.train_profile)
        self.check_profile_from()
        #: The profile the training envs draw their episodes from now.
        self.profile_in_use = self.train_profile
        self.build(ckpt)
        self.validation = Validation.build(cfg.task, self.env_kwargs, self.task_version)

    def check_reward_until(self) -> None:
        """``--reward-until``: with ``--reward``, within ``--steps``, and a backend that can
        switch the reward of its training envs (:meth:`switch_reward`)."""
        until = self.train_reward_until
        if until is None:
            return
        if not self.train_reward:
            raise TrainingError(f"--reward-until {until}: give the reward to train with until "
                                "then as --reward")  # fmt: skip
        if (
            isinstance(until, bool)
            or not isinstance(until, int)
            or not 1 <= until <= self.cfg.steps
        ):
            raise TrainingError(f"--reward-until = {until!r} must be an env-step in "
                                f"[1, --steps = {self.cfg.steps}]")  # fmt: skip
        if not self.switches_training_envs:
            raise TrainingError(f"--reward-until with --backend {self.backend}: only the sb3 "
                                "and sbx backends switch the training reward; leave it out")  # fmt: skip

    def check_profile_from(self) -> None:
        """``--profile-from``: known profiles at increasing env-steps within ``--steps``, and
        a backend that can switch the randomization of its training envs."""
        steps = [step for step, _ in self.train_profile_from]
        for step, name in self.train_profile_from:
            if name not in _core.RANDOMIZATION_PROFILES:
                raise TrainingError(f"--profile-from {step}={name}: unknown profile {name!r}; "
                                    f"expected one of {', '.join(_core.RANDOMIZATION_PROFILES)}")  # fmt: skip
            if (
                isinstance(step, bool)
                or not isinstance(step, int)
                or not 1 <= step <= self.cfg.steps
            ):
                raise TrainingError(f"--profile-from {step}={name}: the step must be an env-step "
                                    f"in [1, --steps = {self.cfg.steps}]")  # fmt: skip
        if steps != sorted(set(steps)):
            raise TrainingError(f"--profile-from at env-steps {steps}: expected increasing steps, "
                                "each once")  # fmt: skip
        if steps and not self.switches_training_envs:
            raise TrainingError(f"--profile-from with --backend {self.backend}: only the sb3 "
                                "and sbx backends switch the training profile; leave it out")  # fmt: skip

    def switch_reward(self) -> None:
        """Train on the task's own reward from the next step on (``--reward-until``)."""
        raise NotImplementedError

    def switch_profile(self, profile: str) -> None:
        """Draw the training envs' episodes from ``profile`` from the next reset on
        (``--profile-from``)."""
        raise NotImplementedError

    def switch_profile_when_due(self, steps: int) -> None:
        """At a rollout's start, ``steps`` trained: :meth:`switch_profile` to the profile of
        the last ``--profile-from`` stage begun by then (at once on a resume past it)."""
        due = self.train_profile
        for step, name in self.train_profile_from:
            if steps >= step:
                due = name
        if due != self.profile_in_use:
            self.profile_in_use = due
            self.switch_profile(due)

    def switch_reward_when_due(self, steps: int) -> None:
        """At a rollout's start, ``steps`` trained: :meth:`switch_reward` once, at the first
        rollout from ``--reward-until`` on (at once on a resume past it)."""
        until = self.train_reward_until
        if until is None or self.reward_switched or steps < until:
            return
        self.reward_switched = True
        self.switch_reward()

    def env_id(self) -> str:
        """The Gymnasium id trained on: ``velogym/<Task>-v<task version>``."""
        return env_id(self.cfg.task, self.task_version)

    def train_env_kwargs(self) -> dict[str, Any]:
        """The env kwargs of the training env: ``env_kwargs`` with ``--reward``
        and ``--profile``."""
        kwargs = dict(self.env_kwargs)
        if self.train_reward:
            kwargs["reward"] = self.train_reward
        if self.train_randomization is not None:
            kwargs["randomization"] = self.train_randomization
        return kwargs

    def prepare_log(self) -> None:
        """Create ``log.csv``, or keep the rows of the checkpoint on resume (byte for byte)."""
        path = self.out / "log.csv"
        header = csv_line(LOG_COLUMNS)
        if self.done == 0 and self.log_rows == 0:
            with atomic_file(path) as tmp:
                tmp.write_text(header, encoding="utf-8")
            return
        if not path.is_file():
            with atomic_file(path) as tmp:
                tmp.write_text(header, encoding="utf-8")
            self.log_rows = 0
            return
        data = path.read_bytes()
        lines = data.splitlines(keepends=True)
        if not lines or lines[0].decode("utf-8", "replace") != header:
            raise TrainingError(f"--resume: {path} does not start with the log's header "
                                f"({header.strip()}); move it away to start a new log")  # fmt: skip
        keep = lines[: 1 + self.log_rows]
        for line in keep[1:]:
            values = next(csv.reader([line.decode("utf-8")]))
            self.rows.append({k: float(v) for k, v in zip(LOG_COLUMNS, values, strict=False)})
        if not keep[-1].endswith(b"\n") or len(keep) < len(lines):
            # Rows written after the checkpoint (a crash between the two): dropped.
            fixed = b"".join(keep)
            if not fixed.endswith(b"\n"):
                fixed += b"\n"
            with atomic_file(path) as tmp:
                tmp.write_bytes(fixed)
        self.log_rows = len(keep) - 1

    # -- progress --------------------------------------------------------------

    def open_bar(self) -> None:
        from velogym.evaluation.runner import progress_enabled

        if not progress_enabled(self.cfg.quiet):
            return
        from tqdm import tqdm

        self.bar = tqdm(total=self.cfg.steps, initial=min(self.done, self.cfg.steps),
                        unit="step", unit_scale=True, file=sys.stderr, dynamic_ncols=True,
                        desc=f"{self.cfg.task} {self.cfg.algo.upper()}")  # fmt: skip
        self.bar_at = self.done

    def tick(self, steps: int) -> None:
        if self.bar is not None and steps > self.bar_at:
            self.bar.update(min(steps, self.cfg.steps) - min(self.bar_at, self.cfg.steps))
            self.bar_at = steps

    def note(self, text: str) -> None:
        if self.cfg.quiet:
            return
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            self.say(text)

    def close_bar(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    # -- evaluation and checkpoints --------------------------------------------

    def wall(self) -> float:
        return self.wall_base + (time.perf_counter() - self.t0)

    def add_train_episodes(self, total_return: float, count: int) -> None:
        """Training episodes that ended: ``count`` of them with returns summing to
        ``total_return``. A library that reports no ended episode as NaN (RLlib's
        metrics in an iteration where none ended) adds nothing."""
        count, total_return = float(count), float(total_return)
        if not (math.isfinite(count) and count > 0 and math.isfinite(total_return)):
            return
        self.train_return_sum += total_return
        self.train_episodes += int(count)

    def evaluate_and_checkpoint(self) -> None:
        """Validate the policy of now, append its row to ``log.csv``, write a checkpoint
        and, at most every ``PLOT_EVERY_S``, redraw the learning curve."""
        steps = self.steps()
        if self.last_eval_steps == steps:
            return
        row: dict[str, float] = {"steps": float(steps)}
        policy = self.policy()
        validated = self.validation.evaluate(lambda obs: policy.predict(obs)[0], self.stop)
        if validated is None:  # Ctrl-C during the validation: no row, a checkpoint at once
            self.checkpoint()
            return
        row.update(validated)
        n = self.train_episodes
        row["train_episode_return"] = self.train_return_sum / n if n else math.nan
        row["train_episodes"] = float(n)
        self.train_return_sum, self.train_episodes = 0.0, 0
        row["wall_s"] = round(self.wall(), 3)
        self.rows.append(row)
        self.last_eval_steps = steps
        with (self.out / "log.csv").open("a", encoding="utf-8", newline="") as f:
            f.write(csv_line([int(row[k]) if k in ("steps", "train_episodes") else row[k]
                               for k in LOG_COLUMNS]))  # fmt: skip
        self.log_rows += 1
        self.checkpoint()
        if time.perf_counter() - self.last_plot >= PLOT_EVERY_S:
            self.plot()
        if self.bar is not None:
            self.bar.set_postfix(score=f"{row['val_score']:.1f}",
                                 err=f"{row['val_mean_abs_cadence_error_rpm']:.1f}rpm",
                                 refresh=False)  # fmt: skip
        self.note(f"step {steps:>10,}  validation: score {row['val_score']:7.1f}  return "
                  f"{row['val_mean_return']:8.1f}  |error| {row['val_mean_abs_cadence_error_rpm']:5.1f} rpm  "
                  f"shifts/min {row['val_shifts_per_min']:5.1f}  stalls "
                  f"{100 * row['val_stall_rate']:3.0f} %  ({row['wall_s']:.0f} s)")  # fmt: skip

    def plot(self) -> None:
        from velogym.policies.loading import reference

        self.last_plot = time.perf_counter()
        self.plotted_rows = len(self.rows)

        ref = self.validation.reference
        name = reference(self.cfg.task, self.task_version)
        shown = {f"{name} (validation)": ref[name]} if name in ref else {}
        learning_curve(self.rows, self.out / "learning_curve.png", reference=shown,
                       title=f"{self.env_id()}, {self.describe()}, seed {self.seed}: "
                             f"validation split of {SUITE}")  # fmt: skip

    def metadata(self, steps: int) -> dict[str, Any]:
        return {
            "format": CHECKPOINT_FORMAT,
            "version": 1,
            "task": self.cfg.task,
            "task_version": self.task_version,
            "algorithm": self.cfg.algo.upper(),
            "backend": self.backend,
            "env_kwargs": self.env_kwargs,
            "train_reward": self.train_reward,
            "train_reward_until": self.train_reward_until,
            "train_profile": self.train_profile,
            "train_profile_from": [list(stage) for stage in self.train_profile_from],
            "warm_start": self.warm_start,
            "hyperparameters": self.hp,
            **self.run_info(),
            "seed": self.seed,
            "steps": steps,
            "target_steps": self.cfg.steps,
            "wall_s": round(self.wall(), 3),
            "log_rows": self.log_rows,
            "eval_every": self.eval_every,
            "resumes": self.resumes,
            "validation": {"suite": SUITE, "seeds": [str(s) for s in VALIDATION_SEEDS]},
            "versions": self.versions(),
        }

    def checkpoint(self) -> None:
        steps = self.steps()
        if self.last_checkpoint_steps == steps:
            return
        folder = self.out / "checkpoints"
        folder.mkdir(parents=True, exist_ok=True)
        final = folder / checkpoint_name(steps)
        tmp = Path(tempfile.mkdtemp(dir=folder, prefix=f".{final.name}.tmp-"))
        from velogym import output

        try:
            os.chmod(tmp, 0o777 & ~umask())
            self.save_into(tmp)
            self.export_policy(tmp / "policy.npz")
            (tmp / "checkpoint.json").write_text(json.dumps(self.metadata(steps), indent=2) + "\n",
                                                 encoding="utf-8")  # fmt: skip
            for p in tmp.iterdir():
                if p.is_file():
                    readable(p)
            with output.critical():
                if final.exists():
                    old = Path(tempfile.mkdtemp(dir=folder, prefix=f".{final.name}.old-"))
                    os.rmdir(old)
                    os.rename(final, old)
                    shutil.rmtree(old, ignore_errors=True)
                os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        self.last_checkpoint_steps = steps
        self.latest = final
