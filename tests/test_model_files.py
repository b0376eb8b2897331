"""What a saved model was trained with is found (velogym.model_files) and
used: plain Stable-Baselines3 models with VecNormalize and sb3-contrib's
algorithms act as their own class does on the normalized observations; RL
Zoo's files are read safely; what is missing or unsupported is refused by
name. (RL Zoo runs themselves: tests/test_zoo.py.)"""

import json
from pathlib import Path

import numpy as np
import pytest
from model_checks import SCENARIO, predictor, same_actions, velogym_cli
from velogym import evaluation, model_files
from velogym.cli import main
from velogym.model_files import ModelOptions
from velogym.policies import PolicyLoadError, load_policy

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SCENARIO)
    return path


# ---------------------------------------------------------------------------
# RL Zoo's files


def test_rl_zoo_files_are_read_without_running_their_python_tags(tmp_path):
    folder = tmp_path / "run" / "velogym-Cadence-v1"
    folder.mkdir(parents=True)
    # As RL Zoo writes them (yaml.dump of an OrderedDict), with a tag that would run code.
    (folder / "config.yml").write_text(
        "!!python/object/apply:collections.OrderedDict\n"
        "- - - normalize\n    - false\n"
        f"  - - policy_kwargs\n    - !!python/object/apply:os.system ['touch {tmp_path}/pwned']\n"
    )
    (folder / "args.yml").write_text(
        "!!python/object/apply:collections.OrderedDict\n"
        "- - - algo\n    - tqc\n  - - env_kwargs\n    - action_mode: box\n"
    )
    (folder / "vecnormalize.pkl").write_bytes(b"not used: config.yml says normalize: false")
    files = model_files.find(tmp_path / "run" / "m.zip", "cadence")
    assert files.layout == "rl_zoo" and files.algorithm == "tqc" and files.vecnormalize is None
    assert files.vecnormalize_from.endswith("config.yml does not say normalize")  # as RL Zoo
    assert files.env_kwargs == {"action_mode": "box"} and not (tmp_path / "pwned").exists()
    (folder / "config.yml").write_text("frame_stack: 4\n")
    with pytest.raises(model_files.ModelFilesError, match="frame_stack"):
        model_files.find(tmp_path / "run" / "m.zip", "cadence")
    for bad in ("a: [1\n", "!!python/object/apply:collections.OrderedDict {args: [1]}\n",
                "!!python/object/apply:collections.OrderedDict\n- - - [x]\n    - 1\n"):  # fmt: skip
        (folder / "config.yml").write_text(bad)
        with pytest.raises(model_files.ModelFilesError, match=r"config.yml: not a readable RL Zoo "
                           r"file \([^\n]*line 1"):  # fmt: skip
            model_files.find(tmp_path / "run" / "m.zip", "cadence")


# ---------------------------------------------------------------------------
# plain Stable-Baselines3 and sb3-contrib, saved as .zip with VecNormalize


def _save(model, venv, folder, stats="vecnormalize.pkl"):
    folder.mkdir()
    model.save(folder / "model.zip")
    venv.save(folder / stats)
    return folder / "model.zip"


def _vecnormalize(task, **env_kwargs):
    from stable_baselines3.common.vec_env import VecNormalize
    from velogym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(f"velogym/{task.capitalize()}-v1", num_envs=2, **env_kwargs)
    return VecNormalize(venv, norm_reward=False)


def test_a_plain_sb3_model_is_evaluated_with_its_statistics(tmp_path, scenario, monkeypatch):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecNormalize

    venv = _vecnormalize("cadence")
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, device="cpu",
                    seed=0, policy_kwargs={"net_arch": [16]})  # fmt: skip
    model.learn(64)
    path = _save(model, venv, tmp_path / "plain", stats="stats.pkl")
    stats = path.parent / "stats.pkl"
    found = load_policy(str(path), "cadence")
    assert found.details["vecnormalize"] is False and found.details["layout"] == "sb3"
    assert "observations not normalized (no " in found.notes[0]

    out = tmp_path / "ev"
    result = velogym_cli("evaluate", "--task", "cadence", "--policy", str(path), "--vecnormalize",
                         str(stats), "--env-kwargs", '{"action_mode": "box", "reward": {}}',
                         "--scenario", str(scenario), "--reps", "20", "--quiet", "--out",
                         str(out), cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"observations normalized with {stats} (--vecnormalize)" in result.stdout
    evaluated = json.loads((out / "results.json").read_text())["config"]["policies"][0]
    assert evaluated["vecnormalize_file"] == str(stats) and evaluated["env_kwargs_set_aside"] == {
        "reward": {}}  # fmt: skip

    source = load_policy(str(path), "cadence", ModelOptions(str(stats)))
    vn = VecNormalize.load(str(stats), _vecnormalize("cadence").venv)
    vn.training = False
    assert same_actions(source, "cadence", predictor(sb3.PPO.load(path, device="cpu")),
                        vn.normalize_obs)  # fmt: skip

    # A Ray task of evaluate --ray loads the policy from names: the options made portable.
    monkeypatch.chdir(tmp_path)
    relative = ModelOptions("plain/stats.pkl", {"action_mode": "box"})
    ev = evaluation.evaluate("cadence", ["plain/model.zip"], scenario_file=str(scenario), reps=20,
                             options=relative)  # fmt: skip
    portable = ev.runs[0].policy.options.portable()
    assert portable.vecnormalize == str(stats)
    monkeypatch.chdir(ROOT)
    part = evaluation.episode_chunk("cadence", str(path), portable, ev.runs[0].policy.env_kwargs,
                                    [s for _, s in ev.episodes], [ev.scenarios[0].options] * 2)  # fmt: skip
    np.testing.assert_array_equal(part.stats["return"], ev.runs[0].stats["return"])

    # stress loads models the same way.
    result = velogym_cli("stress", "--task", "cadence", "--policy", str(path), "--vecnormalize",
                         str(stats), "--rides", "2", "--worst", "0", "--quiet", "--out",
                         str(tmp_path / "st"), cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"observations normalized with {stats} (--vecnormalize)" in result.stdout
    report = json.loads((tmp_path / "st" / "report.json").read_text())
    assert report["config"]["policy"]["vecnormalize_file"] == str(stats)
    result = velogym_cli("stress", "--task", "cadence", "--policy", "pid", "--env-kwargs",
                         '{"lookahead_m": [50]}', "--rides", "2", "--out", str(tmp_path / "st2"),
                         cwd=tmp_path)  # fmt: skip
    assert result.returncode == 2 and "apply to a Stable-Baselines3 model" in result.stderr


def _masker(env):
    from sb3_contrib.common.wrappers import ActionMasker

    return ActionMasker(env, lambda e: np.ones(e.action_space.n, dtype=bool))


CONTRIB = {
    "TQC": ("cadence", {}, {"learning_starts": 16, "batch_size": 16,
                            "policy_kwargs": {"net_arch": [16], "n_critics": 1}}),
    "RecurrentPPO": ("cadence", {}, {"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                     "policy_kwargs": {"net_arch": [16], "lstm_hidden_size": 8}}),
    "MaskablePPO": ("shift", {"action_mode": "native"},
                    {"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                     "policy_kwargs": {"net_arch": [16]}}),
}  # fmt: skip


@pytest.mark.parametrize("algo", list(CONTRIB))
def test_sb3_contrib_models_are_evaluated_with_their_own_class(tmp_path, algo):
    contrib = pytest.importorskip("sb3_contrib")
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    task, env_kwargs, hp = CONTRIB[algo]
    if algo == "MaskablePPO":  # it trains only where the env gives masks (all actions here)
        env_id = f"velogym/{task.capitalize()}-v1"
        venv = VecNormalize(DummyVecEnv([lambda: _masker(gym.make(env_id, **env_kwargs))] * 2),
                            norm_reward=False)  # fmt: skip
    else:
        venv = _vecnormalize(task, **env_kwargs)
    cls = getattr(contrib, algo)
    policy = "MlpLstmPolicy" if algo == "RecurrentPPO" else "MlpPolicy"
    model = cls(policy, venv, device="cpu", seed=0, **hp)
    model.learn(64)
    path = _save(model, venv, tmp_path / algo)
    source = load_policy(str(path), task)
    assert source.details["algorithm"] == algo and source.details["layout"] == "sb3"
    vn = VecNormalize.load(str(path.parent / "vecnormalize.pkl"), venv.venv)
    vn.training = False
    assert same_actions(source, task, predictor(cls.load(path, device="cpu")), vn.normalize_obs)


def test_an_algorithm_that_is_not_supported_is_refused_with_the_supported_ones(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    venv = _vecnormalize("cadence")
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, device="cpu",
                    policy_kwargs={"net_arch": [8]})  # fmt: skip
    path = _save(model, venv, tmp_path / "m")
    (path.parent / "velogym.json").write_text(json.dumps({"algorithm": "HER-DDPG"}))
    with pytest.raises(PolicyLoadError, match=r"'HER-DDPG'.*not supported; supported: PPO, .*"
                       r"\(stable-baselines3\); .*RecurrentPPO, TQC, TRPO \(sb3-contrib\)"):  # fmt: skip
        load_policy(str(path), "cadence")
    # velogym train's folder (or a checkpoint's) says it normalizes: statistics that are missing
    # are refused.
    meta = {"task": "cadence", "algorithm": "PPO", "backend": "sb3",
            "env_kwargs": {"action_mode": "box"}}  # fmt: skip
    for name in ("velogym.json", "checkpoint.json"):
        (path.parent / name).write_text(json.dumps(meta))
        source = load_policy(str(path), "cadence")
        assert source.details["layout"] == "velogym" and source.details["vecnormalize"] is True
        assert source.details["env_kwargs_from"] == f"in {path.parent / name}"
        (path.parent / name).unlink()
    (path.parent / "velogym.json").write_text(json.dumps(meta))
    (path.parent / "vecnormalize.pkl").unlink()
    code = main(["evaluate", "--task", "cadence", "--policy", str(path), "--out",
                 str(tmp_path / "ev")])  # fmt: skip
    assert code == 2
    with pytest.raises(PolicyLoadError, match=r"velogym.json names a backend trained with "
                       r"VecNormalize\), but .*vecnormalize.pkl does not exist"):  # fmt: skip
        load_policy(str(path), "cadence")
    with pytest.raises(PolicyLoadError, match="apply to a Stable-Baselines3 model"):
        load_policy("pid", "cadence", ModelOptions(env_kwargs={"lookahead_m": [50]}))
