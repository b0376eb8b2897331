"""Exported MLP policies (velogym.mlp_policy): the same actions as the SB3
model's deterministic predict, for PPO (Box, Discrete, MultiDiscrete) and
SAC, and loading and acting without PyTorch."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from velogym import mlp_policy
from velogym.mlp_policy import MlpPolicy, MlpPolicyError

CASES = [
    ("Cadence", "box", "PPO"),
    ("Shift", "native", "PPO"),
    ("Ride", "multi_discrete", "PPO"),
    ("Ride", "box", "SAC"),
]


def _trained(task, mode, algo, tmp_path):
    """A briefly trained model, its VecNormalize, and observations recorded on the env."""
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    from velogym.sb3 import make_sb3_vec_env

    venv = VecNormalize(VecMonitor(make_sb3_vec_env(f"velogym/{task}-v1", num_envs=4,
                                                    action_mode=mode, max_episode_steps=100)),
                        norm_reward=(algo == "PPO"))  # fmt: skip
    if algo == "PPO":
        kwargs = {"n_steps": 32, "batch_size": 64, "n_epochs": 2,
                  "policy_kwargs": {"net_arch": [32, 16]}}  # fmt: skip
    else:
        kwargs = {"learning_starts": 32, "buffer_size": 1000, "batch_size": 32,
                  "policy_kwargs": {"net_arch": [32, 32]}}  # fmt: skip
    model = getattr(sb3, algo)("MlpPolicy", venv, device="cpu", seed=0, **kwargs)
    model.learn(256)
    folder = tmp_path / f"{task}-{algo}"
    folder.mkdir()
    model.save(folder / "model.zip")
    venv.save(folder / "vecnormalize.pkl")
    # Recorded observations: the env under random actions, raw (not normalized).
    rng = np.random.default_rng(0)
    venv.training = False
    obs = [venv.get_original_obs()]
    for _ in range(60):
        actions = np.stack([venv.action_space.sample() for _ in range(4)])
        venv.step(actions)
        obs.append(venv.get_original_obs())
    recorded = np.concatenate(obs).astype(np.float32)
    recorded = np.concatenate([recorded, recorded * rng.uniform(0.5, 1.5, recorded.shape)])
    return model, venv, folder, recorded.astype(np.float32)


@pytest.mark.parametrize(("task", "mode", "algo"), CASES)
def test_the_exported_policy_acts_as_the_sb3_model(task, mode, algo, tmp_path):
    model, venv, folder, obs = _trained(task, mode, algo, tmp_path)
    out = mlp_policy.export(folder / "model.zip", folder / "vecnormalize.pkl",
                            folder / "policy.npz", task=task.lower(),
                            env_kwargs={"action_mode": mode})  # fmt: skip
    policy = MlpPolicy.load(out)
    assert policy.algorithm == algo and policy.task == task.lower()
    assert policy.env_kwargs == {"action_mode": mode}
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    got, state = policy.predict(obs)
    assert state is None
    assert got.shape == expected.shape and got.dtype == expected.dtype
    if mode == "box":
        np.testing.assert_allclose(got, expected, atol=1e-6, rtol=0)
    else:
        np.testing.assert_array_equal(got, expected)
    # One observation at a time, as SB3 takes it.
    for i in (0, 17, len(obs) - 1):
        one, _ = policy.predict(obs[i], state=None, episode_start=None, deterministic=True)
        sb3_one, _ = model.predict(venv.normalize_obs(obs[i]), deterministic=True)
        assert np.shape(one) == np.shape(sb3_one)
        np.testing.assert_allclose(np.asarray(one, np.float64), np.asarray(sb3_one, np.float64),
                                   atol=1e-6, rtol=0)  # fmt: skip
    with pytest.raises(ValueError, match="deterministically"):
        policy.predict(obs, deterministic=False)
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        policy.predict(np.zeros((3, 4), np.float32))


def test_it_loads_and_acts_without_torch(tmp_path):
    model, venv, folder, obs = _trained("Ride", "multi_discrete", "PPO", tmp_path)
    mlp_policy.export(model, venv, folder / "policy.npz", task="ride",
                      env_kwargs={"action_mode": "multi_discrete"})  # fmt: skip
    np.save(folder / "obs.npy", obs)
    scenario = tmp_path / "flat.toml"
    scenario.write_text(
        'name = "flat"\ntasks = ["ride"]\nseeds = [5]\n[options]\ntarget_cadence_rpm = 90.0\n'
        '[options.course]\nkind = "profile"\npoints = [[0, 0.0], [300, 0.0]]\n'
    )
    np.save(folder / "expected.npy", model.predict(venv.normalize_obs(obs), deterministic=True)[0])
    script = textwrap.dedent(f"""
        import sys
        sys.modules["torch"] = None               # importing torch now raises ImportError
        sys.modules["stable_baselines3"] = None
        import numpy as np
        from velogym.mlp_policy import MlpPolicy
        policy = MlpPolicy.load({str(folder / "policy.npz")!r})
        got, _ = policy.predict(np.load({str(folder / "obs.npy")!r}))
        assert np.array_equal(got, np.load({str(folder / "expected.npy")!r})), "actions differ"
        from velogym.cli import main
        code = main(["evaluate", "--task", "ride", "--policy", {str(folder / "policy.npz")!r},
                     "--scenario", {str(scenario)!r}, "--out", {str(tmp_path / "ev")!r},
                     "--reps", "10", "--quiet"])
        assert code == 0, code
        assert sys.modules["torch"] is None
        print("ok", got.shape)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.rstrip().endswith(f"ok ({len(obs)}, 2)"), done.stdout
    assert (tmp_path / "ev" / "results.json").is_file()


def test_bad_policy_files_are_refused(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(MlpPolicyError, match="not a readable policy file"):
        MlpPolicy.load(bad)
    with pytest.raises(MlpPolicyError, match="does not exist"):
        MlpPolicy.load(tmp_path / "missing.npz")
    plain = tmp_path / "plain.npz"
    np.savez(plain, W0=np.zeros((2, 2), np.float32))
    with pytest.raises(MlpPolicyError, match="no header"):
        MlpPolicy.load(plain)
    header = {"format": mlp_policy.FORMAT, "version": 1, "task": "shift", "algorithm": "PPO",
              "env_kwargs": {}, "activation": "tanh", "layers": [[9, 4], [4, 5]],
              "output": "argmax", "action_space": {"kind": "discrete", "n": 5},
              "observation_space": {"shape": [9]}, "obs_normalization": None}  # fmt: skip
    text = np.frombuffer(json.dumps(header).encode(), np.uint8)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, header=text, W0=np.zeros((4, 9), np.float32), b0=np.zeros(4, np.float32),
             W1=np.zeros((5, 3), np.float32), b1=np.zeros(5, np.float32))  # fmt: skip
    with pytest.raises(
        MlpPolicyError, match=r"array W1 has shape \(5, 3\); the header needs \(5, 4\)"
    ):
        MlpPolicy.load(wrong)
    good = tmp_path / "good.npz"
    np.savez(good, header=text, W0=np.zeros((4, 9), np.float32), b0=np.zeros(4, np.float32),
             W1=np.zeros((5, 4), np.float32), b1=np.arange(5, dtype=np.float32))  # fmt: skip
    policy = MlpPolicy.load(good)
    assert policy.predict(np.zeros(9, np.float32))[0] == 4  # the largest bias wins
    assert policy.predict(np.zeros((3, 9), np.float32))[0].tolist() == [4, 4, 4]
