"""RLlib: PPO on the native vector env (remote env runners, episodes, seeds),
ppo_config's task ids and defaults, velogym train --backend rllib (the folder,
--resume, the refusals), the exported numpy policy against the RLModule, and
the Tune example. One local Ray runtime for the session (conftest's
``ray_runtime``: loopback, two CPUs); tiny batches throughout."""

import csv
import hashlib
import importlib.util
import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("ray.rllib")
pytest.importorskip("torch")

import velogym
from velogym import rllib
from velogym.cli import main
from velogym.mlp_policy import MlpPolicy, MlpPolicyError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tune_sweep.py"
#: One tiny PPO iteration: 4 sub-envs x 50 steps, one epoch.
TINY = {"train_batch_size_per_learner": 200, "num_epochs": 1}


def snapshot(folder):
    """Every file under ``folder``: its bytes' hash and its mtime."""
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(),
                                         p.stat().st_mtime_ns)
            for p in sorted(Path(folder).rglob("*")) if p.is_file()}  # fmt: skip


def log_steps(out):
    with (out / "log.csv").open() as f:
        return [int(r["steps"]) for r in csv.DictReader(f)]


def test_ppo_trains_on_the_native_vector_env_of_a_remote_env_runner(ray_runtime):
    def view(runner):
        """What a remote env runner holds (run inside it; a local function, pickled by value)."""
        env = runner.env.unwrapped
        return {"velogym": isinstance(env, velogym.VectorEnv), "class": type(env).__name__,
                "num_envs": env.num_envs, "seed": runner._seed,
                "horizon": json.loads(env.config_json)["episode"]["max_episode_steps"]}  # fmt: skip

    # A bare id: remote env runners never import velogym, ppo_config adds the module prefix.
    config = rllib.ppo_config("velogym/Ride-v1", env_runners=1, envs_per_runner=4, seed=7,
                              env_kwargs={"episode": {"max_episode_steps": 100}},
                              hyperparameters=TINY)  # fmt: skip
    algo = config.build_algo()
    try:
        results = [algo.train()["env_runners"] for _ in range(2)]
        views = algo.env_runner_group.foreach_env_runner(view, local_env_runner=False)
    finally:
        algo.stop()
    # velogym's own batch, the 100-step horizon in the core (not the spec's 6000), and the
    # sub-envs of runner 1 seeded 7 + 1 * 4 + i: clear of another runner's seeds.
    assert views == [{"velogym": True, "class": "RideVectorEnv", "num_envs": 4, "seed": 11,
                      "horizon": 100}]  # fmt: skip
    assert [r["num_env_steps_sampled_lifetime"] for r in results] == [200, 400]
    # Every sub-env reached the 100-step horizon in the second iteration (or stalled sooner).
    counts = [r.get(rllib.EPISODE_COUNT, 0) for r in results]
    assert counts[1] >= 4 and sum(counts) == results[1]["num_episodes_lifetime"]
    assert results[1]["episode_len_mean"] <= 100
    total = sum(r.get(rllib.EPISODE_RETURN_SUM, 0.0) for r in results)
    assert total / sum(counts) == pytest.approx(results[1]["episode_return_mean"], rel=1e-9)


def test_ppo_config_takes_the_three_spellings_of_a_task_and_refuses_others():
    for task in ("shift", "velogym/Shift-v1", "velogym:velogym/Shift-v1"):
        config = rllib.ppo_config(task, env_runners=2, envs_per_runner=8)
        assert config.env == "velogym:velogym/Shift-v1"
        assert config.gym_env_vectorize_mode == "vector_entry_point"
        assert config.env_config == {"infos": "lean", "action_mode": "native", "normalize": True,
                                     "threads": 1}  # fmt: skip
    for task in ("shift", "velogym/Shift-v2", "velogym:velogym/Shift-v2"):
        config2 = rllib.ppo_config(task, version=2 if task == "shift" else None)
        assert config2.env == "velogym:velogym/Shift-v2"
    with pytest.raises(rllib.RLlibError, match="is version 2, version = 1"):
        rllib.ppo_config("velogym/Shift-v2", version=1)
    allowed = "velogym/Ride-v1, velogym:velogym/Ride-v1, velogym/Ride-v2, velogym:velogym/Ride-v2"
    for bad in ("Ride-v1", "velogym/Ride-v9", "velogym:Ride-v1", "unicycle", None):
        with pytest.raises(rllib.RLlibError, match=allowed):
            rllib.ppo_config(bad)
    # velogym train's PPO under RLlib's names: 256 steps per sub-env per iteration.
    c = config
    assert (c.gamma, c.lambda_, c.lr, c.clip_param, c.entropy_coeff, c.num_epochs) == (
        0.995, 0.95, 3e-4, 0.2, 0.001, 10)  # fmt: skip
    assert (c.train_batch_size_per_learner, c.minibatch_size, c.rollout_fragment_length) == (
        2 * 8 * 256, 1024, 256)  # fmt: skip
    assert (c.use_kl_loss, c.vf_clip_param, c.grad_clip, c.vf_loss_coeff) == (False, None, 0.5, 0.5)
    assert c.model_config["fcnet_hiddens"] == [64, 64]
    assert c.model_config["fcnet_activation"] == "tanh"
    assert rllib.ppo_config("ride").env_config["action_mode"] == "multi_discrete"
    assert rllib.ppo_config("cadence").env_config["action_mode"] == "box"
    # The horizon in both forms, "sync" without the native batch's threads.
    sync = rllib.ppo_config("ride", vectorize_mode="sync", env_kwargs={"max_episode_steps": 80})
    assert sync.env_config == {"infos": "lean", "action_mode": "multi_discrete",
                               "normalize": True, "max_episode_steps": 80,
                               "episode": {"max_episode_steps": 80}}  # fmt: skip
    with pytest.raises(rllib.RLlibError, match="disagree"):
        rllib.ppo_config("ride", env_kwargs={"max_episode_steps": 80,
                                             "episode": {"max_episode_steps": 90}})  # fmt: skip
    with pytest.raises(rllib.RLlibError, match="unknown field `lookahead`"):
        rllib.ppo_config("ride", env_kwargs={"lookahead": [50]})
    with pytest.raises(rllib.RLlibError, match="vectorize_mode = 'async' is not one of"):
        rllib.ppo_config("ride", vectorize_mode="async")
    with pytest.raises(rllib.RLlibError, match="n_steps: not a hyperparameter"):
        rllib.ppo_config("ride", hyperparameters={"n_steps": 128})
    with pytest.raises(rllib.RLlibError, match=r"envs_per_runner = 0 is outside"):
        rllib.ppo_config("ride", envs_per_runner=0)


def _recorded_observations(policy, task, env_kwargs, steps=60):
    """Observations of 4 rides driven by the exported policy."""
    vec = gym.make_vec(f"velogym/{task.capitalize()}-v1", num_envs=4, **env_kwargs)
    obs, _ = vec.reset(seed=3)
    seen = []
    for _ in range(steps):
        seen.append(obs)
        obs, *_ = vec.step(policy.predict(obs)[0])
    vec.close()
    return np.concatenate(seen)


@pytest.mark.parametrize("task", ["cadence", "shift", "ride"])
def test_the_exported_policy_acts_as_the_rlmodule(ray_runtime, task, tmp_path):
    hp = {**TINY, "lr": 0.01}  # one large update, so that the weights are not the initial ones
    algo = rllib.ppo_config(task, env_runners=0, envs_per_runner=4, hyperparameters=hp).build_algo()
    try:
        algo.train()
        path = rllib.export(algo, tmp_path / "policy.npz", task=task, num_timesteps=200)
        policy = MlpPolicy.load(path)
        obs = _recorded_observations(policy, task, policy.env_kwargs)
        theirs = rllib.deterministic_actions(algo, obs)
    finally:
        algo.stop()
    assert policy.env_kwargs == {"action_mode": algo.config.env_config["action_mode"],
                                 "normalize": True}  # fmt: skip
    assert policy.header["obs_normalization"] is None and policy.header["trainer"] == "rllib"
    mine = policy.predict(obs)[0]
    assert mine.shape == theirs.shape
    if task == "cadence":
        assert np.abs(mine - theirs).max() <= 1e-6
        assert np.ptp(mine) > 1e-3  # the actions vary: the comparison says something
    else:
        assert np.array_equal(mine, theirs)
        assert len(np.unique(mine, axis=0)) > 1


def test_the_exporter_refuses_a_module_it_cannot_reproduce():
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    config = rllib.ppo_config("shift", env_runners=0, envs_per_runner=1)
    config.rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[8], fcnet_use_layernorm=True))
    env = gym.make("velogym/Shift-v1", normalize=True)
    spec = config.get_default_rl_module_spec()
    spec.observation_space, spec.action_space = env.observation_space, env.action_space
    spec.model_config = config.model_config
    with pytest.raises(MlpPolicyError, match="LayerNorm"):
        rllib.to_mlp_policy(spec.build(), task="shift")


def _train(out, *extra, steps=512, task="cadence"):
    return main(["train", "--task", task, "--algo", "ppo", "--backend", "rllib", "--steps",
                 str(steps), "--eval-every", "256", "--out", str(out), "--quiet", *extra])  # fmt: skip


def test_train_backend_rllib_writes_the_folder_and_resume_continues(ray_runtime, tmp_path, capsys):
    out = tmp_path / "run"
    fast = ["--env-runners", "0", "--envs-per-runner", "4", "--set", "rollout_fragment_length=64",
            "--set", "num_epochs=1", "--env-kwargs", '{"max_episode_steps": 150}']  # fmt: skip
    assert _train(out, *fast) == 0
    printed = capsys.readouterr().out
    assert "fuzzy-force" in printed and "model.zip" not in printed
    assert sorted(p.name for p in out.iterdir()) == [
        "checkpoints", "evaluate", "learning_curve.png", "log.csv", "policy.npz", "velogym.json"]  # fmt: skip
    meta = json.loads((out / "velogym.json").read_text())
    assert {k: meta[k] for k in ("task", "algorithm", "backend", "steps", "envs", "env_runners",
                                 "envs_per_runner", "env_kwargs")} == {
        "task": "cadence", "algorithm": "PPO", "backend": "rllib", "steps": 512, "envs": 4,
        "env_runners": 0, "envs_per_runner": 4,
        "env_kwargs": {"action_mode": "box", "normalize": True, "max_episode_steps": 150}}  # fmt: skip
    assert meta["hyperparameters"]["train_batch_size_per_learner"] == 256
    assert [p.name for p in sorted((out / "checkpoints").iterdir())] == [
        "step-000000000000", "step-000000000256", "step-000000000512"]  # fmt: skip
    last = out / "checkpoints" / "step-000000000512"
    ckpt = json.loads((last / "checkpoint.json").read_text())
    assert ckpt["backend"] == "rllib" and ckpt["steps"] == 512 and ckpt["log_rows"] == 3
    assert (last / "rllib" / "rllib_checkpoint.json").is_file()
    assert log_steps(out) == [0, 256, 512]
    results = json.loads((out / "evaluate" / "results.json").read_text())
    assert [p["name"] for p in results["config"]["policies"]] == [
        str(out / "policy.npz"), "fuzzy-force", "constant"]  # fmt: skip
    assert ray_runtime.is_initialized()  # the caller's runtime was used, not shut down

    # Refusals (exit 2): nothing in the folder changes.
    before = snapshot(out)
    resume = ["--resume", "--steps", "1024"]
    assert main(["train", "--task", "cadence", "--algo", "ppo", "--out", str(out), *resume,
                 "--quiet"]) == 2  # fmt: skip
    assert "--backend rllib, not sb3; give --backend rllib" in capsys.readouterr().err
    assert _train(out, *resume, task="shift") == 2
    assert "task 'cadence'" in capsys.readouterr().err
    assert _train(out, *resume, "--env-runners", "1") == 2
    assert "--env-runners 1 (the checkpoint: 0)" in capsys.readouterr().err
    assert main(["train", "--task", "cadence", "--algo", "sac", "--backend", "rllib", "--out",
                 str(out), *resume]) == 2  # fmt: skip
    assert "trains PPO only" in capsys.readouterr().err
    assert snapshot(out) == before

    # An SB3 run's folder (its checkpoints name no backend) is refused too.
    sb3 = tmp_path / "sb3"
    (sb3 / "checkpoints").mkdir(parents=True)
    step = sb3 / "checkpoints" / "step-000000000512"
    shutil.copytree(last, step)
    shutil.rmtree(step / "rllib")
    (step / "model.zip").write_bytes(b"PK")
    (step / "vecnormalize.pkl").write_bytes(b"")
    doc = json.loads((step / "checkpoint.json").read_text())
    del doc["backend"]
    (step / "checkpoint.json").write_text(json.dumps(doc))
    assert _train(sb3, *resume) == 2
    assert "--backend sb3, not rllib" in capsys.readouterr().err

    # A corrupt latest checkpoint is refused, naming it; nothing changes.
    for damage in ("checkpoint.json", "rllib/learner_group/state.pkl"):
        copy = tmp_path / f"corrupt-{damage.replace('/', '-')}"
        shutil.copytree(out, copy)
        (copy / "checkpoints" / "step-000000000512" / damage).write_bytes(b"garbage")
        before = snapshot(copy)
        assert _train(copy, *resume) == 2
        err = capsys.readouterr().err
        assert "step-000000000512 is corrupt" in err and damage.partition("/")[0] in err, err
        assert snapshot(copy) == before

    # Resume: the step count goes on to --steps, the log is appended to.
    log_before = (out / "log.csv").read_bytes()
    assert _train(out, *resume) == 0
    capsys.readouterr()
    assert (out / "log.csv").read_bytes().startswith(log_before)
    assert log_steps(out) == [0, 256, 512, 768, 1024]
    ckpt = json.loads((out / "checkpoints" / "step-000000001024" / "checkpoint.json").read_text())
    assert ckpt["resumes"] == 1 and ckpt["steps"] == 1024 and ckpt["log_rows"] == 5
    assert json.loads((out / "velogym.json").read_text())["steps"] == 1024
    assert MlpPolicy.load(out / "policy.npz").header["num_timesteps"] == 1024


def test_train_backend_rllib_as_the_readme_runs_it(ray_runtime, tmp_path, monkeypatch, capsys):
    """The task's own 6000-step episodes, so that no episode ends in an iteration
    (RLlib's episode metrics are NaN then), and a relative --out (RLlib takes
    absolute paths only)."""
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--task", "ride", "--algo", "ppo", "--backend", "rllib", "--steps",
                 "8192", "--eval-every", "4096", "--out", "run", "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    with (tmp_path / "run" / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    steps = [int(r["steps"]) for r in rows]  # RLlib samples a few steps beyond each batch
    assert len(steps) == 3 and steps[0] == 0 and 4096 <= steps[1] < 8192 <= steps[2] < 8500
    assert all(int(r["train_episodes"]) >= 0 for r in rows)  # iterations with no ended episode
    meta = json.loads((tmp_path / "run" / "velogym.json").read_text())
    assert "max_episode_steps" not in meta["env_kwargs"] and meta["envs_per_runner"] == 16
    for ckpt in (tmp_path / "run" / "checkpoints").iterdir():
        assert MlpPolicy.load(ckpt / "policy.npz").header["num_timesteps"] == int(ckpt.name[5:])
    assert (tmp_path / "run" / "evaluate" / "results.json").is_file()


def test_a_sweep_on_ray_writes_the_local_sweep(ray_runtime, tmp_path, capsys):
    """--seeds 2 --ray: each seed a Ray task; the folders, logs (but for the
    wall-clock times) and chosen checkpoints are the local run's."""
    tiny = ["--task", "shift", "--algo", "ppo", "--steps", "512", "--eval-every", "256",
            "--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1", "--env-kwargs",
            '{"max_episode_steps": 150}', "--seeds", "2", "--quiet"]  # fmt: skip
    assert main(["train", *tiny, "--out", str(tmp_path / "local")]) == 0
    assert main(["train", *tiny, "--ray", "--out", str(tmp_path / "ray")]) == 0
    capsys.readouterr()
    assert ray_runtime.is_initialized()

    def content(folder):
        files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
        logs = {}
        for seed in (0, 1):
            with (folder / f"seed-{seed}" / "log.csv").open() as f:
                logs[seed] = [{k: v for k, v in r.items() if k != "wall_s"}
                              for r in csv.DictReader(f)]  # fmt: skip
        summary = json.loads((folder / "summary.json").read_text())
        chosen = [s["selected_step"] for s in summary["per_seed"]]
        return files, logs, chosen

    assert content(tmp_path / "ray") == content(tmp_path / "local")


def test_ray_address_is_an_option_of_the_rllib_backend(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--task", "shift", "--algo", "ppo", "--ray", "127.0.0.1:9", "--out",
                 str(out)]) == 2  # fmt: skip
    assert (
        "--ray with --backend sb3 trains the seeds of --seeds as Ray tasks"
        in capsys.readouterr().err
    )
    assert not out.exists()


def test_train_on_an_unreachable_cluster_is_refused(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "run"
    args = ["train", "--task", "shift", "--algo", "ppo", "--backend", "rllib", "--ray",
            "127.0.0.1:9", "--out", str(out)]  # fmt: skip
    script = f"import sys; from velogym.cli import main; sys.exit(main({args!r}))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "127.0.0.1:9: no Ray head node answers there" in done.stderr
    assert "Traceback" not in done.stderr and not out.exists()


def test_train_backend_rllib_without_ray_says_how_to_install(tmp_path):
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(f"""
        import sys
        sys.modules["ray"] = None   # as if it were not installed
        from velogym.cli import main
        print("train", main(["train", "--task", "ride", "--algo", "ppo", "--backend", "rllib",
                             "--out", {str(tmp_path / "run")!r}]))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert "train 2" in done.stdout, done.stderr
    assert "pip install 'velogym[ray]'" in done.stderr
    assert not (tmp_path / "run").exists()


def test_the_tune_example_runs_a_grid_and_names_the_best_trial(ray_runtime, tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("tune_sweep", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    code = example.main(["--task", "cadence", "--lr", "1e-3", "3e-4", "--entropy", "0.001",
                         "--iterations", "2", "--train-batch", "200", "--env-runners", "0",
                         "--envs-per-runner", "4", "--max-episode-steps", "50",
                         "--storage", str(tmp_path), "--name", "grid"])  # fmt: skip
    printed = capsys.readouterr().out
    assert code == 0, printed
    lines = printed.splitlines()
    start = next(k for k, line in enumerate(lines) if line.split()[:2] == ["lr", "entropy"])
    rows = [line.split() for line in lines[start + 1 : start + 3]]
    assert sorted(float(r[0]) for r in rows) == [3e-4, 1e-3]
    # Both trials ran their 2 iterations, in which 50-step episodes ended.
    assert all(r[1] == "0.001" and r[2] == "2" and np.isfinite(float(r[3])) for r in rows)
    best = lines[start + 3]
    top = max(float(r[3]) for r in rows)
    assert any(best.startswith(f"best: lr {float(r[0]):g}, entropy_coeff 0.001:")
               for r in rows if float(r[3]) == top), best  # fmt: skip
    assert len([p for p in (tmp_path / "grid").iterdir() if p.name.startswith("PPO_")]) == 2


def test_bench_sampling_measures_both_vectorize_modes(ray_runtime):
    rows = rllib.bench_sampling("cadence", env_runners=(0,), envs_per_runner=4, seconds=0.2)
    assert [(r["mode"], r["env_runners"], r["envs_per_runner"]) for r in rows] == [
        ("vector_entry_point", 0, 4), ("sync", 0, 4)]  # fmt: skip
    for r in rows:
        # At least one timed round of 4 sub-envs x 256 steps (the PPO default) after the warm-up.
        assert r["steps"] >= 1024
        assert r["steps_per_s"] == pytest.approx(r["steps"] / r["seconds"])
    assert ray_runtime.is_initialized()
