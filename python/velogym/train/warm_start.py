"""``velogym train --warm-start TEACHER``: start PPO from a baseline's behaviour.

Before the first PPO update the teacher (a baseline of
:data:`velogym.policies.loading.BASELINES`, e.g. ``pid-both``) rides the
training envs for ``--warm-start-steps`` env-steps; the new model's actor is
then fitted to its actions (behaviour cloning: the mean log-likelihood of the
teacher's actions under the policy, maximized with the model's own Adam) and
its critic to the discounted returns of those rides, in the normalized
rewards PPO will see. PPO then improves on the teacher instead of starting
from a uniform policy.

Why: on the v2 tasks a shift costs five steps' reward, so a uniform policy
(a shift at four steps in five) earns less than nothing each step, and
ending the ride early, by stalling, is the first thing PPO learns from it
(measured in ``docs/training.md``). A teacher's rides earn positive rewards
from the start; the selection rule and the final evaluation then tell
whether the agent went beyond it. The teacher's env-steps are recorded
(``warm_start`` in ``checkpoint.json`` and ``velogym.json``) and count in
the wall-clock time, not in ``--steps``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["WarmStart", "collect", "fit"]

#: Env-steps the teacher rides by default (512 envs x 512 steps: 7 hours of riding).
DEFAULT_STEPS = 262_144
#: Passes over the teacher's samples, and their minibatch: on Ride-v2 (pid-both, 262 144
#: samples) the cloned policy's validation score rose to ~100 by 20 passes of 1024.
DEFAULT_EPOCHS = 20
#: The cloning minibatch.
MINIBATCH = 1024
#: How much more each of the teacher's shifts counts in the actor's loss than a step it
#: held the gear. A teacher shifts about once in 400 steps, in states that look much like
#: its neighbours (its persistence timer is not observed): cloned unweighted, no state's
#: most likely action is a shift, and the deterministic clone never shifts.
SHIFT_WEIGHT = 10.0
#: The critic learns only from steps whose return is seen this far ahead (steps),
#: so that a return cut by the end of the collection does not bias it (0.995^600 = 5 %).
RETURN_HORIZON = 600


@dataclass
class WarmStart:
    """The teacher's rides: raw observations, actions, normalized rewards, ends."""

    obs: np.ndarray  # (T, N, obs_dim), raw
    actions: np.ndarray  # (T, N, action_dim)
    rewards: np.ndarray  # (T, N), as VecNormalize gave them
    dones: np.ndarray  # (T, N)


def collect(venv: Any, base: Any, teacher: str, steps: int) -> WarmStart:
    """Ride ``teacher`` on ``venv`` (a ``VecNormalize`` over ``base``, the velogym
    SB3 batch) for at least ``steps`` env-steps; the running statistics of
    ``venv`` are updated as PPO's rollouts would."""
    from velogym.policies import baselines
    from velogym.policies.loading import BASELINES

    policy = baselines.make_policy(BASELINES[teacher], base)
    n = venv.num_envs
    horizon = -(-int(steps) // n)
    venv.reset()
    raw = venv.get_original_obs()
    starts = np.ones(n, dtype=bool)
    obs, actions, rewards, dones = [], [], [], []
    for _ in range(horizon):
        action, _ = policy.predict(raw, episode_start=starts)
        obs.append(raw)
        actions.append(np.asarray(action).reshape(n, -1))
        _, reward, done, _ = venv.step(action)
        rewards.append(np.asarray(reward, dtype=np.float64))
        dones.append(np.asarray(done, dtype=bool))
        raw, starts = venv.get_original_obs(), dones[-1]
    return WarmStart(np.stack(obs), np.stack(actions), np.stack(rewards), np.stack(dones))


def discounted_returns(rewards: np.ndarray, dones: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = r_t + gamma (1 - done_t) G_{t+1}`` per env, 0 past the last step."""
    out = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1])
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * (1.0 - dones[t]) * running
        out[t] = running
    return out


def fit(model: Any, venv: Any, data: WarmStart, *, epochs: int, seed: int,
        task_shifts: bool = True) -> dict[str, float]:  # fmt: skip
    """Fit ``model``'s actor to the teacher's actions (its shifts weighted by
    :data:`SHIFT_WEIGHT` when ``task_shifts``) and its critic to the returns
    (:func:`discounted_returns` with the model's gamma), in minibatches of
    :data:`MINIBATCH`; the last epoch's weighted mean losses."""
    import torch

    policy = model.policy
    t_len, n = data.rewards.shape
    obs = venv.normalize_obs(data.obs.reshape(t_len * n, -1)).astype(np.float32)
    actions = data.actions.reshape(t_len * n, -1)
    if actions.shape[1] == 1:
        actions = actions[:, 0]
    returns = discounted_returns(data.rewards, data.dones, float(model.gamma)).reshape(-1)
    shift = data.actions.reshape(t_len * n, -1)[:, -1]  # the shift index, 2 = hold
    weights = np.where(shift != 2, SHIFT_WEIGHT, 1.0) if task_shifts else np.ones(len(shift))
    seen = np.zeros((t_len, n), dtype=bool)
    seen[: max(t_len - RETURN_HORIZON, 1)] = True
    seen = seen.reshape(-1)
    obs_t = torch.as_tensor(obs)
    weight_t = torch.as_tensor(weights, dtype=torch.float32)
    act_t = torch.as_tensor(actions)
    ret_t = torch.as_tensor(returns, dtype=torch.float32)
    seen_t = torch.as_tensor(seen)
    batch = MINIBATCH
    rng = np.random.default_rng(seed)
    policy.set_training_mode(True)
    losses: dict[str, float] = {}
    for _ in range(int(epochs)):
        order = rng.permutation(len(obs))
        sums = {"actor": 0.0, "critic": 0.0}
        count = 0
        for start in range(0, len(order), batch):
            idx = torch.as_tensor(order[start : start + batch])
            values, log_prob, _ = policy.evaluate_actions(obs_t[idx], act_t[idx])
            w = weight_t[idx]
            actor = -(w * log_prob).sum() / w.sum()
            mask = seen_t[idx]
            critic = (
                ((values.flatten() - ret_t[idx]) ** 2)[mask].mean() if mask.any() else 0 * actor
            )
            loss = actor + float(model.vf_coef) * critic
            policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), float(model.max_grad_norm))
            policy.optimizer.step()
            sums["actor"] += float(actor.detach())
            sums["critic"] += float(critic.detach())
            count += 1
        losses = {k: v / count for k, v in sums.items()}
    policy.set_training_mode(False)
    return losses
