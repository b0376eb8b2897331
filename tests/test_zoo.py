"""RL Zoo: velogym's shipped hyperparameter files are what velogym train
uses (tools/zoo_hyperparams.py --check), rl_zoo3 trains from them, and
velogym evaluate of its output acts as RL Zoo's own loaded model with its
VecNormalize does (rl_zoo3's loaders give the reference)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from model_checks import SCENARIO, predictor, same_actions, velogym_cli
from velogym import train, zoo
from velogym.model_files import ModelOptions
from velogym.policies import PolicyLoadError, load_policy

ROOT = Path(__file__).resolve().parent.parent
TOOL = ROOT / "tools" / "zoo_hyperparams.py"


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SCENARIO)
    return path


# ---------------------------------------------------------------------------
# the shipped hyperparameter files


def test_the_shipped_files_are_what_the_tool_generates_from_velogym_train():
    result = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True,
                            text=True, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    yaml = pytest.importorskip("yaml")
    ppo = yaml.safe_load(zoo.path("ppo").read_text())
    ride = ppo["velogym/Ride-v1"]
    assert ride["env_kwargs"] == {"action_mode": "multi_discrete"}
    assert ride["n_envs"] == train.DEFAULT_ENVS["ppo"] and ride["n_timesteps"] == 1_000_000
    for key in ("n_steps", "batch_size", "n_epochs", "gamma", "ent_coef"):
        assert ride[key] == train.PPO_DEFAULTS[key], key
    assert ride["normalize"] == {"norm_obs": True, "norm_reward": True}
    sac = yaml.safe_load(zoo.path("sac").read_text())
    assert sac["velogym/Ride-v1"]["env_kwargs"] == {"action_mode": "box"}
    assert sac["velogym/Shift-v1"]["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert sac["velogym/Cadence-v1"]["learning_starts"] == train.SAC_DEFAULTS["learning_starts"]


def test_a_file_drifting_from_velogym_train_fails_the_check(monkeypatch, tmp_path, capsys):
    sys.path.insert(0, str(TOOL.parent))
    try:
        import zoo_hyperparams
    finally:
        sys.path.remove(str(TOOL.parent))
    drifted = tmp_path / "ppo.yml"
    text = zoo.path("ppo").read_text()
    assert "n_epochs: 2\n" in text
    drifted.write_text(text.replace("n_epochs: 2\n", "n_epochs: 3\n"))
    shipped = zoo.path
    monkeypatch.setattr(zoo, "path", lambda algo: drifted if algo == "ppo" else shipped(algo))
    assert zoo_hyperparams.main(["--check"]) == 1
    assert str(drifted) in capsys.readouterr().err


# ---------------------------------------------------------------------------
# RL Zoo: trained from the shipped file, evaluated with its normalization


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory):
    """``python -m rl_zoo3.train`` of Ride-v1 (PPO) from the shipped file, a
    few hundred steps on 2 envs (the file's sizes overridden on the command line)."""
    pytest.importorskip("rl_zoo3")
    logs = tmp_path_factory.mktemp("zoo") / "logs"
    result = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "velogym/Ride-v1",
         "--gym-packages", "velogym", "--conf-file", str(zoo.path("ppo")), "-f", str(logs),
         "-n", "256", "--hyperparams", "n_envs:2", "n_steps:64", "batch_size:64",
         "--eval-freq", "-1", "--seed", "0", "--num-threads", "1", "--vec-env", "dummy"],
        capture_output=True, text=True, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    run = logs / "ppo" / "velogym-Ride-v1_1"
    return run / "velogym-Ride-v1.zip", run / "velogym-Ride-v1"


def rl_zoo_reference(model_zip, stats_dir):
    """The model and its VecNormalize as RL Zoo's enjoy loads them (its own functions)."""
    from rl_zoo3.utils import ALGOS, create_test_env, get_saved_hyperparams

    hyperparams, stats_path = get_saved_hyperparams(str(stats_dir), test_mode=True)
    env_kwargs = hyperparams.pop("env_kwargs", {})
    env = create_test_env("velogym/Ride-v1", n_envs=1, stats_path=stats_path, seed=0,
                          should_render=False, hyperparams=hyperparams,
                          env_kwargs=env_kwargs)  # fmt: skip
    return ALGOS["ppo"].load(model_zip, device="cpu"), env, env_kwargs


def test_rl_zoo_models_are_evaluated_with_their_normalization(zoo_run, tmp_path, scenario):
    model_zip, stats_dir = zoo_run
    assert (stats_dir / "vecnormalize.pkl").is_file()
    model, env, env_kwargs = rl_zoo_reference(model_zip, stats_dir)
    assert env_kwargs == {"action_mode": "multi_discrete"}
    source = load_policy(str(model_zip), "ride")
    assert source.details["layout"] == "rl_zoo"
    assert source.details["vecnormalize_file"] == str(stats_dir / "vecnormalize.pkl")
    assert source.env_kwargs == env_kwargs
    assert same_actions(source, "ride", predictor(model), env.normalize_obs)
    env.close()

    out = tmp_path / "ev"
    result = velogym_cli("evaluate", "--task", "ride", "--policy", str(model_zip), "--scenario",
                         str(scenario), "--reps", "20", "--quiet", "--out", str(out),
                         cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"observations normalized with {stats_dir / 'vecnormalize.pkl'}" in result.stdout
    evaluated = json.loads((out / "results.json").read_text())["config"]["policies"][0]
    assert evaluated["layout"] == "rl_zoo" and evaluated["algorithm"] == "PPO"
    assert evaluated["vecnormalize"] is True  # was false: raw observations for a normalized model
    assert evaluated["vecnormalize_file"] == str(stats_dir / "vecnormalize.pkl")
    assert evaluated["env_kwargs"] == {"action_mode": "multi_discrete"}


def test_rl_zoo_statistics_that_are_missing_are_refused_by_name(zoo_run, tmp_path, scenario):
    model_zip, stats_dir = zoo_run
    copy = tmp_path / "velogym-Ride-v1_1"
    (copy / stats_dir.name).mkdir(parents=True)
    (copy / model_zip.name).write_bytes(model_zip.read_bytes())
    for name in ("config.yml", "args.yml"):
        (copy / stats_dir.name / name).write_text((stats_dir / name).read_text())
    model = copy / model_zip.name
    missing = copy / stats_dir.name / "vecnormalize.pkl"
    out = tmp_path / "ev"
    result = velogym_cli("evaluate", "--task", "ride", "--policy", str(model), "--scenario",
                         str(scenario), "--quiet", "--out", str(out), cwd=tmp_path)  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert (
        f"{missing} does not exist" in result.stderr
        and "config.yml says normalize" in result.stderr
    )
    assert "Traceback" not in result.stderr and not out.exists()
    # Named explicitly, the statistics are used; and a model of another task is refused.
    source = load_policy(str(model), "ride", ModelOptions(str(stats_dir / "vecnormalize.pkl")))
    assert source.details["vecnormalize_from"] == "--vecnormalize"
    with pytest.raises(PolicyLoadError, match="RL Zoo folder of velogym-Ride-v1, not of "
                       "velogym-Cadence-v1"):  # fmt: skip
        load_policy(str(model), "cadence")
