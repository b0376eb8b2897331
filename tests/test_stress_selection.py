"""The stress-aware choice of checkpoints: eligibility by the Wilson intervals against
the classical baseline's, the choice among the eligible by validation score, the
refusals, and a re-selection of a real (tiny) sweep whose every figure is what
``velogym stress`` and the seeds' logs say."""

import json

import pytest
from velogym.cli import main
from velogym.train.config import TrainingError
from velogym.train.stress_selection import (
    STRESS_BASELINE,
    StressRule,
    choose,
    eligible,
    failures_of,
    reselect,
    stress_failures,
)
from velogym.train.sweep import read_log


def kind(count, lo, hi):
    return {"count": count, "rate": count / 1000, "lo": lo, "hi": hi}


BASELINE = {"stalled": kind(160, 0.14, 0.19), "fail_cadence": kind(309, 0.28, 0.34),
            "fail_chatter": kind(0, 0.0, 0.004), "fail_force_saturated": kind(0, 0.0, 0.004)}  # fmt: skip


def failures(cadence_lo, force_lo, chatter=0):
    return {**BASELINE, "fail_cadence": kind(1, cadence_lo, 1.0),
            "fail_force_saturated": kind(1, force_lo, 1.0), "fail_chatter": kind(chatter, 0, 1)}  # fmt: skip


def test_a_candidate_is_eligible_only_where_no_interval_lies_above_the_baselines():
    assert eligible(failures(0.34, 0.004), BASELINE)  # both low ends touch the baseline's high ends
    assert eligible(failures(0.10, 0.0), BASELINE)  # below the baseline's
    assert not eligible(failures(0.341, 0.0), BASELINE)  # the cadence band beyond the noise
    assert not eligible(failures(0.30, 0.0041), BASELINE)  # the force limit beyond the noise
    assert not eligible(failures(0.30, 0.0, chatter=1), BASELINE)  # any chatter


def test_the_choice_is_the_eligible_candidate_with_the_best_validation_score():
    candidates = [
        {"step": 1, "val_score": 120.0, "failures": failures(0.5, 0.0)},  # best, not eligible
        {"step": 2, "val_score": 105.0, "failures": failures(0.3, 0.0)},
        {"step": 3, "val_score": 108.0, "failures": failures(0.3, 0.0)},
        {"step": 4, "val_score": 108.0, "failures": failures(0.3, 0.0)},  # a tie: the earlier
    ]
    assert choose(candidates, BASELINE)["step"] == 3
    assert choose(candidates[:1], BASELINE) is None
    assert choose([], BASELINE) is None


@pytest.mark.parametrize("kwargs", [{"rides": 0}, {"rides": 100_001}, {"from_fraction": -0.1},
                                    {"from_fraction": 1.5}, {"from_fraction": float("nan")}])  # fmt: skip
def test_a_bad_rule_is_refused_naming_the_field_and_range(kwargs):
    (field,) = kwargs
    with pytest.raises(TrainingError, match=field.replace("_", " ") if field == "rides" else field):
        StressRule(**kwargs)


def test_failures_of_reads_feasible_time_but_for_stalls():
    report = {"failures": {"stalled": kind(5, 0, 1), "fail_cadence": kind(9, 0, 1),
                           "fail_chatter": kind(7, 0, 1), "fail_force_saturated": kind(8, 0, 1)},
              "failures_feasible": {"fail_cadence": kind(3, 0, 1), "fail_chatter": kind(2, 0, 1),
                                    "fail_force_saturated": kind(1, 0, 1)}}  # fmt: skip
    counts = {k: v["count"] for k, v in failures_of(report).items()}
    assert counts == {"stalled": 5, "fail_cadence": 3, "fail_chatter": 2, "fail_force_saturated": 1}


def test_reselect_a_sweep_rides_every_candidate_and_chooses_by_the_rule(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "sweep"
    args = ["train", "--task", "ride", "--task-version", "3", "--algo", "ppo", "--steps", "1024",
            "--eval-every", "256", "--out", str(out), "--envs", "4", "--set", "n_steps=32",
            "--set", "n_epochs=1", "--env-kwargs", '{"max_episode_steps": 150}', "--quiet",
            "--seeds", "2"]  # fmt: skip
    assert main(args) == 0
    rule = StressRule(rides=8, seed=12_345, from_fraction=0.5)
    said = []
    doc = reselect(out, rule, say=said.append)
    assert doc["rule"] == {
        "rides": 8,
        "seed": 12_345,
        "from_fraction": 0.5,
        "text": rule.describe(),
    }
    baseline = stress_failures("ride", STRESS_BASELINE["ride"], 8, 3, 12_345)
    assert doc["baseline"] == {"name": "pid-both", "failures": baseline}
    summary = json.loads((out / "summary.json").read_text())
    assert [s["seed"] for s in doc["per_seed"]] == [0, 1] and len(said) == 2
    for seed_doc, entry in zip(doc["per_seed"], summary["per_seed"], strict=True):
        rows = read_log(out / f"seed-{entry['seed']}")
        steps = [int(r["steps"]) for r in rows if r["steps"] >= 0.5 * entry["steps_trained"]]
        assert [c["step"] for c in seed_doc["candidates"]] == steps
        last = seed_doc["candidates"][-1]
        policy = out / f"seed-{entry['seed']}" / "checkpoints" / f"step-{last['step']:012d}"
        assert last["failures"] == stress_failures("ride", str(policy / "policy.npz"), 8, 3,
                                                   12_345)  # fmt: skip
        assert last["val_score"] == rows[-1]["val_score"]
        want = choose(seed_doc["candidates"], baseline)
        assert seed_doc["chosen_step"] == (want and want["step"])
        assert ("test" in seed_doc) == (want is not None)
        if want is not None:
            assert seed_doc["test"]["pid-both"]["normalized_score"] > 0
    with pytest.raises(TrainingError, match="not a finished sweep"):
        reselect(tmp_path, rule)
