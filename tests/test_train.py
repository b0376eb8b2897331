"""velogym train: the documented files, --resume (the step count and the log
go on), the refusals (exit 2, nothing changed), Ctrl-C, the exported policy
under velogym evaluate, and velogym without Stable-Baselines3."""

import csv
import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from processes import interrupt_when
from velogym.cli import main

SCENARIO = """
name = "short-hill"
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
points = [[0, 10.0], [150, 10.0], [250, 14.0], [400, 14.0]]
"""

# Small and quick: 4 envs, 32-step rollouts, one epoch, 150-step episodes.
FAST = ["--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1",
        "--env-kwargs", '{"max_episode_steps": 150}', "--quiet"]  # fmt: skip


def train(out, *extra, task="cadence", algo="ppo", steps=1024, fast=True):
    args = ["train", "--task", task, "--algo", algo, "--steps", str(steps), "--eval-every", "512",
            "--out", str(out), *extra]  # fmt: skip
    return main(args + (FAST if fast else ["--quiet"]))


def snapshot(folder):
    """Every file under ``folder``: its bytes' hash and its mtime."""
    out = {}
    for p in sorted(Path(folder).rglob("*")):
        if p.is_file():
            out[str(p.relative_to(folder))] = (hashlib.sha256(p.read_bytes()).hexdigest(),
                                               p.stat().st_mtime_ns)  # fmt: skip
    return out


def log_rows(out):
    with (out / "log.csv").open() as f:
        return list(csv.DictReader(f))


def test_train_reward_is_for_training_only(tmp_path, capsys):
    """--reward changes the training env's reward; validation, the final evaluation and the
    exported policy keep the task's, and a resume with another --reward is refused."""
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    assert train(out, "--reward", '{"force_cost": 0.5}', steps=512) == 0
    capsys.readouterr()
    meta = json.loads((out / "velogym.json").read_text())
    assert meta["train_reward"] == {"force_cost": 0.5}
    assert "reward" not in meta["env_kwargs"]
    ckpt = json.loads((out / "checkpoints" / "step-000000000512" / "checkpoint.json").read_text())
    assert ckpt["train_reward"] == {"force_cost": 0.5}
    from velogym.mlp_policy import MlpPolicy

    assert "reward" not in MlpPolicy.load(out / "policy.npz").env_kwargs
    results = json.loads((out / "evaluate" / "results.json").read_text())
    assert "reward" not in results["config"]["policies"][0]["env_kwargs"]
    before = snapshot(out)
    assert train(out, "--resume", "--reward", '{"force_cost": 0.4}', steps=1024) == 2
    assert '--reward {"force_cost": 0.4} (the checkpoint: {"force_cost": 0.5})' in (
        capsys.readouterr().err
    )
    assert snapshot(out) == before
    other = tmp_path / "other"
    assert main(["train", "--task", "cadence", "--algo", "ppo", "--out", str(other), "--quiet",
                 "--env-kwargs", '{"reward": {"shift_cost": 0.3}}']) == 2  # fmt: skip
    assert "--reward" in capsys.readouterr().err
    assert main(["train", "--task", "cadence", "--algo", "ppo", "--out", str(other), "--quiet",
                 "--reward", '{"force_cost": 7}']) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "force_cost" in err and "7" in err
    assert not other.exists() or not any(other.iterdir())


def test_reward_until_switches_the_training_reward_to_the_tasks_own(tmp_path, capsys):
    """--reward-until N trains on --reward up to env-step N, then on the task's own reward:
    the switch is noted once, at the first rollout from N on, and recorded; the training
    episodes' returns after it are the task's; a resume with another N, an N without
    --reward or beyond --steps, and the RLlib backend are refused, writing nothing."""
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    # Shifts cost almost nothing until step 1024 (rollouts of 4 x 32 = 128 steps).
    cheap = '{"shift_cost": 0.0, "shift_recency_cost": 0, "reversal_cost": 0}'
    loud = [a for a in FAST if a != "--quiet"]
    assert main(["train", "--task", "shift", "--task-version", "3", "--algo", "ppo", "--steps",
                 "2048", "--eval-every", "512", "--out", str(out), "--reward", cheap,
                 "--reward-until", "1024", *loud]) == 0  # fmt: skip
    captured = capsys.readouterr()
    notes = [
        line for line in (captured.out + captured.err).splitlines() if "--reward-until" in line
    ]
    assert notes == ["step 1,024: training on the task's own reward from here on "
                     "(--reward-until 1024)"]  # fmt: skip
    meta = json.loads((out / "velogym.json").read_text())
    assert (meta["train_reward"], meta["train_reward_until"]) == (json.loads(cheap), 1024)
    ckpt = json.loads((out / "checkpoints" / "step-000000002048" / "checkpoint.json").read_text())
    assert ckpt["train_reward_until"] == 1024
    before = snapshot(out)
    assert train(out, "--resume", "--reward-until", "512", task="shift", steps=4096) == 2
    assert "--reward-until 512 (the checkpoint: 1024)" in capsys.readouterr().err
    assert snapshot(out) == before
    # A resume past the switch trains on the task's reward from its first rollout.
    assert main(["train", "--task", "shift", "--algo", "ppo", "--steps", "2560", "--eval-every",
                 "512", "--out", str(out), "--resume", *loud]) == 0  # fmt: skip
    captured = capsys.readouterr()
    notes = [
        line for line in (captured.out + captured.err).splitlines() if "--reward-until" in line
    ]
    assert notes == ["step 2,048: training on the task's own reward from here on "
                     "(--reward-until 1024)"]  # fmt: skip
    other = tmp_path / "other"
    for extra, says in ((["--reward-until", "512"], "give the reward to train with"),
                        (["--reward", cheap, "--reward-until", "4096"], "[1, --steps = 2048]"),
                        (["--reward", cheap, "--reward-until", "0"], "[1, --steps = 2048]")):  # fmt: skip
        assert train(other, *extra, task="shift", steps=2048) == 2
        assert says in capsys.readouterr().err
    assert main(["train", "--task", "shift", "--algo", "ppo", "--backend", "rllib", "--quiet",
                 "--out", str(other), "--reward", cheap, "--reward-until", "512"]) == 2  # fmt: skip
    assert "only the sb3 and sbx backends" in capsys.readouterr().err
    assert not other.exists() or not any(other.iterdir())


def test_the_sb3_batch_switches_its_reward_mid_episode():
    """``VelogymSB3VecEnv.set_reward``: the ride goes on, and the steps after the switch earn
    what a batch on the new reward earns; a bad field is refused and changes nothing."""
    pytest.importorskip("stable_baselines3")
    import velogym
    from velogym.sb3 import make_sb3_vec_env

    cheap = {"shift_cost": 0.0, "shift_recency_cost": 0.0, "reversal_cost": 0.0}
    switched = make_sb3_vec_env("velogym/Shift-v3", num_envs=3, reward=cheap)
    task = make_sb3_vec_env("velogym/Shift-v3", num_envs=3)
    for venv in (switched, task):
        venv.seed(5)
        venv.reset()
    shifts = np.array([[4, 2, 0], [2, 2, 2], [0, 4, 2]] * 20)
    with pytest.raises(velogym.EnvError, match="shift_cost"):
        switched.set_reward({"shift_cost": -1})
    for k, actions in enumerate(shifts):
        if k == 30:
            switched.set_reward(None)
        (o1, r1, *_), (o2, r2, *_) = (v.step(actions) for v in (switched, task))
        np.testing.assert_array_equal(o1, o2)
        if k >= 30:
            np.testing.assert_array_equal(r1, r2)
        elif np.any(actions != 2):
            assert np.any(r1 > r2), "before the switch shifts cost nothing"


def test_train_profile_randomizes_the_training_envs_only(tmp_path, capsys, monkeypatch):
    """--profile harsh gives the training envs the stress distributions; validation, the
    final evaluation and the exported policy keep the env's own, and a resume with another
    profile is refused."""
    pytest.importorskip("stable_baselines3")
    import velogym.sb3
    from velogym import _core
    from velogym.mlp_policy import MlpPolicy

    built = []
    real = velogym.sb3.make_sb3_vec_env

    def spy(*args, **kwargs):
        built.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(velogym.sb3, "make_sb3_vec_env", spy)
    out = tmp_path / "run"
    assert train(out, "--profile", "harsh", task="shift", steps=512) == 0
    capsys.readouterr()
    harsh = json.loads(_core.randomization_profile("harsh"))
    assert harsh != json.loads(_core.randomization_profile("default"))
    assert built and built[0]["randomization"] == harsh
    meta = json.loads((out / "velogym.json").read_text())
    assert meta["train_profile"] == "harsh" and "randomization" not in meta["env_kwargs"]
    assert "randomization" not in MlpPolicy.load(out / "policy.npz").env_kwargs
    before = snapshot(out)
    assert train(out, "--resume", "--profile", "default", task="shift", steps=1024) == 2
    assert "--profile default (the checkpoint: harsh)" in capsys.readouterr().err
    assert snapshot(out) == before
    built.clear()
    assert train(tmp_path / "plain", task="shift", steps=512) == 0
    assert "randomization" not in built[0]
    assert json.loads((tmp_path / "plain" / "velogym.json").read_text())["train_profile"] == (
        "default"
    )
    for bad, says in (("--profile", "gentle"), ("--env-kwargs", '{"randomization": {}}')):
        other = tmp_path / f"bad{bad}"
        assert main(["train", "--task", "shift", "--algo", "ppo", bad, says, "--out", str(other),
                     "--quiet"]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert ("gentle" in err) if bad == "--profile" else ("--profile" in err), err
        assert not other.exists() or not any(other.iterdir())


def test_train_writes_its_files_and_resume_continues(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    assert train(out) == 0
    printed = capsys.readouterr().out
    assert "fuzzy-force" in printed and "constant" in printed and "model.zip" in printed
    for name in ("model.zip", "vecnormalize.pkl", "velogym.json", "policy.npz", "log.csv",
                 "learning_curve.png", "checkpoints", "evaluate"):  # fmt: skip
        assert (out / name).exists(), name
    meta = json.loads((out / "velogym.json").read_text())
    assert {k: meta[k] for k in ("task", "algorithm", "steps", "seed")} == {
        "task": "cadence", "algorithm": "PPO", "steps": 1024, "seed": 0}  # fmt: skip
    assert meta["env_kwargs"] == {"action_mode": "box", "max_episode_steps": 150}
    assert sorted(p.name for p in (out / "evaluate").iterdir()) == [
        "cadence_error.png",
        "episodes.csv",
        "example_ride.png",
        "pareto.png",
        "results.json",
    ]
    results = json.loads((out / "evaluate" / "results.json").read_text())
    names = [p["name"] for p in results["config"]["policies"]]
    assert names == [str(out / "model.zip"), "fuzzy-force", "constant"]
    # The final comparison ran on the suite's test seeds; validation on its own seeds.
    seeds = {s for scen in results["config"]["scenarios"] for s in scen["seeds"]}
    assert seeds == {2**63 + k for k in range(4)}
    ckpt = json.loads((out / "checkpoints" / "step-000000001024" / "checkpoint.json").read_text())
    assert ckpt["validation"]["seeds"] == [str(2**63 + 1000 + k) for k in range(4)]
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "step-000000000000",
        "step-000000000512",
        "step-000000001024",
    ]
    rows = log_rows(out)
    assert [int(r["steps"]) for r in rows] == [0, 512, 1024]
    assert set(rows[0]) == {"steps", "wall_s", "val_score", "val_mean_return",
                            "val_mean_abs_cadence_error_rpm", "val_shifts_per_min",
                            "val_stall_rate", "val_mean_length", "train_episode_return",
                            "train_episodes"}  # fmt: skip
    assert all(np.isfinite(float(r["val_mean_return"])) for r in rows)
    assert int(rows[-1]["train_episodes"]) > 0  # 150-step episodes ended in training
    log_before = (out / "log.csv").read_bytes()

    # Refusals: nothing in the folder changes.
    before = snapshot(out)
    assert train(out) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert train(out, "--resume", task="shift") == 2
    err = capsys.readouterr().err
    assert "task 'cadence'" in err and "task 'shift'" in err
    assert train(out, "--resume", algo="sac") == 2
    err = capsys.readouterr().err
    assert "PPO" in err and "SAC" in err
    assert main(["train", "--task", "cadence", "--algo", "ppo", "--resume", "--envs", "8",
                 "--out", str(out), "--quiet"]) == 2  # fmt: skip
    assert "--envs 8 (the checkpoint: 4)" in capsys.readouterr().err
    assert snapshot(out) == before

    # Resume: the step count goes on to --steps, the log is appended to.
    assert main(["train", "--task", "cadence", "--algo", "ppo", "--steps", "2048", "--resume",
                 "--out", str(out), "--eval-every", "512", "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    data = (out / "log.csv").read_bytes()
    assert data.startswith(log_before) and len(data) > len(log_before)
    assert [int(r["steps"]) for r in log_rows(out)] == [0, 512, 1024, 1536, 2048]
    meta = json.loads((out / "velogym.json").read_text())
    assert meta["steps"] == 2048 and meta["env_kwargs"]["max_episode_steps"] == 150
    ckpt = json.loads((out / "checkpoints" / "step-000000002048" / "checkpoint.json").read_text())
    assert ckpt["resumes"] == 1 and ckpt["log_rows"] == 5 and ckpt["steps"] == 2048

    # A corrupt latest checkpoint is refused, naming it; nothing changes.
    for damage in ("model.zip", "checkpoint.json"):
        copy = tmp_path / f"corrupt-{damage}"
        shutil.copytree(out, copy)
        (copy / "checkpoints" / "step-000000002048" / damage).write_bytes(b"garbage")
        before = snapshot(copy)
        assert main(["train", "--task", "cadence", "--algo", "ppo", "--steps", "4096",
                     "--resume", "--out", str(copy), "--quiet"]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert "step-000000002048 is corrupt" in err and damage in err, err
        assert snapshot(copy) == before

    # The exported policy and the SB3 model give the same episodes under velogym evaluate.
    scenario = tmp_path / "short.toml"
    scenario.write_text(SCENARIO)
    episodes = {}
    for name in ("policy.npz", "model.zip"):
        ev = tmp_path / f"ev-{name}"
        assert main(["evaluate", "--task", "cadence", "--policy", str(out / name), "--scenario",
                     str(scenario), "--out", str(ev), "--reps", "20", "--quiet"]) == 0  # fmt: skip
        with (ev / "episodes.csv").open() as f:
            episodes[name] = [r for r in csv.DictReader(f) if r["policy"] == str(out / name)]
    capsys.readouterr()
    assert len(episodes["policy.npz"]) == len(episodes["model.zip"]) == 2
    for a, b in zip(episodes["policy.npz"], episodes["model.zip"], strict=True):
        for key in a:
            if key in ("policy", "scenario", "end_reason"):
                assert key == "policy" or a[key] == b[key]
            else:
                # Box actions agree to ~1e-7 (float32 rounding in numpy vs torch), which
                # moves an episode's float metrics by ~1e-8 of their size.
                assert float(a[key]) == pytest.approx(float(b[key]), rel=1e-6, abs=1e-6,
                                                      nan_ok=True), key  # fmt: skip


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    assert train(out, "--resume") == 2
    assert "does not exist" in capsys.readouterr().err
    out.mkdir()
    assert train(out, "--resume") == 2
    assert "holds no checkpoint" in capsys.readouterr().err
    assert train(out, "--set", "n_stepz=3") == 2
    assert "n_stepz" in capsys.readouterr().err
    assert train(out, "--steps", "0") == 2
    for bad in ('"lin_x"', '"lin_-1"', "0", "true"):
        assert train(out, "--set", f"learning_rate={bad}") == 2
        assert "lin_<number>" in capsys.readouterr().err
    assert main(["train", "--task", "ride", "--algo", "ppo", "--out", str(out),
                 "--env-kwargs", "[1]"]) == 2  # fmt: skip
    assert "expected a JSON object" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["train", "--task", "unicycle", "--algo", "ppo", "--out", str(out)])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["train", "--task", "ride", "--algo", "dqn", "--out", str(out)])
    assert exc.value.code == 2
    assert list(out.iterdir()) == []


def test_a_linear_learning_rate_decays_to_zero_at_the_last_step():
    pytest.importorskip("stable_baselines3")
    from velogym import training

    hp = training.hyperparameters("ppo", 16, {"learning_rate": "lin_3e-4"})
    schedule = training.model_kwargs("ppo", hp)["learning_rate"]
    # SB3 calls it with the progress remaining: 1 at the first step, 0 at --steps.
    assert [schedule(p) for p in (1.0, 0.5, 0.0)] == pytest.approx([3e-4, 1.5e-4, 0.0])
    assert training.model_kwargs("ppo", training.hyperparameters("ppo", 16, {}))[
        "learning_rate"] == training.PPO_DEFAULTS["learning_rate"]  # fmt: skip


def test_ctrl_c_writes_a_checkpoint_that_resume_continues(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    args = ["train", "--task", "shift", "--algo", "ppo", "--steps", "1000000", "--eval-every",
            "256", "--out", str(out), *FAST]  # fmt: skip
    code, err = interrupt_when(args, out / "checkpoints" / "step-000000000256")
    assert code == 130, err
    assert "stopped by SIGINT" in err and "--resume" in err
    steps = max(int(p.name[5:]) for p in (out / "checkpoints").iterdir())
    assert steps >= 256
    assert not (out / "model.zip").exists()  # no final files for an unfinished run
    assert not any(p.name.startswith(".") for p in (out / "checkpoints").iterdir())
    assert main(["train", "--task", "shift", "--algo", "ppo", "--steps", str(steps + 256),
                 "--resume", "--out", str(out), "--quiet"]) == 0  # fmt: skip
    meta = json.loads((out / "velogym.json").read_text())
    assert meta["steps"] >= steps + 256 and meta["env_kwargs"]["action_mode"] == "native"


def test_without_stable_baselines3_train_says_how_to_install_and_evaluate_works(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SCENARIO)
    script = textwrap.dedent(f"""
        import sys
        sys.modules["stable_baselines3"] = None   # as if it were not installed
        from velogym.cli import main
        code = main(["train", "--task", "ride", "--algo", "ppo", "--out", {str(tmp_path / "run")!r}])
        print("train", code)
        code = main(["evaluate", "--task", "ride", "--policy", "fuzzy-both", "--scenario",
                     {str(scenario)!r}, "--out", {str(tmp_path / "ev")!r}, "--reps", "20",
                     "--quiet"])
        print("evaluate", code)
    """)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env=env)  # fmt: skip
    assert "train 2" in done.stdout, done.stderr
    assert "install the training extra: pip install 'velogym[train]'" in done.stderr
    assert "evaluate 0" in done.stdout, done.stderr
    assert not (tmp_path / "run").exists()
    assert (tmp_path / "ev" / "results.json").is_file()
