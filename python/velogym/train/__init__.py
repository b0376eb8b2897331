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
| ``--backend`` | ``sb3`` (the default: this module) or ``rllib``: RLlib PPO on Ray env runners (:mod:`velogym.train.rllib_backend`) with the same folder, log, validation, learning curve, refusals and final evaluation; its checkpoints hold RLlib's state (``rllib/``) instead of ``model.zip`` and ``vecnormalize.pkl``, which it does not write at the end either; ``--resume`` refuses another backend's folder (checkpoints without a ``backend`` are SB3's) |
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

from velogym.train.bench import bench_training
from velogym.train.config import (
    ALGORITHMS,
    BACKENDS,
    DEFAULT_ENVS,
    DEFAULT_EVAL_EVERY,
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
    parse_set,
    require_sb3,
)
from velogym.train.curves import learning_curve
from velogym.train.run import train
from velogym.train.sweep import MAX_SEEDS, SelectionRule, SweepResult, train_seeds
from velogym.train.validation import Validation

__all__ = [
    "ALGORITHMS",
    "BACKENDS",
    "DEFAULT_ENVS",
    "DEFAULT_EVAL_EVERY",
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
    "parse_set",
    "require_sb3",
    "train",
    "train_seeds",
]
