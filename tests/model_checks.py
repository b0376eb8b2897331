"""Helpers of tests/test_model_files.py and tests/test_zoo.py: a short
scenario, ``velogym`` run as a user runs it, and the check that a loaded
policy acts as the model's own ``predict`` on normalized observations."""

import subprocess
import sys
from pathlib import Path

import numpy as np
from velogym import evaluation

# A short course, as in tests/test_evaluate.py.
SCENARIO = """
name = "short-hill"
description = "400 m with a 4 % bump, for the tests"
tasks = ["cadence", "shift", "ride"]
seeds = [11, 12]

[options]
rider_mass_kg = 75.0
target_cadence_rpm = 90.0
target_power_w = 150.0
preset = "sports"
front_teeth = 42
initial_speed_mps = 6.0

[options.course]
kind = "profile"
points = [[0, 10.0], [150, 10.0], [400, 14.0]]
"""


def velogym_cli(*args, cwd):
    """``velogym ...`` as a user runs it (the installed script)."""
    script = Path(sys.executable).parent / "velogym"
    command = [str(script)] if script.is_file() else [sys.executable, "-m", "velogym.cli"]
    return subprocess.run([*command, *args], capture_output=True, text=True, cwd=cwd,
                          check=False)  # fmt: skip


def same_actions(source, task, reference, normalize, steps=12, n=3):
    """Steps a vector env with ``source``'s actor; at each step the actor's
    actions must equal ``reference(normalize(obs), state, episode_start)``
    (the model's own predict). Returns whether the raw observations would
    have given other actions at some step (the normalization matters)."""
    vec = evaluation.make_vec_env(task, n, source.env_kwargs)
    try:
        actor = source.actor(vec)
        obs, _ = vec.reset(seed=[3, 4, 5][:n])
        starts = np.ones(n, dtype=bool)
        state = raw_state = None
        differs = False
        for _ in range(steps):
            actions = actor(obs, starts)
            expected, state = reference(normalize(obs), state, starts)
            np.testing.assert_array_equal(np.asarray(actions), np.asarray(expected))
            raw, raw_state = reference(obs, raw_state, starts)
            differs |= not np.array_equal(np.asarray(raw), np.asarray(expected))
            obs, _, term, trunc, _ = vec.step(actions)
            starts = np.logical_or(term, trunc)
        return differs
    finally:
        vec.close()


def predictor(model):
    def reference(obs, state, starts):
        return model.predict(obs, state=state, episode_start=starts, deterministic=True)

    return reference
