"""The v3 tasks from Python: registered beside v1 and v2 with v2's spaces,
their reward defaults in the configuration, and the quality terms of a
random ride against the formula (the core's own tests pin v1's and v2's
episodes and check the terms in Rust)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import velogym


def test_v3_is_registered_with_v2s_spaces_and_its_own_quality():
    assert velogym.TASK_VERSIONS == (1, 2, 3)
    for task in ("Cadence", "Shift", "Ride"):
        v2, v3 = gym.make(f"velogym/{task}-v2"), gym.make(f"velogym/{task}-v3")
        assert v3.observation_space == v2.observation_space
        assert v3.action_space == v2.action_space
        reward2 = json.loads(v2.unwrapped.config_json)["reward"]
        reward3 = json.loads(v3.unwrapped.config_json)["reward"]
        changed = {k for k in reward3 if reward3[k] != reward2[k]}
        assert changed == {"cadence_quality", "cadence_scale_rpm", "gate_power_by_cadence"}, task
        assert (reward3["cadence_quality"], reward3["cadence_scale_rpm"]) == ("exponential", 10.0)
        assert reward3["gate_power_by_cadence"] is True
        assert (reward2["cadence_quality"], reward2["gate_power_by_cadence"]) == ("linear", False)


def test_the_quality_terms_of_a_random_ride_follow_the_formula():
    vec = gym.make_vec("velogym/Ride-v3", num_envs=8, action_mode="box")
    target_power = vec.unwrapped.observation_names.index("target_power_w")
    obs, _ = vec.reset(seed=3)
    vec.action_space.seed(3)
    far = 0
    for _ in range(400):
        target_w = obs[:, target_power].astype(np.float64)
        obs, _, _, _, info = vec.step(vec.action_space.sample())
        error = np.abs(info["cadence_error_rpm"])
        q_cadence = np.exp(-error / 10.0)
        q_power = 1.0 - np.minimum(np.abs(info["rider_power_w"] - target_w) / target_w, 1.0)
        live = info["steps"] > 1  # the target power of a reset env is in the new observation
        np.testing.assert_allclose(
            info["reward_cadence"][live], (q_cadence / 1.5)[live], rtol=1e-12
        )
        np.testing.assert_allclose(info["reward_power"][live], (0.5 * q_power * q_cadence / 1.5)[live],
                                   rtol=1e-5, atol=1e-9)  # fmt: skip
        far += int((error[live] > 20.0).sum())
    assert far > 0  # steps where v2's quality would be flat at 0


def test_shift_v2_and_later_score_against_the_classical_shifter():
    """On Shift-v2 and later the fuzzy shifter earns about as little as never shifting,
    so the score's 100 is threshold-shift's (velogym.policies.reference); v1 keeps the
    fuzzy baselines, and so do the other tasks."""
    from velogym import evaluation
    from velogym.policies import REFERENCES, reference

    assert [reference("shift", v) for v in (1, 2, 3)] == ["fuzzy-shift", *["threshold-shift"] * 2]
    for task in ("cadence", "ride"):
        assert {reference(task, v) for v in (1, 2, 3)} == {REFERENCES[task]}
    ev = evaluation.evaluate("shift", ["fuzzy-shift"], quiet=True, version=3)
    assert ev.config["normalized_score"]["100"] == "threshold-shift"
    assert ev.results["normalization"]["high"]["policy"] == "threshold-shift"
    scores = {n: p["suite"]["normalized_score"] for n, p in ev.results["policies"].items()}
    assert scores["threshold-shift"] == 100.0 and scores["constant"] == 0.0
    assert scores["fuzzy-shift"] < 50.0  # its v3 return is near constant's
