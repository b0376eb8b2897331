"""Checkpoint folders of a training run (``checkpoints/step-<n>/``) and the
checks of ``--out`` and ``--resume`` made before anything is written."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from velogym.train.config import (
    BACKENDS,
    CHECKPOINT_FILES,
    CHECKPOINT_FORMAT,
    DEFAULT_PROFILE,
    TrainConfig,
    TrainingError,
)


def checkpoint_name(steps: int) -> str:
    return f"step-{steps:012d}"


def checkpoint_dirs(out: Path) -> list[tuple[int, Path]]:
    folder = out / "checkpoints"
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        name = p.name
        if p.is_dir() and name.startswith("step-") and name[5:].isdigit() and len(name) == 17:
            found.append((int(name[5:]), p))
    return sorted(found)


@dataclass
class Checkpoint:
    path: Path
    meta: dict[str, Any]


_META_KEYS = ("task", "algorithm", "env_kwargs", "hyperparameters", "envs", "seed", "steps",
              "wall_s", "log_rows")  # fmt: skip


def read_checkpoint(path: Path) -> Checkpoint:
    """The metadata of a checkpoint folder, or :class:`~velogym.train.config.TrainingError` saying what is wrong."""
    hint = "; remove that folder to resume from the previous checkpoint, or give another --out"
    meta_path = path / "checkpoint.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TrainingError(
            f"checkpoint {path} is corrupt: checkpoint.json is missing{hint}"
        ) from None
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise TrainingError(f"checkpoint {path} is corrupt: checkpoint.json is not valid JSON "
                            f"({err}){hint}") from None  # fmt: skip
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise TrainingError(f"checkpoint {path} is corrupt: checkpoint.json is not a velogym "
                            f"training checkpoint{hint}")  # fmt: skip
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise TrainingError(f"checkpoint {path} is corrupt: checkpoint.json lacks "
                            f"{', '.join(missing)}{hint}")  # fmt: skip
    backend = backend_of(meta)
    if backend not in CHECKPOINT_FILES:
        raise TrainingError(f"checkpoint {path} is corrupt: checkpoint.json names the backend "
                            f"{backend!r}, not one of {', '.join(BACKENDS)}{hint}")  # fmt: skip
    for name in CHECKPOINT_FILES[backend]:
        if not (path / name).exists():
            raise TrainingError(f"checkpoint {path} is corrupt: {name} is missing{hint}")
    return Checkpoint(path, meta)


def backend_of(meta: Mapping[str, Any]) -> str:
    """The backend of a checkpoint (those written before backends existed are SB3's)."""
    return str(meta.get("backend", "sb3"))


def latest_checkpoint(out: Path) -> Checkpoint | None:
    """The checkpoint with the most steps in ``out`` (its metadata checked)."""
    dirs = checkpoint_dirs(out)
    if not dirs:
        return None
    return read_checkpoint(dirs[-1][1])


def check_dir(cfg: TrainConfig, default_env_kwargs: dict[str, Any]) -> Checkpoint | None:
    """Check ``--out`` and ``--resume`` (nothing is written); the checkpoint to resume from."""
    out = cfg.out
    text = os.fspath(out)
    if not text or out.name in ("", ".", "..") or os.path.realpath(out) == os.sep:
        raise TrainingError(f"--out {text!s}: give a folder name for the training run")
    if out.exists() and not out.is_dir():
        raise TrainingError(f"--out {out} exists and is not a folder")
    if not cfg.resume:
        if out.is_dir():
            entries = sorted(e.name for e in out.iterdir())
            if entries:
                shown = ", ".join(entries[:4]) + (", ..." if len(entries) > 4 else "")
                raise TrainingError(f"--out {out} already holds files ({shown}): pass --resume to "
                                    "continue the training in it, or give another --out")  # fmt: skip
        return None
    if not out.is_dir():
        raise TrainingError(f"--resume: {out} does not exist; run without --resume to start a "
                            "new training there")  # fmt: skip
    ckpt = latest_checkpoint(out)
    if ckpt is None:
        raise TrainingError(f"--resume: {out} holds no checkpoint (checkpoints/step-*/) to resume "
                            "from; run without --resume and another --out to start anew")  # fmt: skip
    meta = ckpt.meta
    if meta["task"] != cfg.task or meta["algorithm"] != cfg.algo.upper():
        raise TrainingError(f"--resume: {out} holds a training of task {meta['task']!r} with "
                            f"{meta['algorithm']}, not of task {cfg.task!r} with "
                            f"{cfg.algo.upper()}; give --task {meta['task']} --algo "
                            f"{str(meta['algorithm']).lower()}, or another --out")  # fmt: skip
    backend = backend_of(meta)
    if backend != cfg.backend:
        raise TrainingError(f"--resume: {out} holds a training with --backend {backend}, not "
                            f"{cfg.backend}; give --backend {backend}, or another --out")  # fmt: skip
    changed = []
    if cfg.task_version is not None and cfg.task_version != int(meta.get("task_version", 1)):
        changed.append(f"--task-version {cfg.task_version} (the checkpoint: "
                       f"{int(meta.get('task_version', 1))})")  # fmt: skip
    for option, value, key in (("--envs", cfg.envs, "envs"), ("--seed", cfg.seed, "seed"),
                               ("--env-runners", cfg.env_runners, "env_runners"),
                               ("--envs-per-runner", cfg.envs_per_runner, "envs_per_runner")):  # fmt: skip
        if value is not None and value != meta.get(key):
            changed.append(f"{option} {value} (the checkpoint: {meta.get(key)})")
    if cfg.env_kwargs is not None:
        wanted = {**default_env_kwargs, **cfg.env_kwargs}
        if wanted != meta["env_kwargs"]:
            changed.append(f"--env-kwargs {json.dumps(cfg.env_kwargs)} (the checkpoint: "
                           f"{json.dumps(meta['env_kwargs'])})")  # fmt: skip
    if cfg.reward is not None and cfg.reward != meta.get("train_reward", {}):
        changed.append(f"--reward {json.dumps(cfg.reward)} (the checkpoint: "
                       f"{json.dumps(meta.get('train_reward', {}))})")  # fmt: skip
    if cfg.reward_until is not None and cfg.reward_until != meta.get("train_reward_until"):
        changed.append(f"--reward-until {cfg.reward_until} (the checkpoint: "
                       f"{meta.get('train_reward_until')})")  # fmt: skip
    if cfg.profile is not None and cfg.profile != meta.get("train_profile", DEFAULT_PROFILE):
        changed.append(f"--profile {cfg.profile} (the checkpoint: "
                       f"{meta.get('train_profile', DEFAULT_PROFILE)})")  # fmt: skip
    stages = [list(stage) for stage in cfg.profile_from or ()]
    if cfg.profile_from is not None and stages != meta.get("train_profile_from", []):
        changed.append(f"--profile-from {_stages_text(stages)} (the checkpoint: "
                       f"{_stages_text(meta.get('train_profile_from', [])) or 'none'})")  # fmt: skip
    teacher = (meta.get("warm_start") or {}).get("teacher")
    if cfg.warm_start is not None and cfg.warm_start != teacher:
        changed.append(f"--warm-start {cfg.warm_start} (the checkpoint: {teacher})")
    if cfg.overrides:
        hp = meta["hyperparameters"]
        diff = {k: v for k, v in cfg.overrides.items() if hp.get(k, object()) != v}
        if diff:
            changed.append(f"--set {', '.join(f'{k}={json.dumps(v)}' for k, v in diff.items())} "
                           f"(the checkpoint: {', '.join(f'{k}={json.dumps(hp.get(k))}' for k in diff)})")  # fmt: skip
    if changed:
        raise TrainingError(f"--resume: {out} was trained with other settings: "
                            f"{'; '.join(changed)}; leave them out to continue with the "
                            "checkpoint's, or give another --out")  # fmt: skip
    return ckpt


def _stages_text(stages: list[list[Any]]) -> str:
    return " ".join(f"{step}={name}" for step, name in stages)
