"""What a training run is asked for: the tasks, algorithms and backends, the
default hyperparameters and their allowed ranges, :class:`TrainConfig`.

Every value here is checked before anything is written (:func:`hyperparameters`
raises :class:`TrainingError` naming the option, the value and the range).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "ALGORITHMS",
    "BACKENDS",
    "DEFAULT_BACKEND",
    "DEFAULT_ENVS",
    "DEFAULT_EVAL_EVERY",
    "DEFAULT_TASK_VERSION",
    "INSTALL_HINT",
    "LOG_COLUMNS",
    "PPO_CLASSIC",
    "PPO_DEFAULTS",
    "SAC_DEFAULTS",
    "TASKS",
    "VALIDATION_SEEDS",
    "TrainConfig",
    "TrainResult",
    "TrainingError",
    "check_task_version",
    "default_action_mode",
    "env_id",
    "hyperparameters",
    "parse_set",
    "require_sb3",
]

TASKS = ("cadence", "shift", "ride")
#: The task version (``velogym/<Task>-v<N>``) a new run trains on without ``--task-version``;
#: a checkpoint written before versions were recorded is v1's.
DEFAULT_TASK_VERSION = 1
ALGORITHMS = ("ppo", "sac")
#: ``--backend``: Stable-Baselines3 (PyTorch) or SBX (JAX, :mod:`velogym.train.sbx_backend`) in
#: this process, or RLlib on Ray (:mod:`velogym.train.rllib_backend`).
BACKENDS = ("sb3", "sbx", "rllib")
#: The backend of ``velogym train`` without ``--backend``: the faster of SB3 and SBX at the same
#: settings in the README's training table.
DEFAULT_BACKEND = "sb3"
#: What a checkpoint folder holds beside ``checkpoint.json`` and ``policy.npz``, by backend
#: (RLlib's ``Algorithm.save_to_path`` folder is ``rllib/``).
CHECKPOINT_FILES = {"sb3": ("model.zip", "vecnormalize.pkl"), "sbx": ("model.zip", "vecnormalize.pkl"),
                    "rllib": ("rllib",)}  # fmt: skip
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
#: The training envs' seeds of consecutive run seeds are this far apart (:func:`env_seed`):
#: more than any run's steps plus envs, so that no two seeds' episodes coincide.
SEED_STRIDE = 2**34
#: Run seeds stay below 2**28: their env seeds (:func:`env_seed`) stay below 2**62, far from
#: the suite's test and validation seeds in [2**63, 2**64).
MAX_SEED = 2**28 - 1

#: PPO's defaults: throughput settings (many envs, short rollouts, large minibatches, few
#: epochs, as PufferLib and RL Zoo's Atari/MuJoCo-at-scale configurations), chosen from the
#: side-by-side measurement in the README's training table (``tools/train_table.py``).
#: With :data:`DEFAULT_ENVS` 512 envs a rollout is 512 x 32 = 16384 env-steps (27 minutes of
#: riding), updated in 2 epochs of 2 minibatches of 8192.
PPO_DEFAULTS: dict[str, Any] = {
    "n_steps": 32,
    "batch_size": 8192,
    "n_epochs": 2,
    "gamma": 0.995,
    "gae_lambda": 0.95,
    # Fewer, larger updates than SB3's usual 10 epochs of 64: a larger step per update.
    "learning_rate": 1e-3,
    "ent_coef": 0.001,
    "clip_range": 0.2,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "target_kl": None,
    "net_arch": [64, 64],
    "activation": "tanh",
}
#: Hyperparameters that build the policy network rather than go to the library's constructor.
OWN_HYPERPARAMETERS = ("net_arch", "activation")
#: The defaults before the throughput settings (16 envs of 256 steps, minibatches of 1024,
#: 10 epochs: SB3's own style), kept for comparison (``--envs 16 --set n_steps=256 --set
#: batch_size=1024 --set n_epochs=10``) and as the RLlib backend's defaults.
PPO_CLASSIC: dict[str, Any] = {**PPO_DEFAULTS, "n_steps": 256, "batch_size": 1024,
                               "n_epochs": 10, "learning_rate": 3e-4}  # fmt: skip
#: SAC's defaults: SB3's with a 1e5-step replay buffer and gamma 0.995 (see velogym.train).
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
#: The envs of the training batch per algorithm (``--envs``): PPO's throughput settings want
#: many; SAC takes one gradient step per vector step, so more envs mean fewer updates per sample.
DEFAULT_ENVS = {"ppo": 512, "sac": 16}
#: Env-steps between two validations, per algorithm (a validation rides 28 episodes, ~1 s).
DEFAULT_EVAL_EVERY = {"ppo": 500_000, "sac": 100_000}
ACTIVATIONS = ("tanh", "relu", "elu", "leakyrelu")
MAX_LAYERS = 8
MAX_WIDTH = 4096

#: The allowed range of each numeric hyperparameter: (kind, low, high, low inclusive);
#: ``high`` is always inclusive. ``int`` values must be integers (not booleans).
_RANGES: dict[str, tuple[str, float, float, bool]] = {
    "n_steps": ("int", 1, 100_000, True),
    "batch_size": ("int", 1, 10_000_000, True),
    "n_epochs": ("int", 1, 1000, True),
    "buffer_size": ("int", 1, 100_000_000, True),
    "learning_starts": ("int", 0, MAX_STEPS, True),
    "train_freq": ("int", 1, 1_000_000, True),
    "gradient_steps": ("int", 1, 10_000, True),
    "gamma": ("float", 0, 1, False),
    "gae_lambda": ("float", 0, 1, True),
    "tau": ("float", 0, 1, False),
    "clip_range": ("float", 0, 10, False),
    "vf_coef": ("float", 0, 100, True),
    "max_grad_norm": ("float", 0, 1e6, False),
    "target_kl": ("float", 0, 10, False),
}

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
    """The action mode each algorithm trains with: Ride ``multi_discrete`` for
    PPO (a categorical shift cannot saturate as a Box shift ``round(2a)`` does
    once a Gaussian's mean leaves [-1, 1]), ``box`` for SAC (which needs a
    Box); Shift its native ``Discrete(5)`` for PPO, ``box`` for SAC; Cadence ``box``."""
    if task == "cadence":
        return "box"
    if algo == "sac":
        return "box"
    return "multi_discrete" if task == "ride" else "native"


def env_seed(seed: int, steps: int) -> int:
    """The reset seed of sub-env 0 of the training batch of a run seeded ``seed``
    after ``steps`` env-steps (sub-env i gets it + i): ``seed x 2**34 + steps``.
    Two seeds' streams never overlap (seeds ``S + i`` would share all but one
    sub-env's episodes with seed ``S + 1``), nor do a run's before and after a resume."""
    return int(seed) * SEED_STRIDE + int(steps)


def env_id(task: str, version: int = DEFAULT_TASK_VERSION) -> str:
    """The Gymnasium id a run trains on: ``velogym/<Task>-v<version>``."""
    return f"velogym/{task.capitalize()}-v{int(version)}"


def check_task_version(version: Any) -> int:
    """``--task-version``: one of the registered task versions, else :class:`TrainingError`."""
    from velogym import _core

    versions = tuple(_core.TASK_VERSIONS)
    if isinstance(version, bool) or version not in versions:
        raise TrainingError(f"--task-version {version!r} is not one of "
                            f"{', '.join(map(str, versions))}")  # fmt: skip
    return int(version)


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


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_range(key: str, value: Any) -> None:
    kind, low, high, low_inclusive = _RANGES[key]
    if key == "target_kl" and value is None:
        return
    ok = _is_number(value) and math.isfinite(value) and value <= high
    ok = ok and (value >= low if low_inclusive else value > low)
    if kind == "int":
        ok = ok and isinstance(value, int)
    if not ok:
        left = "[" if low_inclusive else "("
        what = "an integer" if kind == "int" else "a number"
        extra = " or null (no limit)" if key == "target_kl" else ""
        raise TrainingError(f"--set {key}={json.dumps(value)}: expected {what} in "
                            f"{left}{low:g}, {high:g}]{extra}")  # fmt: skip


def _check_net(hp: Mapping[str, Any]) -> None:
    if str(hp["activation"]).lower() not in ACTIVATIONS:
        raise TrainingError(f"--set activation={json.dumps(hp['activation'])}: expected one of "
                            f"{', '.join(ACTIVATIONS)}")  # fmt: skip
    arch = hp["net_arch"]
    if not (isinstance(arch, list) and 1 <= len(arch) <= MAX_LAYERS
            and all(isinstance(n, int) and not isinstance(n, bool) and 0 < n <= MAX_WIDTH
                    for n in arch)):  # fmt: skip
        raise TrainingError(f"--set net_arch={json.dumps(arch)}: expected a list of 1 to "
                            f"{MAX_LAYERS} layer sizes in [1, {MAX_WIDTH}], e.g. [64, 64]")  # fmt: skip


def _check_sac_entropy(hp: Mapping[str, Any]) -> None:
    ent = hp["ent_coef"]
    if isinstance(ent, str):
        start = ent[5:] if ent.startswith("auto_") else ("1" if ent == "auto" else "")
        try:
            ok = math.isfinite(float(start)) and float(start) > 0
        except ValueError:
            ok = False
    else:
        ok = _is_number(ent) and math.isfinite(ent) and ent > 0
    if not ok:
        raise TrainingError(f"--set ent_coef={json.dumps(ent)}: expected a positive number, "
                            '"auto" or "auto_<initial value>"')  # fmt: skip
    target = hp["target_entropy"]
    if target != "auto" and not (_is_number(target) and math.isfinite(target)):
        raise TrainingError(f"--set target_entropy={json.dumps(target)}: expected a number or "
                            '"auto"')  # fmt: skip


def hyperparameters(algo: str, envs: int, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The defaults of ``algo`` with ``overrides``, every value checked against
    its range and against the batch of ``envs`` envs; unknown keys refused."""
    defaults = _DEFAULTS[algo]
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise TrainingError(f"--set {', '.join(unknown)}: not a hyperparameter of "
                            f"{algo.upper()} here (known: {', '.join(defaults)})")  # fmt: skip
    hp = {**defaults, **overrides}
    for key in hp.keys() & _RANGES.keys():
        _check_range(key, hp[key])
    _check_net(hp)
    if learning_rate_start(hp["learning_rate"]) is None:
        raise TrainingError(f"--set learning_rate={json.dumps(hp['learning_rate'])}: expected a "
                            'number in (0, 1], or "lin_<number>" for a linear decay from it to 0')  # fmt: skip
    if algo == "ppo":
        _check_ppo_batch(hp, envs, explicit="batch_size" in overrides)
        ent = hp["ent_coef"]
        if not (_is_number(ent) and math.isfinite(ent) and 0 <= ent <= 10):
            raise TrainingError(f"--set ent_coef={json.dumps(ent)}: expected a number in [0, 10]")
    else:
        _check_sac_entropy(hp)
        if hp["batch_size"] > hp["buffer_size"]:
            raise TrainingError(f"--set batch_size={hp['batch_size']}: larger than the replay "
                                f"buffer (buffer_size={hp['buffer_size']})")  # fmt: skip
    return hp


def _check_ppo_batch(hp: dict[str, Any], envs: int, *, explicit: bool) -> None:
    """The minibatch must divide the rollout (``n_steps`` x ``envs``): a larger
    one cannot be drawn, and a remainder would be a truncated minibatch."""
    rollout = hp["n_steps"] * envs
    if not explicit:
        hp["batch_size"] = math.gcd(rollout, PPO_DEFAULTS["batch_size"])
        return
    if hp["batch_size"] > rollout:
        raise TrainingError(f"--set batch_size={hp['batch_size']}: larger than the rollout of "
                            f"n_steps x envs = {hp['n_steps']} x {envs} = {rollout}; lower it "
                            "or raise --set n_steps / --envs")  # fmt: skip
    if rollout % hp["batch_size"]:
        raise TrainingError(f"--set batch_size={hp['batch_size']}: does not divide the rollout "
                            f"of n_steps x envs = {rollout} (a truncated minibatch); give a "
                            f"divisor, e.g. {math.gcd(rollout, hp['batch_size'])}")  # fmt: skip


def learning_rate_start(value: Any) -> float | None:
    """The initial learning rate of ``value`` (a number in (0, 1], or RL Zoo's
    ``"lin_<x>"``: a linear decay from x at the start of training to 0 at its end), or None."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            value = float(value[4:])
        except ValueError:
            return None
    if not _is_number(value):
        return None
    return float(value) if math.isfinite(value) and 0 < value <= 1 else None


@dataclass
class TrainConfig:
    """What ``velogym train`` was asked for (None: not given on the command line)."""

    task: str
    algo: str
    out: Path
    steps: int = 1_000_000
    #: ``velogym/<Task>-v<task_version>``; None: :data:`DEFAULT_TASK_VERSION` for a new run,
    #: the checkpoint's on ``--resume``. Validation, the references, the exported policy and
    #: the final evaluation all use this version.
    task_version: int | None = None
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
    #: ``--reward-until``: train on ``reward`` up to this env-step, then on the task's own
    #: reward (a curriculum: cheap shifts first, so that exploring a shift costs little until
    #: the agent knows when one pays); None: ``reward`` throughout. Recorded as
    #: ``train_reward_until``.
    reward_until: int | None = None
    #: The randomization profile of the training envs (``velogym._core.randomization_profile``:
    #: ``default``, ``harsh``, ``harsh_riders``, ``wide_cadence`` or ``wide_mass``); None: ``default``. Validation and the final evaluation ride the
    #: suite's scenarios, whatever the profile; recorded as ``train_profile``.
    profile: str | None = None
    #: ``--profile-from STEP=PROFILE``: a curriculum of profiles, each ``(step, profile)``
    #: trained on from that env-step on (episodes begun after it; those going on ride on),
    #: the steps increasing; ``profile`` before the first. Recorded as ``train_profile_from``.
    profile_from: tuple[tuple[int, str], ...] | None = None
    #: Rayon threads of the SB3 batch (0: one per CPU); RLlib's env runners use one each.
    threads: int = 0
    #: One of :data:`BACKENDS`.
    backend: str = DEFAULT_BACKEND
    #: RLlib only: remote env runners (0: sampling in this process) and sub-envs in each.
    env_runners: int | None = None
    envs_per_runner: int | None = None
    #: RLlib only: the Ray cluster that runs the env runners (``host:port`` of its head
    #: node, ``auto``, ``ray://...``); None: the one ``RAY_ADDRESS`` names, else a local runtime.
    ray_address: str | None = None
    #: PyTorch's intra-op threads: 1, since a second thread on small MLPs mostly
    #: contends with the env's threads (SAC's update went from 6 to 37 ms on 2 busy cores).
    torch_threads: int = 1
    #: ``--warm-start``: a baseline (``pid-both``, ...) whose rides the new PPO model is fitted
    #: to before its first update (:mod:`velogym.train.warm_start`); None: a uniform start.
    warm_start: str | None = None
    #: ``--warm-start-steps``: the teacher's env-steps (None: ``warm_start.DEFAULT_STEPS``).
    warm_start_steps: int | None = None
    #: Final evaluation on the suite's test seeds at the end (a sweep evaluates the selected
    #: checkpoint instead and turns this off for its seeds).
    final_evaluation: bool = True


#: The randomization profile of the training envs unless ``--profile`` says otherwise.
DEFAULT_PROFILE = "default"
DEFAULT_SEED = 0


@dataclass
class TrainResult:
    out: Path
    steps: int
    wall_s: float
    stopped_by: int | None = None
    rows: list[dict[str, float]] = field(default_factory=list)
    table: str = ""


def activation_fn(name: str) -> Any:
    from torch import nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leakyrelu": nn.LeakyReLU}[name]


def schedule(value: Any) -> Any:
    """SB3's ``learning_rate``: a constant, or the linear schedule of ``"lin_<x>"``
    (SB3 calls it with the progress remaining, 1 at the start, 0 at ``--steps``)."""
    if isinstance(value, str):
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(learning_rate_start(value), 0.0, 1.0)
    return value


def model_kwargs(algo: str, hp: Mapping[str, Any]) -> dict[str, Any]:
    """SB3's constructor arguments for the hyperparameters ``hp``."""
    kwargs = {k: v for k, v in hp.items() if k not in OWN_HYPERPARAMETERS}
    kwargs["learning_rate"] = schedule(hp["learning_rate"])
    kwargs["policy_kwargs"] = {"net_arch": list(hp["net_arch"]),
                               "activation_fn": activation_fn(str(hp["activation"]).lower())}  # fmt: skip
    return kwargs


def randomization(profile: str) -> dict[str, Any] | None:
    """The core's randomization of ``profile`` as env kwargs; None for the
    default profile (the env's own). :class:`TrainingError` for another name."""
    from velogym import _core

    try:
        value = _core.randomization_profile(profile)
    except (ValueError, KeyError) as err:
        raise TrainingError(f"--profile {profile!r}: {err}") from None
    if profile == DEFAULT_PROFILE:
        return None
    return json.loads(value) if isinstance(value, str) else dict(value)


def parse_profile_from(items: list[str] | None) -> tuple[tuple[int, str], ...] | None:
    """``--profile-from STEP=PROFILE`` options as ``((step, profile), ...)``; None for none.
    :class:`TrainingError` for an item of another form (the steps and names are checked
    with the run's ``--steps``)."""
    if not items:
        return None
    stages = []
    for item in items:
        step, sep, profile = item.partition("=")
        try:
            stages.append((int(step.replace("_", "")), profile))
        except ValueError:
            sep = ""
        if not sep or not profile:
            raise TrainingError(f"--profile-from {item!r}: expected STEP=PROFILE, e.g. "
                                "8000000=harsh")  # fmt: skip
    return tuple(stages)
