"""``velogym train``: Stable-Baselines3 PPO or SAC on the native batch (or
RLlib PPO, ``--backend rllib``), with validation, checkpoints, resumption, a
log, a learning curve and a final comparison with the task's fuzzy baseline.

    velogym train --task ride --algo ppo --steps 3000000 --out runs/ride-ppo
    velogym train --task ride --algo ppo --steps 3000000 --out runs/ride-ppo --resume

Needs the ``train`` extra (``pip install 'velogym[train]'``: Stable-Baselines3
and PyTorch); everything else in velogym works without it.

What it does:

| step | how |
| --- | --- |
| the env | ``velogym.sb3.make_sb3_vec_env`` (the Rust batch, ``--envs`` rides) in SB3's ``VecMonitor`` (raw episode returns) and ``VecNormalize`` (running observation normalization; the reward too for PPO, not for SAC); sub-env ``i`` is seeded with ``S + i`` (``--seed`` S; after a resume at step n with ``S + n + i``): small integers, never in the suite's range [2^63, 2^64) |
| action mode | Ride: ``multi_discrete`` for PPO (a categorical shift cannot saturate as a Box shift ``round(2a)`` does once a Gaussian's mean leaves [-1, 1]), ``box`` for SAC (which needs a Box); Shift: the native ``Discrete(5)`` for PPO, ``box`` for SAC; Cadence: ``box`` |
| validation | every ``--eval-every`` env-steps (and at step 0 and at the end) on a held-out split: the scenarios of ``standard-v1`` for the task with the seeds ``2^63 + 1000 + k``, k = 0..3 (:data:`VALIDATION_SEEDS`), never the suite's test seeds ``2^63 + 0..3``; the deterministic policy as shipped (the actor in numpy, :mod:`velogym.mlp_policy`, equal to SB3's ``predict`` to ~1e-7), the VecNormalize statistics frozen; the fuzzy baseline and ``constant`` are run once on the same episodes for the normalized score |
| checkpoints | ``checkpoints/step-<n>/``: ``model.zip``, ``vecnormalize.pkl``, ``checkpoint.json`` (task, algorithm, env kwargs, hyperparameters, envs, seed, steps, wall time, log rows; no RNG state, so a resumed run is not bit-identical to an uninterrupted one) and for SAC ``replay_buffer.pkl`` (the latest checkpoint only); at each validation, at the end and when stopped by Ctrl-C / SIGTERM |
| ``--reward`` | reward terms (``RewardConfig`` fields, e.g. ``{"shift_cost": 0.3}``) for the training env only: validation, the final evaluation and the exported policy keep the task's own reward, so every score stays comparable with the baselines'; recorded as ``train_reward`` |
| ``--profile`` | the randomization of the training envs' episodes: ``default`` (the env's own) or ``harsh`` (the distributions of ``velogym stress``: steeper grades, stronger winds, heavier and lighter riders, wider targets); validation and the final evaluation ride the suite's scenarios either way; recorded as ``train_profile`` |
| ``--resume`` | continues from the latest checkpoint: the step count goes on (``reset_num_timesteps=False``) up to ``--steps`` (the total), ``log.csv`` is appended to; another task's or algorithm's folder, a corrupt checkpoint or changed ``--envs`` / ``--seed`` / ``--set`` / ``--env-kwargs`` / ``--reward`` / ``--profile`` are refused (exit 2) before anything is written |
| ``--backend`` | ``sb3`` (the default: this module) or ``rllib``: RLlib PPO on Ray env runners (:mod:`velogym.training_rllib`) with the same folder, log, validation, learning curve, refusals and final evaluation; its checkpoints hold RLlib's state (``rllib/``) instead of ``model.zip`` and ``vecnormalize.pkl``, which it does not write at the end either; ``--resume`` refuses another backend's folder (checkpoints without a ``backend`` are SB3's) |
| ``log.csv`` | one row per validation: :data:`LOG_COLUMNS` |
| ``learning_curve.png`` | validation score, mean return, cadence error, shifts per minute, stall rate and episode length against env-steps, with the fuzzy baseline's validation values dashed, and the training episode return |
| the end | ``model.zip``, ``vecnormalize.pkl``, ``velogym.json`` (``{"task", "algorithm", "env_kwargs", "steps", "seed", ...}``: ``velogym evaluate --policy DIR/model.zip`` works), ``policy.npz`` (the actor in numpy, :mod:`velogym.mlp_policy`: ``velogym evaluate --policy DIR/policy.npz`` without PyTorch), and ``evaluate/``: ``velogym evaluate`` of the final model against the task's fuzzy baseline and ``constant`` on the suite's test seeds, whose table is printed |

Default hyperparameters (``--set KEY=VALUE`` changes one; VALUE is JSON, e.g.
``--set net_arch=[128,128]``; :data:`PPO_DEFAULTS`, :data:`SAC_DEFAULTS`):

- PPO: ``n_steps`` 256 per env (16 envs: 4096 steps per update, enough
  episodes' worth of states to estimate advantages across terrain changes),
  ``batch_size`` 1024 (the largest power of two up to 1024 dividing the
  rollout, so no truncated mini-batch), ``n_epochs`` 10, ``gamma`` 0.995
  (an episode is up to 6000 steps of 0.1 s: a horizon of ~200 steps = 20 s
  sees a climb coming, 0.99 sees only 10 s), ``gae_lambda`` 0.95,
  ``learning_rate`` 3e-4, ``ent_coef`` 0.001 (a little exploration; the
  reward's shift and force costs already punish dithering), ``clip_range``
  0.2, a 64-64 tanh MLP (SB3's default: the observation has 9-odd entries).
- SAC: SB3's defaults with a 1e5-step replay buffer, ``learning_starts``
  10 000 (uniform random actions first, so the buffer holds falls and
  shifts), ``batch_size`` 256, ``gamma`` 0.995 (as PPO), one gradient step
  per vector step (16 envs: one per 16 env-steps; raise ``gradient_steps``
  for more sample efficiency at a lower wall-clock rate), a 256-256 ReLU MLP.

The final model is the one at the end of training (not the best on
validation; every checkpoint is kept, and ``log.csv`` says which did best).
"""

from __future__ import annotations

import abc
import contextlib
import csv
import io
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ALGORITHMS",
    "BACKENDS",
    "INSTALL_HINT",
    "LOG_COLUMNS",
    "PPO_DEFAULTS",
    "SAC_DEFAULTS",
    "TASKS",
    "VALIDATION_SEEDS",
    "TrainConfig",
    "TrainingError",
    "bench_training",
    "default_action_mode",
    "require_sb3",
    "train",
]

TASKS = ("cadence", "shift", "ride")
ALGORITHMS = ("ppo", "sac")
#: ``--backend``: Stable-Baselines3 in this process, or RLlib (:mod:`velogym.training_rllib`).
BACKENDS = ("sb3", "rllib")
#: What a checkpoint folder holds beside ``checkpoint.json``, by backend (RLlib's
#: ``Algorithm.save_to_path`` folder is ``rllib/``).
CHECKPOINT_FILES = {"sb3": ("model.zip", "vecnormalize.pkl"), "rllib": ("rllib",)}
INSTALL_HINT = "install the training extra: pip install 'velogym[train]'"
SUITE = "standard-v1"
#: Reset seeds of the validation split (the suite's test seeds are 2**63 + 0..3).
VALIDATION_SEEDS = tuple(2**63 + 1000 + k for k in range(4))
#: What ``velogym train`` writes into its folder.
TRAIN_FILES = frozenset({"checkpoints", "log.csv", "learning_curve.png", "model.zip",
                         "vecnormalize.pkl", "velogym.json", "policy.npz", "evaluate"})  # fmt: skip
CHECKPOINT_FORMAT = "velogym-train-checkpoint"
MAX_STEPS = 10**10
#: The learning curve is redrawn after a validation at most this often (s), and at the end.
PLOT_EVERY_S = 30.0
MAX_ENVS = 4096
#: Seeds stay small: sub-env i of a run resumed at step n gets seed + n + i, far below 2**63.
MAX_SEED = 2**32 - 1

PPO_DEFAULTS: dict[str, Any] = {
    "n_steps": 256,
    "batch_size": 1024,
    "n_epochs": 10,
    "gamma": 0.995,
    "gae_lambda": 0.95,
    "learning_rate": 3e-4,
    "ent_coef": 0.001,
    "clip_range": 0.2,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "target_kl": None,
    "net_arch": [64, 64],
    "activation": "tanh",
}
SAC_DEFAULTS: dict[str, Any] = {
    "learning_rate": 3e-4,
    "buffer_size": 100_000,
    "learning_starts": 10_000,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.995,
    "train_freq": 1,
    "gradient_steps": 1,
    "ent_coef": "auto",
    "target_entropy": "auto",
    "net_arch": [256, 256],
    "activation": "relu",
}
_DEFAULTS = {"ppo": PPO_DEFAULTS, "sac": SAC_DEFAULTS}
_ACTIVATIONS = ("tanh", "relu", "elu", "leakyrelu")

#: Columns of ``log.csv`` (``val_`` = the validation split; ``train_`` = the
#: training episodes that ended since the previous row, raw rewards from VecMonitor).
LOG_COLUMNS = (
    "steps",
    "wall_s",
    "val_score",
    "val_mean_return",
    "val_mean_abs_cadence_error_rpm",
    "val_shifts_per_min",
    "val_stall_rate",
    "val_mean_length",
    "train_episode_return",
    "train_episodes",
)


class TrainingError(ValueError):
    """Bad input to ``velogym train`` (exit status 2)."""


def require_sb3() -> None:
    """Raise :class:`TrainingError` with the install hint when SB3 or torch is missing."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as err:
        raise TrainingError(f"velogym train needs Stable-Baselines3 and PyTorch ({err}); "
                            f"{INSTALL_HINT}") from None  # fmt: skip


def default_action_mode(task: str, algo: str) -> str:
    """The action mode each algorithm trains with (see the module docs)."""
    if task == "cadence":
        return "box"
    if algo == "sac":
        return "box"
    return "multi_discrete" if task == "ride" else "native"


def env_id(task: str) -> str:
    return f"velogym/{task.capitalize()}-v1"


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings (VALUE JSON, else a string) as a dict."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise TrainingError(f"--set {item!r}: expected KEY=VALUE (VALUE as JSON)")
        try:
            value = json.loads(text)
        except ValueError:
            value = text
        out[key] = value
    return out


def hyperparameters(algo: str, envs: int, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The defaults of ``algo`` with ``overrides``; unknown keys are refused."""
    defaults = _DEFAULTS[algo]
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise TrainingError(f"--set {', '.join(unknown)}: not a hyperparameter of "
                            f"{algo.upper()} here (known: {', '.join(defaults)})")  # fmt: skip
    hp = {**defaults, **overrides}
    if algo == "ppo" and "batch_size" not in overrides:
        n_steps = hp["n_steps"]
        if isinstance(n_steps, int) and n_steps > 0:
            hp["batch_size"] = math.gcd(n_steps * envs, PPO_DEFAULTS["batch_size"])
    if str(hp["activation"]).lower() not in _ACTIVATIONS:
        raise TrainingError(f"--set activation={hp['activation']}: expected one of "
                            f"{', '.join(_ACTIVATIONS)}")  # fmt: skip
    arch = hp["net_arch"]
    if not (isinstance(arch, list) and arch and all(isinstance(n, int) and 0 < n <= 4096
                                                    for n in arch)):  # fmt: skip
        raise TrainingError(
            f"--set net_arch={arch!r}: expected a list of layer sizes, e.g. [64, 64]"
        )
    for key in ("n_steps", "batch_size", "n_epochs", "buffer_size", "gradient_steps"):
        if key in hp and not (isinstance(hp[key], int) and hp[key] >= 1):
            raise TrainingError(f"--set {key}={hp[key]!r}: expected a positive integer")
    for key in ("gamma", "gae_lambda", "tau"):
        if key in hp and not (isinstance(hp[key], (int, float)) and 0 < hp[key] <= 1):
            raise TrainingError(f"--set {key}={hp[key]!r}: expected a number in (0, 1]")
    if _learning_rate(hp["learning_rate"]) is None:
        raise TrainingError(f"--set learning_rate={hp['learning_rate']!r}: expected a positive "
                            'number, or "lin_<number>" for a linear decay from it to 0')  # fmt: skip
    return hp


def _learning_rate(value: Any) -> float | None:
    """The initial learning rate of ``value`` (a number, or RL Zoo's ``"lin_<x>"``:
    a linear decay from x at the start of training to 0 at its end), or None."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            value = float(value[4:])
        except ValueError:
            return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) and value > 0 else None


def _schedule(value: Any) -> Any:
    """SB3's ``learning_rate``: a constant, or the linear schedule of ``"lin_<x>"``
    (SB3 calls it with the progress remaining, 1 at the start, 0 at ``--steps``)."""
    if isinstance(value, str):
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(_learning_rate(value), 0.0, 1.0)
    return value


@dataclass
class TrainConfig:
    """What ``velogym train`` was asked for (None: not given on the command line)."""

    task: str
    algo: str
    out: Path
    steps: int = 1_000_000
    envs: int | None = None
    seed: int | None = None
    eval_every: int | None = None
    resume: bool = False
    quiet: bool = False
    overrides: dict[str, Any] | None = None
    env_kwargs: dict[str, Any] | None = None
    #: Reward terms (``RewardConfig`` fields) for the training env only; validation, the final
    #: evaluation and the exported policy keep the task's own reward, so scores stay comparable.
    reward: dict[str, Any] | None = None
    #: The randomization profile of the training envs (``velogym._core.randomization_profile``:
    #: ``default`` or ``harsh``); None: ``default``. Validation and the final evaluation ride the
    #: suite's scenarios, whatever the profile; recorded as ``train_profile``.
    profile: str | None = None
    #: Rayon threads of the SB3 batch (0: one per CPU); RLlib's env runners use one each.
    threads: int = 0
    #: ``sb3`` or ``rllib`` (:data:`BACKENDS`).
    backend: str = "sb3"
    #: RLlib only: remote env runners (0: sampling in this process) and sub-envs in each.
    env_runners: int | None = None
    envs_per_runner: int | None = None
    #: RLlib only: the Ray cluster that runs the env runners (``host:port`` of its head
    #: node, ``auto``, ``ray://...``); None: the one ``RAY_ADDRESS`` names, else a local runtime.
    ray_address: str | None = None
    #: PyTorch's intra-op threads: 1, since a second thread on small MLPs mostly
    #: contends with the env's threads (SAC's update went from 6 to 37 ms on 2 busy cores).
    torch_threads: int = 1


DEFAULT_ENVS = 16
#: The randomization profile of the training envs unless ``--profile`` says otherwise.
DEFAULT_PROFILE = "default"
DEFAULT_SEED = 0
DEFAULT_EVAL_EVERY = 100_000


@dataclass
class TrainResult:
    out: Path
    steps: int
    wall_s: float
    stopped_by: int | None = None
    rows: list[dict[str, float]] = field(default_factory=list)
    table: str = ""


# ---------------------------------------------------------------------------
# files


def _umask() -> int:
    from velogym import output

    return output.umask()


def _readable(path: Path) -> None:
    os.chmod(path, 0o666 & ~_umask())


@contextlib.contextmanager
def _atomic_file(path: Path, suffix: str = "") -> Iterator[Path]:
    """A temporary path beside ``path`` (ending in ``suffix``), renamed onto
    it when the block ends without an exception."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _readable(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _copy_atomic(src: Path, dst: Path) -> None:
    with _atomic_file(dst) as tmp:
        shutil.copyfile(src, tmp)


def _write_json(path: Path, doc: Any) -> None:
    with _atomic_file(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def _csv_line(values: Sequence[Any]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in values])
    return buf.getvalue()


# ---------------------------------------------------------------------------
# checkpoints


def _checkpoint_name(steps: int) -> str:
    return f"step-{steps:012d}"


def _checkpoint_dirs(out: Path) -> list[tuple[int, Path]]:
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
class _Checkpoint:
    path: Path
    meta: dict[str, Any]


_META_KEYS = ("task", "algorithm", "env_kwargs", "hyperparameters", "envs", "seed", "steps",
              "wall_s", "log_rows")  # fmt: skip


def _read_checkpoint(path: Path) -> _Checkpoint:
    """The metadata of a checkpoint folder, or :class:`TrainingError` saying what is wrong."""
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
    backend = _backend_of(meta)
    if backend not in CHECKPOINT_FILES:
        raise TrainingError(f"checkpoint {path} is corrupt: checkpoint.json names the backend "
                            f"{backend!r}, not one of {', '.join(BACKENDS)}{hint}")  # fmt: skip
    for name in CHECKPOINT_FILES[backend]:
        if not (path / name).exists():
            raise TrainingError(f"checkpoint {path} is corrupt: {name} is missing{hint}")
    return _Checkpoint(path, meta)


def _backend_of(meta: Mapping[str, Any]) -> str:
    """The backend of a checkpoint (those written before backends existed are SB3's)."""
    return str(meta.get("backend", "sb3"))


def latest_checkpoint(out: Path) -> _Checkpoint | None:
    """The checkpoint with the most steps in ``out`` (its metadata checked)."""
    dirs = _checkpoint_dirs(out)
    if not dirs:
        return None
    return _read_checkpoint(dirs[-1][1])


# ---------------------------------------------------------------------------
# validation


@dataclass
class _Validation:
    task: str
    env_kwargs: dict[str, Any]
    seeds: list[int]
    options: list[Any]
    scenario_index: np.ndarray
    n_scenarios: int
    reference: dict[str, dict[str, float]] = field(default_factory=dict)
    ref_returns: dict[str, np.ndarray] = field(default_factory=dict)
    vec: Any = None

    @classmethod
    def build(cls, task: str, env_kwargs: Mapping[str, Any]) -> _Validation:
        from velogym import suites

        scenarios = suites.load(SUITE).for_task(task)
        seeds, options, index = [], [], []
        for j, scen in enumerate(scenarios):
            overlap = set(int(s) for s in scen.seeds) & set(VALIDATION_SEEDS)
            if overlap:  # pragma: no cover - a property of the shipped suite
                raise TrainingError(f"suite {SUITE} scenario {scen.name!r} uses validation seeds "
                                    f"{sorted(overlap)}")  # fmt: skip
            for s in VALIDATION_SEEDS:
                seeds.append(int(s))
                options.append(scen.options)
                index.append(j)
        return cls(task, dict(env_kwargs), seeds, options, np.array(index), len(scenarios))

    def _run(
        self, vec: Any, actor: Callable[[np.ndarray, np.ndarray], Any]
    ) -> dict[str, np.ndarray]:
        from velogym.evaluation import run_first_episodes

        stats, _, _ = run_first_episodes(vec, actor, self.seeds, self.options)
        return stats

    def _summary(self, stats: Mapping[str, np.ndarray]) -> dict[str, float]:
        def mean(key: str) -> float:
            v = np.asarray(stats[key], dtype=np.float64)
            v = v[np.isfinite(v)]
            return float(v.mean()) if v.size else math.nan

        return {
            "val_mean_return": mean("return"),
            "val_mean_abs_cadence_error_rpm": mean("mean_abs_cadence_error_rpm"),
            "val_shifts_per_min": mean("shifts_per_min"),
            "val_stall_rate": mean("stalled"),
            "val_mean_length": mean("length"),
        }

    def _per_scenario(self, returns: np.ndarray) -> np.ndarray:
        return np.array([float(np.mean(returns[self.scenario_index == j]))
                         for j in range(self.n_scenarios)])  # fmt: skip

    def run_references(self) -> None:
        """The fuzzy baseline and ``constant`` on the validation episodes."""
        from velogym.evaluation import make_vec_env
        from velogym.policies import REFERENCES, load_policy

        for name in (REFERENCES[self.task], "constant"):
            source = load_policy(name, self.task)
            vec = make_vec_env(self.task, len(self.seeds), source.env_kwargs)
            stats = self._run(vec, source.actor(vec))
            vec.close()
            self.reference[name] = self._summary(stats)
            self.ref_returns[name] = self._per_scenario(np.asarray(stats["return"], np.float64))

    def score(self, returns: np.ndarray) -> float:
        from velogym.policies import REFERENCES

        high = self.ref_returns[REFERENCES[self.task]]
        low = self.ref_returns["constant"]
        mine = self._per_scenario(returns)
        ok = np.abs(high - low) > 1e-12
        if not ok.any():
            return math.nan
        return float(np.mean(100.0 * (mine[ok] - low[ok]) / (high[ok] - low[ok])))

    def evaluate(self, predict: Callable[[np.ndarray], Any]) -> dict[str, float]:
        """The deterministic policy ``predict(raw_obs) -> actions`` on the split."""
        from velogym.evaluation import make_vec_env

        if self.vec is None:
            self.vec = make_vec_env(self.task, len(self.seeds), self.env_kwargs)
        stats = self._run(self.vec, lambda obs, _starts: predict(obs))
        row = self._summary(stats)
        row["val_score"] = self.score(np.asarray(stats["return"], np.float64))
        return row


# ---------------------------------------------------------------------------
# the learning curve


def learning_curve(rows: Sequence[Mapping[str, float]], path: Path, *, title: str,
                   reference: Mapping[str, Mapping[str, float]] | None = None) -> None:  # fmt: skip
    """``learning_curve.png`` from the log rows (matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["steps"] for r in rows], dtype=np.float64)
    panels = (
        ("val_score", "validation score (100 = fuzzy)", None),
        ("val_mean_return", "mean return (validation; training dotted)", "train_episode_return"),
        ("val_mean_abs_cadence_error_rpm", "mean |cadence error| rpm (log scale)", None),
        ("val_shifts_per_min", "shifts per minute (log scale)", None),
        ("val_stall_rate", "stall rate", None),
        ("val_mean_length", "episode length (steps)", None),
    )
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for ax, (key, label, extra) in zip(axes.ravel(), panels, strict=True):
        ys = np.array([r.get(key, math.nan) for r in rows], dtype=np.float64)
        ax.plot(steps, ys, marker="o", markersize=3, label="agent (validation)")
        if extra is not None:
            ex = np.array([r.get(extra, math.nan) for r in rows], dtype=np.float64)
            ax.plot(steps, ex, linestyle=":", marker=".", label="agent (training episodes)")
        for k, (name, ref) in enumerate((reference or {}).items()):
            if key in ref and math.isfinite(ref[key]):
                ax.axhline(ref[key], linestyle="--", linewidth=1, color=f"C{k + 2}", label=name)
        if key == "val_score":
            ax.axhline(100, linestyle="--", linewidth=1, color="C2")
            ax.axhline(0, linestyle="--", linewidth=1, color="C3")
        if "log scale" in label and np.any(ys > 0):
            # An untrained policy's errors and shifts are 10-100 times the trained ones'.
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_ylim(bottom=0)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 1].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("env-steps")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with _atomic_file(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


# ---------------------------------------------------------------------------
# signals


class _Stop:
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


@contextlib.contextmanager
def _route_signals(stop: _Stop) -> Iterator[None]:
    previous = {}
    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            previous[s] = signal.signal(s, stop.handler)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


# ---------------------------------------------------------------------------
# the run


def _activation_fn(name: str) -> Any:
    from torch import nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leakyrelu": nn.LeakyReLU}[name]


def _model_kwargs(algo: str, hp: Mapping[str, Any]) -> dict[str, Any]:
    kwargs = {k: v for k, v in hp.items() if k not in ("net_arch", "activation")}
    kwargs["learning_rate"] = _schedule(hp["learning_rate"])
    kwargs["policy_kwargs"] = {"net_arch": list(hp["net_arch"]),
                               "activation_fn": _activation_fn(str(hp["activation"]).lower())}  # fmt: skip
    return kwargs


def _check_dir(cfg: TrainConfig, trainer_cls: type[_Trainer]) -> _Checkpoint | None:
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
    backend = _backend_of(meta)
    if backend != cfg.backend:
        raise TrainingError(f"--resume: {out} holds a training with --backend {backend}, not "
                            f"{cfg.backend}; give --backend {backend}, or another --out")  # fmt: skip
    changed = []
    for option, value, key in (("--envs", cfg.envs, "envs"), ("--seed", cfg.seed, "seed"),
                               ("--env-runners", cfg.env_runners, "env_runners"),
                               ("--envs-per-runner", cfg.envs_per_runner, "envs_per_runner")):  # fmt: skip
        if value is not None and value != meta.get(key):
            changed.append(f"{option} {value} (the checkpoint: {meta.get(key)})")
    if cfg.env_kwargs is not None:
        wanted = {**trainer_cls.default_env_kwargs(cfg), **cfg.env_kwargs}
        if wanted != meta["env_kwargs"]:
            changed.append(f"--env-kwargs {json.dumps(cfg.env_kwargs)} (the checkpoint: "
                           f"{json.dumps(meta['env_kwargs'])})")  # fmt: skip
    if cfg.reward is not None and cfg.reward != meta.get("train_reward", {}):
        changed.append(f"--reward {json.dumps(cfg.reward)} (the checkpoint: "
                       f"{json.dumps(meta.get('train_reward', {}))})")  # fmt: skip
    if cfg.profile is not None and cfg.profile != meta.get("train_profile", DEFAULT_PROFILE):
        changed.append(f"--profile {cfg.profile} (the checkpoint: "
                       f"{meta.get('train_profile', DEFAULT_PROFILE)})")  # fmt: skip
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


class _Trainer(abc.ABC):
    """What a training run does whatever the library: the settings (new or a
    checkpoint's), the log, the progress bar, validation, checkpoint folders
    and the learning curve. A backend fills in :meth:`configure` (the batch
    size and the hyperparameters), :meth:`build` (the env and the model, new
    or loaded), :meth:`steps`, :meth:`policy` (the deterministic actor as a
    numpy :class:`~velogym.mlp_policy.MlpPolicy`), :meth:`save_into` (a
    checkpoint's files), :meth:`learn` and :meth:`final_files`."""

    #: ``--backend`` (recorded in the checkpoints and ``velogym.json``).
    backend = ""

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
    def build(self, ckpt: _Checkpoint | None) -> None:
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
    def learn(self, stop: _Stop) -> None:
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

    def setup(self, ckpt: _Checkpoint | None) -> None:
        cfg = self.cfg
        if ckpt is None:
            self.seed = DEFAULT_SEED if cfg.seed is None else cfg.seed
            self.env_kwargs = {**self.default_env_kwargs(cfg), **(cfg.env_kwargs or {})}
            self.train_reward = dict(cfg.reward or {})
            self.train_profile = cfg.profile or DEFAULT_PROFILE
            self.done = 0
            self.wall_base = 0.0
            self.log_rows = 0
            self.resumes = 0
        else:
            m = ckpt.meta
            self.seed = int(m["seed"])
            self.env_kwargs = dict(m["env_kwargs"])
            self.train_reward = dict(m.get("train_reward", {}))
            self.train_profile = str(m.get("train_profile", DEFAULT_PROFILE))
            self.done, self.wall_base = int(m["steps"]), float(m["wall_s"])
            self.log_rows = int(m["log_rows"])
            self.resumes = int(m.get("resumes", 0)) + 1
        self.configure(None if ckpt is None else ckpt.meta)
        self.eval_every = DEFAULT_EVAL_EVERY if cfg.eval_every is None else cfg.eval_every
        if "reward" in self.env_kwargs:
            raise TrainingError("--env-kwargs: give the reward to train with as --reward "
                                f"{json.dumps(self.env_kwargs['reward'])}, so the validation and "
                                "the final evaluation keep the task's own reward")  # fmt: skip
        if "randomization" in self.env_kwargs:
            raise TrainingError("--env-kwargs: give the randomization to train with as --profile "
                                "(default or harsh), so that it stays out of the exported "
                                "policy's env kwargs")  # fmt: skip
        self.train_randomization = _randomization(self.train_profile)
        self.build(ckpt)
        self.validation = _Validation.build(cfg.task, self.env_kwargs)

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
        header = _csv_line(LOG_COLUMNS)
        if self.done == 0 and self.log_rows == 0:
            with _atomic_file(path) as tmp:
                tmp.write_text(header, encoding="utf-8")
            return
        if not path.is_file():
            with _atomic_file(path) as tmp:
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
            with _atomic_file(path) as tmp:
                tmp.write_bytes(fixed)
        self.log_rows = len(keep) - 1

    # -- progress --------------------------------------------------------------

    def open_bar(self) -> None:
        from velogym.evaluation import progress_enabled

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
        """Training episodes that ended: ``count`` of them with returns summing to ``total_return``."""
        self.train_return_sum += float(total_return)
        self.train_episodes += int(count)

    def evaluate_and_checkpoint(self) -> None:
        steps = self.steps()
        if self.last_eval_steps == steps:
            return
        row: dict[str, float] = {"steps": float(steps)}
        policy = self.policy()
        row.update(self.validation.evaluate(lambda obs: policy.predict(obs)[0]))
        n = self.train_episodes
        row["train_episode_return"] = self.train_return_sum / n if n else math.nan
        row["train_episodes"] = float(n)
        self.train_return_sum, self.train_episodes = 0.0, 0
        row["wall_s"] = round(self.wall(), 3)
        self.rows.append(row)
        self.last_eval_steps = steps
        with (self.out / "log.csv").open("a", encoding="utf-8", newline="") as f:
            f.write(_csv_line([int(row[k]) if k in ("steps", "train_episodes") else row[k]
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
        from velogym.policies import REFERENCES

        self.last_plot = time.perf_counter()
        self.plotted_rows = len(self.rows)

        ref = self.validation.reference
        name = REFERENCES[self.cfg.task]
        shown = {f"{name} (validation)": ref[name]} if name in ref else {}
        learning_curve(self.rows, self.out / "learning_curve.png", reference=shown,
                       title=f"{env_id(self.cfg.task)}, {self.describe()}, seed {self.seed}: "
                             f"validation split of {SUITE}")  # fmt: skip

    def metadata(self, steps: int) -> dict[str, Any]:
        return {
            "format": CHECKPOINT_FORMAT,
            "version": 1,
            "task": self.cfg.task,
            "algorithm": self.cfg.algo.upper(),
            "backend": self.backend,
            "env_kwargs": self.env_kwargs,
            "train_reward": self.train_reward,
            "train_profile": self.train_profile,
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
        final = folder / _checkpoint_name(steps)
        tmp = Path(tempfile.mkdtemp(dir=folder, prefix=f".{final.name}.tmp-"))
        from velogym import output

        try:
            os.chmod(tmp, 0o777 & ~_umask())
            self.save_into(tmp)
            (tmp / "checkpoint.json").write_text(json.dumps(self.metadata(steps), indent=2) + "\n",
                                                 encoding="utf-8")  # fmt: skip
            for p in tmp.iterdir():
                if p.is_file():
                    _readable(p)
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


class _SB3Trainer(_Trainer):
    """Stable-Baselines3 PPO / SAC on the native batch (see the module docs)."""

    backend = "sb3"

    def configure(self, meta: Mapping[str, Any] | None) -> None:
        cfg = self.cfg
        if meta is None:
            self.envs = DEFAULT_ENVS if cfg.envs is None else cfg.envs
            self.hp = hyperparameters(cfg.algo, self.envs, cfg.overrides or {})
        else:
            self.envs, self.hp = int(meta["envs"]), dict(meta["hyperparameters"])

    def build(self, ckpt: _Checkpoint | None) -> None:
        import torch
        from stable_baselines3 import PPO, SAC
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

        from velogym.sb3 import make_sb3_vec_env

        cfg = self.cfg
        torch.set_num_threads(int(cfg.torch_threads))
        self.algo_cls = PPO if cfg.algo == "ppo" else SAC
        try:
            base = make_sb3_vec_env(env_id(cfg.task), num_envs=self.envs, threads=cfg.threads,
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
                                           verbose=0, **_model_kwargs(cfg.algo, self.hp))  # fmt: skip
            except (ValueError, AssertionError, TypeError) as err:
                raise TrainingError(f"{cfg.algo.upper()} refused the hyperparameters "
                                    f"{self.hp}: {err}") from None  # fmt: skip
        else:
            self.venv, self.model = self._load(ckpt, monitored, norm_reward)
            # Fresh episodes, not a replay of the first ones: sub-env i gets seed + steps + i.
            self.model.set_random_seed(self.seed + self.done)

    def _load(self, ckpt: _Checkpoint, monitored: Any, norm_reward: bool) -> tuple[Any, Any]:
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
                                     env_kwargs=self.env_kwargs)  # fmt: skip

    def save_into(self, folder: Path) -> None:
        self.model.save(folder / "model.zip")
        self.venv.save(folder / "vecnormalize.pkl")
        if self.cfg.algo == "sac":
            self.model.save_replay_buffer(folder / "replay_buffer.pkl")

    def checkpoint(self) -> None:
        super().checkpoint()
        # The replay buffer (megabytes) is kept in the latest checkpoint only.
        for s, p in _checkpoint_dirs(self.out):
            if s != self.last_checkpoint_steps and (p / "replay_buffer.pkl").exists():
                (p / "replay_buffer.pkl").unlink()

    def learn(self, stop: _Stop) -> None:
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
                if steps // trainer.eval_every > trainer.done_evals:
                    trainer.done_evals = steps // trainer.eval_every
                    trainer.evaluate_and_checkpoint()

        self.done_evals = self.done // self.eval_every
        remaining = self.cfg.steps - self.done
        if remaining > 0:
            self.model.learn(remaining, callback=Callback(), reset_num_timesteps=(self.done == 0),
                             progress_bar=False)  # fmt: skip

    def final_files(self) -> str:
        from velogym import mlp_policy

        _copy_atomic(self.latest / "model.zip", self.out / "model.zip")
        _copy_atomic(self.latest / "vecnormalize.pkl", self.out / "vecnormalize.pkl")
        mlp_policy.export(self.model, self.venv, self.out / "policy.npz", task=self.cfg.task,
                          env_kwargs=self.env_kwargs)  # fmt: skip
        return str(self.out / "model.zip")


def _randomization(profile: str) -> dict[str, Any] | None:
    """The core's randomization of ``profile`` as env kwargs; None for the
    default profile (the env's own). :class:`TrainingError` for another name."""
    from velogym import _core

    try:
        randomization = _core.randomization_profile(profile)
    except (ValueError, KeyError) as err:
        raise TrainingError(f"--profile {profile!r}: {err}") from None
    if profile == DEFAULT_PROFILE:
        return None
    return json.loads(randomization) if isinstance(randomization, str) else dict(randomization)


def _trainer_class(cfg: TrainConfig) -> type[_Trainer]:
    """The trainer of ``cfg.backend`` after checking the options that pick it
    (:class:`TrainingError` with the install hint when its library is missing)."""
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
        from velogym import rllib, training_rllib

        rllib.require_rllib()
        return training_rllib.RLlibTrainer
    for option, value in (("--env-runners", cfg.env_runners),
                          ("--envs-per-runner", cfg.envs_per_runner)):  # fmt: skip
        if value is not None:
            raise TrainingError(f"{option} {value} is an option of --backend rllib; with "
                                "--backend sb3 give the batch as --envs")  # fmt: skip
    if cfg.ray_address is not None:
        raise TrainingError(f"--ray {cfg.ray_address} is an option of --backend rllib: "
                            "Stable-Baselines3 trains in this process")  # fmt: skip
    require_sb3()
    return _SB3Trainer


def train(cfg: TrainConfig, *, say: Callable[[str], None] = print) -> TrainResult:
    """Train (or resume) as ``velogym train`` does; see the module docs.
    Bad input raises :class:`TrainingError` before anything is written."""
    trainer_cls = _trainer_class(cfg)
    ckpt = _check_dir(cfg, trainer_cls)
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
        stop = _Stop()
        trainer.open_bar()
        try:
            with _route_signals(stop):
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
        _finish(trainer, result)
        return result
    finally:
        trainer.close()


def _finish(trainer: _Trainer, result: TrainResult) -> None:
    """The final files, the policy export and the evaluation on the suite's test seeds."""
    from velogym import evaluation
    from velogym.policies import REFERENCES

    out, cfg = trainer.out, trainer.cfg
    evaluated = trainer.final_files()
    meta = {"task": cfg.task, "algorithm": cfg.algo.upper(), "backend": trainer.backend,
            "env_kwargs": trainer.env_kwargs, "train_reward": trainer.train_reward,
            "train_profile": trainer.train_profile,
            "steps": result.steps, "seed": trainer.seed, **trainer.run_info(),
            "hyperparameters": trainer.hp, "wall_s": round(result.wall_s, 3),
            "validation": {"suite": SUITE, "seeds": [str(s) for s in VALIDATION_SEEDS]},
            "versions": trainer.versions()}  # fmt: skip
    _write_json(out / "velogym.json", meta)
    ev = evaluation.evaluate(cfg.task, [evaluated, REFERENCES[cfg.task]], quiet=cfg.quiet)
    evaluation.write_outputs(ev, out / "evaluate")
    result.table = evaluation.summary_table(ev)


# ---------------------------------------------------------------------------
# the benchmark


def bench_training(
    envs: Sequence[int] = (16, 64),
    steps: int = 20_000,
    task: str = "ride",
    seed: int = 0,
    torch_threads: int = 1,
) -> list[dict[str, float]]:
    """SB3 PPO (the defaults above, ``n_steps`` 256) training throughput on
    the native batch: env-steps per second and the share of the wall time
    spent in the VecEnv's ``step_wait`` (the env), per number of envs."""
    require_sb3()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from velogym.sb3 import make_sb3_vec_env

    torch.set_num_threads(int(torch_threads))
    results = []
    # A short warm-up, so that the first size does not pay for PyTorch's first calls.
    warm = VecNormalize(VecMonitor(make_sb3_vec_env(env_id(task), num_envs=4,
                                                    action_mode=default_action_mode(task, "ppo"))))  # fmt: skip
    PPO("MlpPolicy", warm, device="cpu", n_steps=64, batch_size=256, n_epochs=1).learn(256)
    for n in envs:
        base = make_sb3_vec_env(env_id(task), num_envs=int(n),
                                action_mode=default_action_mode(task, "ppo"))  # fmt: skip
        spent = [0.0]
        inner = base.step_wait

        def timed(inner=inner, spent=spent):
            t = time.perf_counter()
            try:
                return inner()
            finally:
                spent[0] += time.perf_counter() - t

        base.step_wait = timed  # type: ignore[method-assign]
        hp = hyperparameters("ppo", int(n), {})
        venv = VecNormalize(VecMonitor(base), gamma=hp["gamma"])
        model = PPO("MlpPolicy", venv, device="cpu", seed=seed, verbose=0,
                    **_model_kwargs("ppo", hp))  # fmt: skip
        rollout = hp["n_steps"] * int(n)
        total = -(-int(steps) // rollout) * rollout  # whole rollouts, at least ``steps``
        t0 = time.perf_counter()
        model.learn(total)
        wall = time.perf_counter() - t0
        results.append({"envs": int(n), "steps": int(model.num_timesteps), "seconds": wall,
                        "steps_per_s": model.num_timesteps / wall,
                        "env_share": spent[0] / wall})  # fmt: skip
    return results
