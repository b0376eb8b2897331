"""``velogym train``: Stable-Baselines3 PPO or SAC on the native batch (or SBX,
Stable-Baselines in JAX, ``--backend sbx``; or RLlib PPO, ``--backend rllib``),
with validation, checkpoints, resumption, a log, a learning curve and a final
comparison with the task's fuzzy baseline; several seeds as one run.

    velogym train --task ride --algo ppo --steps 5000000 --out runs/ride-ppo
    velogym train --task ride --algo ppo --steps 5000000 --out runs/ride-ppo --resume
    velogym train --task ride --algo ppo --steps 5000000 --seeds 3 --out runs/ride-sweep

Needs the ``train`` extra (``pip install 'velogym[train]'``: Stable-Baselines3
and PyTorch); everything else in velogym works without it.

The package, a module an idea:

| module | holds |
| --- | --- |
| :mod:`~velogym.train.config` | tasks, algorithms, backends, default hyperparameters and their ranges, :class:`~velogym.train.config.TrainConfig` |
| :mod:`~velogym.train.files` | atomic files, CSV lines |
| :mod:`~velogym.train.checkpoints` | checkpoint folders, the checks of ``--out`` and ``--resume`` |
| :mod:`~velogym.train.validation` | the validation split and its score |
| :mod:`~velogym.train.curves` | ``learning_curve.png`` |
| :mod:`~velogym.train.trainer` | what a run does whatever the library (:class:`~velogym.train.trainer.Trainer`), Ctrl-C |
| :mod:`~velogym.train.sb3_backend`, :mod:`~velogym.train.sbx_backend`, :mod:`~velogym.train.rllib_backend` | one backend each |
| :mod:`~velogym.train.run` | :func:`~velogym.train.run.train`: one run from start or resume to the final files |
| :mod:`~velogym.train.recipes` | the shipped agents' training commands by name (``--recipe``) |
| :mod:`~velogym.train.sweep` | :func:`~velogym.train.sweep.train_seeds`: several seeds, the selection rule, the summary |
| :mod:`~velogym.train.bench` | ``velogym bench train`` |

What a run does:

| step | how |
| --- | --- |
| ``--task-version`` | the task version trained on (``velogym/<Task>-v<N>``, default :data:`~velogym.train.config.DEFAULT_TASK_VERSION`): the training envs, validation and its references, the exported policy (its header records ``task_version``, so ``velogym evaluate`` rides it on that version) and the final evaluation; a resumed run keeps its checkpoint's |
| the env | ``velogym.sb3.make_sb3_vec_env`` (the Rust batch, ``--envs`` rides) in SB3's ``VecMonitor`` (raw episode returns) and ``VecNormalize`` (running observation normalization; the reward too for PPO, not for SAC); sub-env ``i`` of a run seeded ``S`` (``--seed``) resets with ``S x 2^34 + n + i`` after ``n`` env-steps (:func:`~velogym.train.config.env_seed`): no two seeds' episodes coincide, nor a run's before and after a resume, and all stay below 2^62, far from the suite's seeds in [2^63, 2^64) |
| action mode | Ride: ``multi_discrete`` for PPO (a categorical shift cannot saturate as a Box shift ``round(2a)`` does once a Gaussian's mean leaves [-1, 1]), ``box`` for SAC (which needs a Box); Shift: the native ``Discrete(5)`` for PPO, ``box`` for SAC; Cadence: ``box`` |
| validation | every ``--eval-every`` env-steps (and at step 0 and at the end) on a held-out split: the scenarios of ``standard-v1`` for the task with the seeds ``2^63 + 1000 + k``, k = 0..3 (:data:`~velogym.train.config.VALIDATION_SEEDS`), never the suite's test seeds ``2^63 + 0..3``; the deterministic policy as shipped (the actor in numpy, :mod:`~velogym.policies.mlp`, equal to SB3's ``predict`` to ~1e-7), the VecNormalize statistics frozen; the fuzzy baseline and ``constant`` are run once on the same episodes for the normalized score |
| checkpoints | ``checkpoints/step-<n>/``: ``policy.npz`` (the deterministic actor in numpy, so that any checkpoint can be chosen and evaluated without the library), ``checkpoint.json`` (task, algorithm, env kwargs, hyperparameters, envs, seed, steps, wall time, log rows; no RNG state, so a resumed run is not bit-identical to an uninterrupted one) and the backend's state: ``model.zip`` and ``vecnormalize.pkl`` (SB3, SBX; SAC's ``replay_buffer.pkl`` in the latest checkpoint only), ``rllib/`` (RLlib); at each validation, at the end and when stopped by Ctrl-C / SIGTERM |
| ``--reward`` | reward terms (``RewardConfig`` fields, e.g. ``{"shift_cost": 0.3}``) for the training env only: validation, the final evaluation and the exported policy keep the task's own reward, so every score stays comparable with the baselines'; recorded as ``train_reward`` |
| ``--reward-until`` | train on ``--reward`` up to this env-step, then on the task's own reward (a curriculum: shifts at almost no cost first, so that exploring them costs little until the agent knows when one pays; the switch happens at the first rollout from that step on, at once when a resumed run is past it); the sb3 and sbx backends; recorded as ``train_reward_until`` |
| ``--profile`` | the randomization of the training envs' episodes: ``default`` (the env's own), ``harsh`` (the distributions of ``velogym stress``), ``harsh_riders`` (the default roads and winds with the stress tests' riders, targets and bikes) ``wide_cadence`` (the default distributions with the stress tests' target cadences, 50 to 130 rpm) or ``wide_mass`` (the default distributions with the stress tests' rider masses, 45 to 130 kg); validation and the final evaluation ride the suite's scenarios either way; recorded as ``train_profile`` |
| ``--profile-from STEP=PROFILE`` | a curriculum of profiles: from env-step ``STEP`` on the training envs draw their episodes from ``PROFILE`` (the episodes going on ride on; repeat the option for more stages, at increasing steps); ``--profile`` before the first; recorded as ``train_profile_from``; a resume past a stage draws from its profile from the first rollout (sb3 and sbx backends) |
| ``--resume`` | continues from the latest checkpoint: the step count goes on (``reset_num_timesteps=False``) up to ``--steps`` (the total), ``log.csv`` is appended to; another task's, algorithm's or backend's folder, a corrupt checkpoint or changed ``--envs`` / ``--seed`` / ``--set`` / ``--env-kwargs`` / ``--reward`` / ``--profile`` are refused (exit 2) before anything is written |
| ``--backend`` | ``sb3`` (the default), ``sbx`` (the ``sbx`` extra: the same algorithms in JAX, the same folder; the final evaluation runs ``policy.npz``) or ``rllib`` (the ``ray`` extra: RLlib PPO on Ray env runners, :mod:`~velogym.train.rllib_backend`; no ``model.zip``, the checkpoints hold RLlib's state) |
| ``--seeds`` | several seeds as one run (:mod:`~velogym.train.sweep`): a folder per seed, each seed's checkpoint chosen by a selection rule fixed before training and recorded, evaluated on the test seeds, and ``summary.json``, ``summary.md``, ``learning_curves.png`` over seeds; with ``--ray [ADDRESS]`` the seeds run as Ray tasks |
| ``log.csv`` | one row per validation: :data:`~velogym.train.config.LOG_COLUMNS` |
| ``learning_curve.png`` | validation score, mean return, cadence error, shifts per minute, stall rate and episode length against env-steps, with the fuzzy baseline's validation values dashed, and the training episode return |
| the end | ``model.zip``, ``vecnormalize.pkl``, ``velogym.json`` (``{"task", "algorithm", "backend", "env_kwargs", "steps", "seed", ...}``: ``velogym evaluate --policy DIR/model.zip`` works for SB3), ``policy.npz`` (``velogym evaluate --policy DIR/policy.npz`` without PyTorch), and ``evaluate/``: ``velogym evaluate`` of the final model against the task's fuzzy baseline and ``constant`` on the suite's test seeds, whose table is printed |

Default hyperparameters (``--set KEY=VALUE`` changes one; VALUE is JSON, e.g.
``--set net_arch=[128,128]``; :data:`~velogym.train.config.PPO_DEFAULTS`, :data:`~velogym.train.config.SAC_DEFAULTS`;
every value is checked against its range, and PPO's minibatch must divide the
rollout):

- PPO: throughput settings, chosen by the side-by-side measurement of the
  README's training table (``tools/train_table.py``): :data:`~velogym.train.config.DEFAULT_ENVS`
  envs of ``n_steps`` each per rollout, large minibatches, few epochs. The
  learner, not the env, sets the pace of SB3 (the env takes a few percent of
  the time), so many envs and few large minibatch updates buy throughput;
  :data:`~velogym.train.config.PPO_CLASSIC` (16 envs x 256 steps, minibatches of 1024, 10 epochs)
  are the earlier defaults and RLlib's. ``learning_rate`` 1e-3 (a larger step
  for the fewer, larger updates; the classic settings keep 3e-4), ``gamma``
  0.995 (an episode is up to 6000 steps of 0.1 s: a horizon of ~200 steps =
  20 s sees a climb coming, 0.99 sees only 10 s), ``gae_lambda`` 0.95,
  ``ent_coef`` 0.001, ``clip_range`` 0.2, a 64-64 tanh MLP.
- SAC: SB3's defaults with a 1e5-step replay buffer, ``learning_starts``
  10 000 (uniform random actions first, so the buffer holds falls and
  shifts), ``batch_size`` 256, ``gamma`` 0.995 (as PPO), one gradient step
  per vector step (16 envs: one per 16 env-steps; raise ``gradient_steps``
  for more sample efficiency at a lower wall-clock rate), a 256-256 ReLU MLP.

The final model is the one at the end of training (not the best on
validation; every checkpoint is kept, and ``log.csv`` says which did best;
a sweep chooses by its recorded rule).
"""

from velogym.train.bench import bench_training
from velogym.train.config import (
    ALGORITHMS,
    BACKENDS,
    DEFAULT_BACKEND,
    DEFAULT_ENVS,
    DEFAULT_EVAL_EVERY,
    DEFAULT_TASK_VERSION,
    INSTALL_HINT,
    LOG_COLUMNS,
    MAX_ENVS,
    MAX_SEED,
    MAX_STEPS,
    PPO_CLASSIC,
    PPO_DEFAULTS,
    SAC_DEFAULTS,
    TASKS,
    VALIDATION_SEEDS,
    TrainConfig,
    TrainingError,
    TrainResult,
    default_action_mode,
    env_id,
    hyperparameters,
    model_kwargs,
    parse_profile_from,
    parse_set,
    require_sb3,
)
from velogym.train.curves import learning_curve
from velogym.train.run import train
from velogym.train.stress_selection import StressRule
from velogym.train.sweep import MAX_SEEDS, SelectionRule, SweepResult, train_seeds
from velogym.train.validation import Validation

__all__ = [
    "ALGORITHMS",
    "BACKENDS",
    "DEFAULT_BACKEND",
    "DEFAULT_ENVS",
    "DEFAULT_EVAL_EVERY",
    "DEFAULT_TASK_VERSION",
    "INSTALL_HINT",
    "LOG_COLUMNS",
    "MAX_ENVS",
    "MAX_SEED",
    "MAX_SEEDS",
    "MAX_STEPS",
    "PPO_CLASSIC",
    "PPO_DEFAULTS",
    "SAC_DEFAULTS",
    "TASKS",
    "VALIDATION_SEEDS",
    "SelectionRule",
    "StressRule",
    "SweepResult",
    "TrainConfig",
    "TrainResult",
    "TrainingError",
    "Validation",
    "bench_training",
    "default_action_mode",
    "env_id",
    "hyperparameters",
    "learning_curve",
    "model_kwargs",
    "parse_profile_from",
    "parse_set",
    "require_sb3",
    "train",
    "train_seeds",
]
