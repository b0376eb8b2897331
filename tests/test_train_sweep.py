"""velogym train --seeds: a folder per seed, each seed's checkpoint chosen by
the recorded selection rule and evaluated, a summary whose figures are the
per-seed logs', resume after an interruption, the refusals; the checks of
the hyperparameters; the fast default learning on Cadence-v1 as a user runs it."""

import csv
import dataclasses
import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from processes import interrupt_when
from velogym import train
from velogym.cli import main
from velogym.train.sweep import SelectionRule, sweep_document

pytest.importorskip("stable_baselines3")

# Tiny seeds: 4 envs, 32-step rollouts, one epoch, 150-step episodes.
TINY = ["--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1",
        "--env-kwargs", '{"max_episode_steps": 150}', "--quiet"]  # fmt: skip


def sweep(out, *extra, steps=1024, task="shift"):
    return ["train", "--task", task, "--algo", "ppo", "--steps", str(steps), "--eval-every",
            "256", "--out", str(out), *TINY, *extra]  # fmt: skip


def rows_of(folder):
    with (folder / "log.csv").open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def snapshot(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).rglob("*")) if p.is_file()}  # fmt: skip


def chosen(rows, reference_shifts, ratio=1.0):
    """The selection rule, written out independently of velogym.train.sweep."""
    rows = [r for r in rows if r["steps"] > 0]
    ok = [r for r in rows if r["val_stall_rate"] <= 0.0
          and r["val_shifts_per_min"] <= ratio * reference_shifts
          and math.isfinite(r["val_mean_abs_cadence_error_rpm"])]  # fmt: skip
    if ok:
        return min(ok, key=lambda r: (r["val_mean_abs_cadence_error_rpm"], r["steps"])), True
    return max(rows, key=lambda r: (r["val_score"], -r["steps"])), False


def check_summary(out, ratio):
    """A finished sweep of seeds 0 and 1: both folders, and a summary whose figures are
    the per-seed logs' and evaluations'."""
    assert sorted(p.name for p in out.iterdir()) == [
        "learning_curves.png", "seed-0", "seed-1", "summary.json", "summary.md", "sweep.json"]  # fmt: skip
    config = json.loads((out / "sweep.json").read_text())
    assert config["seeds"] == [0, 1] and config["selection"]["max_shift_ratio"] == ratio
    summary = json.loads((out / "summary.json").read_text())
    ref = summary["reference"]
    assert ref["name"] == "fuzzy-shift" and ref["val_shifts_per_min"] > 0
    firsts = []
    for entry, seed in zip(summary["per_seed"], (0, 1), strict=True):
        folder = out / f"seed-{seed}"
        rows = rows_of(folder)
        row, met = chosen(rows, ref["val_shifts_per_min"], ratio=ratio)
        assert entry["seed"] == seed and entry["selected_step"] == int(row["steps"])
        assert entry["selected_met_rule"] == met
        assert entry["selected_validation"] == {
            k: v for k, v in row.items() if k.startswith("val_")
        }
        meta = json.loads((folder / "velogym.json").read_text())
        assert entry["steps_per_s"] == pytest.approx(meta["steps"] / meta["wall_s"])
        reached = [r["wall_s"] for r in rows
                   if r["val_mean_abs_cadence_error_rpm"] <= ref["val_mean_abs_cadence_error_rpm"]]  # fmt: skip
        assert entry["wall_s_to_reference_error"] == (reached[0] if reached else None)
        # The chosen checkpoint's policy, evaluated on the test seeds.
        step = f"step-{int(row['steps']):012d}"
        assert (folder / "selected" / "policy.npz").read_bytes() == (
            folder / "checkpoints" / step / "policy.npz").read_bytes()  # fmt: skip
        results = json.loads((folder / "selected" / "evaluate" / "results.json").read_text())
        mine = results["policies"][str(folder / "selected" / "policy.npz")]["suite"]
        err = mine["metrics"]["mean_abs_cadence_error_rpm"]["mean"]
        assert entry["test"]["mean_abs_cadence_error_rpm"] == {
            k: err[k] for k in ("point", "lo", "hi")
        }
        assert not (folder / "evaluate").exists()  # the final model is not what a sweep reports
        firsts.append(rows[1]["train_episode_return"])
    assert firsts[0] != firsts[1]  # two seeds, two different runs
    errors = [s["test"]["mean_abs_cadence_error_rpm"]["point"] for s in summary["per_seed"]]
    spread = summary["over_seeds"]["test_mean_abs_cadence_error_rpm"]
    assert spread == {"median": float(np.median(errors)), "min": min(errors), "max": max(errors),
                      "n": 2}  # fmt: skip
    assert (
        (out / "summary.md").read_text().startswith("Sweep of velogym/Shift-v1 PPO (sb3), 2 seeds")
    )


def test_every_checkpoint_holds_the_policy_of_its_model(tmp_path):
    """policy.npz of a checkpoint takes exactly the actions of that checkpoint's
    model.zip + vecnormalize.pkl, on observations drawn inside the space."""
    import pickle

    from stable_baselines3 import PPO
    from velogym.mlp_policy import MlpPolicy

    out = tmp_path / "run"
    assert main(sweep(out, steps=512)) == 0
    rng = np.random.default_rng(0)
    for ckpt in sorted((out / "checkpoints").iterdir()):
        model = PPO.load(ckpt / "model.zip", device="cpu")
        with (ckpt / "vecnormalize.pkl").open("rb") as f:
            venv = pickle.load(f)
        policy = MlpPolicy.load(ckpt / "policy.npz")
        low, high = model.observation_space.low, model.observation_space.high
        obs = rng.uniform(np.maximum(low, -50), np.minimum(high, 50), (64, low.size))
        obs = obs.astype(np.float32)
        expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        assert np.array_equal(policy.predict(obs)[0], expected), ckpt.name


def test_an_interrupted_sweep_resumes_the_unfinished_seed_keeps_the_finished_and_sums_up_both(
    tmp_path,
):
    out = tmp_path / "sweep"
    args = sweep(out, "--seeds", "2", "--select-shift-ratio", "50", steps=2048)
    code, err = interrupt_when(args, out / "seed-1" / "checkpoints" / "step-000000000256",
                               within_s=180)  # fmt: skip
    assert code == 130, err
    assert "stopped by SIGINT while training seed 1" in err and "--resume" in err, err
    assert not (out / "summary.json").exists()
    finished = snapshot(out / "seed-0")
    stopped_log = (out / "seed-1" / "log.csv").read_bytes()
    assert rows_of(out / "seed-1")[-1]["steps"] < 2048
    # Another sweep in the folder: refused, naming what differs; nothing written.
    before = snapshot(out)
    assert main(sweep(out, "--seeds", "3", "--select-shift-ratio", "50", "--resume",
                      steps=2048)) == 2  # fmt: skip
    assert snapshot(out) == before
    # The same sweep resumed: seed 0 untouched, seed 1 continued from its checkpoint; the
    # rule's wording (written by an earlier velogym) does not count, its numbers do.
    recorded = json.loads((out / "sweep.json").read_text())
    recorded["selection"]["text"] = "the rule in an earlier wording"
    (out / "sweep.json").write_text(json.dumps(recorded))
    assert main([*args, "--resume"]) == 0
    # (selected/ is written when the sweep is summarized, after every seed finished)
    assert {k: v for k, v in snapshot(out / "seed-0").items()
            if not k.startswith("selected/")} == finished  # fmt: skip
    assert (out / "seed-1" / "log.csv").read_bytes().startswith(stopped_log)
    assert rows_of(out / "seed-1")[-1]["steps"] >= 2048
    check_summary(out, ratio=50)


def test_sweep_and_hyperparameter_refusals_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    bad = [
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "1,1"], "given twice"),
        (["--seeds", "two"], "expected a count"),
        (["--select-shift-ratio", "2"], "give them with --seeds"),
        (["--seeds", "2", "--select-shift-ratio", "0"], "--select-shift-ratio 0.0"),
        (["--set", "batch_size=256"], "batch_size=256: larger than the rollout"),
        (["--set", "batch_size=96"], "does not divide the rollout"),
        (["--set", "ent_coef=NaN"], "ent_coef=NaN: expected a number in [0, 10]"),
        (["--set", "clip_range=0"], "clip_range=0: expected a number in (0, 10]"),
        (["--set", "vf_coef=-1"], "vf_coef=-1: expected a number in [0, 100]"),
        (["--set", "max_grad_norm=Infinity"], "max_grad_norm=Infinity"),
        (["--set", "target_kl=-0.1"], "target_kl=-0.1"),
        (["--set", "n_epochs=true"], "n_epochs=true: expected an integer"),
        (["--set", "gamma=1.5"], "gamma=1.5: expected a number in (0, 1]"),
        (["--set", f"net_arch={[8] * 9}"], "1 to 8 layer sizes"),
        (["--set", "net_arch=[100000]"], "in [1, 4096]"),
        (["--ray"], "give --seeds"),
    ]
    for extra, message in bad:
        assert main(sweep(out, *extra)) == 2, extra
        err = capsys.readouterr().err
        assert message in err, (extra, err)
        assert not out.exists(), extra
    with pytest.raises(SystemExit) as exc:
        main(sweep(out, "--backend", "tf"))
    assert exc.value.code == 2 and not out.exists()


def test_the_fast_default_learns_cadence_in_seconds_as_a_user_runs_it(tmp_path):
    """``velogym train --task cadence --algo ppo`` with its defaults (512 envs,
    the task's 6000-step episodes), a relative --out: validation improves."""
    done = subprocess.run([sys.executable, "-m", "velogym.cli", "train", "--task", "cadence",
                           "--algo", "ppo", "--steps", "800000", "--eval-every", "400000",
                           "--out", "run", "--quiet"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = rows_of(tmp_path / "run")
    assert rows[0]["steps"] == 0 and rows[-1]["steps"] >= 800_000
    first, last = rows[0], rows[-1]
    assert last["val_score"] > first["val_score"] + 30, rows
    assert last["val_mean_abs_cadence_error_rpm"] < 0.6 * first["val_mean_abs_cadence_error_rpm"]
    meta = json.loads((tmp_path / "run" / "velogym.json").read_text())
    assert meta["envs"] == 512 and meta["hyperparameters"]["n_steps"] == 32


def test_sweep_json_records_the_warm_start_and_older_sweeps_resume(tmp_path):
    """``sweep.json`` names the warm start's teacher and env-steps when there is one; a sweep
    folder written before it was recorded still resumes with the same options, and one with
    another teacher does not."""
    from velogym.train.sweep import _check_sweep_dir

    out = tmp_path / "sweep"
    cfg = train.TrainConfig(task="ride", algo="ppo", out=out, steps=512, warm_start="pid-both-v3")
    rule = SelectionRule()
    doc = sweep_document(cfg, [0, 1], rule, ray=False)
    assert doc["warm_start"] == {"teacher": "pid-both-v3", "steps": None}
    assert "warm_start" not in sweep_document(dataclasses.replace(cfg, warm_start=None), [0, 1],
                                              rule, ray=False)  # fmt: skip
    out.mkdir()
    older = {k: v for k, v in doc.items() if k != "warm_start"}
    (out / "sweep.json").write_text(json.dumps(older))
    _check_sweep_dir(dataclasses.replace(cfg, resume=True), doc)
    (out / "sweep.json").write_text(json.dumps({**doc, "warm_start": {"teacher": "pid-both",
                                                                      "steps": None}}))  # fmt: skip
    with pytest.raises(train.TrainingError, match="warm_start"):
        _check_sweep_dir(dataclasses.replace(cfg, resume=True), doc)
