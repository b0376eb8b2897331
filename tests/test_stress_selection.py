"""The stress-aware choice of checkpoints: eligibility by the paired intervals against
the classical baseline on the same rides (and the Wilson overlap of older records), the
choice among the eligible by validation score, the
refusals, and a re-selection of a real (tiny) sweep whose every figure is what
``velogym stress`` and the seeds' logs say."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest
from velogym.cli import main
from velogym.evaluation.stress_compare import paired_difference
from velogym.train.config import TrainingError
from velogym.train.reselection import reselect
from velogym.train.stress_selection import (
    STRESS_BASELINE,
    STRESS_KINDS,
    StressRule,
    choose,
    eligible,
    eligible_by_overlap,
    failures_of,
    paired_against,
    stress_failures,
    stress_run,
)
from velogym.train.sweep import read_log


def kind(count, lo, hi):
    return {"count": count, "rate": count / 1000, "lo": lo, "hi": hi}


BASELINE = {"stalled": kind(160, 0.14, 0.19), "fail_cadence": kind(309, 0.28, 0.34),
            "fail_chatter": kind(0, 0.0, 0.004), "fail_force_saturated": kind(0, 0.0, 0.004)}  # fmt: skip


def failures(cadence_lo, force_lo, chatter=0):
    return {**BASELINE, "fail_cadence": kind(1, cadence_lo, 1.0),
            "fail_force_saturated": kind(1, force_lo, 1.0), "fail_chatter": kind(chatter, 0, 1)}  # fmt: skip


def paired(only_a, only_b, both=0, n=1000):
    d, lo, hi = paired_difference(both, only_a, only_b, n)
    return {"only_a": only_a, "only_b": only_b, "difference": d, "lo": lo, "hi": hi}


def candidate(step=1, val_score=100.0, chatter=0, **worse):
    """A candidate whose kinds are paired with the baseline's as ``(only_a, only_b)`` in
    ``worse`` (the others: 5 rides each way)."""
    pairs = {k: paired(*worse.get(k, (5, 5))) for k in STRESS_KINDS}
    return {"step": step, "val_score": val_score, "paired": pairs,
            "failures": {**BASELINE, "fail_chatter": kind(chatter, 0, 1)}}  # fmt: skip


def test_a_candidate_is_eligible_only_where_no_paired_interval_lies_above_zero():
    assert eligible(candidate())  # as often as the baseline, each way
    assert eligible(candidate(fail_cadence=(20, 40)))  # less often
    assert eligible(candidate(fail_cadence=(30, 20)))  # more often, within the noise
    for k in ("stalled", "fail_cadence", "fail_force_saturated"):
        assert not eligible(candidate(**{k: (40, 10)})), k  # more often beyond the noise
    assert not eligible(candidate(chatter=1))  # any chatter


def wilson(count, n=1000):
    """A failure kind of ``count`` rides in ``n`` with its 95 % Wilson interval."""
    from velogym import _core
    from velogym._core import Z_95

    rate, lo, hi = _core.wilson_interval(count, n, Z_95)
    return {"count": count, "rate": rate, "lo": lo, "hi": hi}


def test_the_paired_test_refuses_what_the_wilson_overlap_admitted():
    """The cadence band left in 350 of 1000 rides against the baseline's 310 (300 by both):
    the Wilson intervals overlap, the paired interval lies above zero."""
    both, only_a, only_b = 300, 50, 10
    mine = {**BASELINE, "fail_cadence": wilson(both + only_a)}
    theirs = {**BASELINE, "fail_cadence": wilson(both + only_b)}
    assert eligible_by_overlap(mine, theirs)
    assert not eligible(candidate(fail_cadence=(only_a, only_b)) | {"failures": mine})
    # the overlap rule of the older records: low ends at most the baseline's high ends
    assert eligible_by_overlap(failures(0.34, 0.004), BASELINE)
    assert not eligible_by_overlap(failures(0.341, 0.0), BASELINE)
    assert not eligible_by_overlap(failures(0.30, 0.0041), BASELINE)
    assert not eligible_by_overlap(failures(0.30, 0.0, chatter=1), BASELINE)


def test_the_choice_is_the_eligible_candidate_with_the_best_validation_score():
    candidates = [
        candidate(1, 120.0, fail_cadence=(60, 10)),  # best, not eligible
        candidate(2, 105.0),
        candidate(3, 108.0),
        candidate(4, 108.0),  # a tie: the earlier
    ]
    assert choose(candidates)["step"] == 3
    assert choose(candidates[:1]) is None
    assert choose([]) is None


@pytest.mark.parametrize(("kwargs", "names"), [
    ({"rides": 0}, r"--select-stress 0: .*\[1, 100000\]"),
    ({"rides": 100_001}, r"--select-stress 100001: .*\[1, 100000\]"),
    ({"rides": 2.5}, r"--select-stress 2\.5: expected a whole number"),
    ({"from_fraction": -0.1}, r"from_fraction -0\.1: .*\[0, 1\]"),
    ({"from_fraction": 1.5}, r"from_fraction 1\.5: .*\[0, 1\]"),
    ({"from_fraction": float("nan")}, r"from_fraction nan: .*\[0, 1\]"),
])  # fmt: skip
def test_a_bad_rule_is_refused_naming_the_field_and_range(kwargs, names):
    with pytest.raises(TrainingError, match=names):
        StressRule(**kwargs)


def test_failures_of_reads_feasible_time_but_for_stalls():
    report = {"failures": {"stalled": kind(5, 0, 1), "fail_cadence": kind(9, 0, 1),
                           "fail_chatter": kind(7, 0, 1), "fail_force_saturated": kind(8, 0, 1)},
              "failures_feasible": {"fail_cadence": kind(3, 0, 1), "fail_chatter": kind(2, 0, 1),
                                    "fail_force_saturated": kind(1, 0, 1)}}  # fmt: skip
    counts = {k: v["count"] for k, v in failures_of(report).items()}
    assert counts == {"stalled": 5, "fail_cadence": 3, "fail_chatter": 2, "fail_force_saturated": 1}


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    """``velogym train --seeds 2 --select-stress 8`` of a few hundred env-steps, as a user
    runs it."""
    pytest.importorskip("stable_baselines3")
    out = tmp_path_factory.mktemp("sweep")
    args = ["train", "--task", "ride", "--task-version", "3", "--algo", "ppo", "--steps", "1024",
            "--eval-every", "256", "--out", str(out), "--envs", "4", "--set", "n_steps=32",
            "--set", "n_epochs=1", "--quiet", "--seeds", "2", "--select-stress", "8",
            # cloned from the baseline and with the dwell (no chatter), so that some
            # checkpoint of so short a run fails no more often than the baseline
            "--warm-start", "pid-both", "--warm-start-steps", "65536",
            "--env-kwargs", '{"max_episode_steps": 150, "min_shift_interval_s": 1.1}']  # fmt: skip
    assert main(args) == 0
    return out


def test_a_sweep_with_select_stress_and_reselect_ride_every_candidate_and_agree(tiny_sweep,
                                                                               tmp_path):  # fmt: skip
    """Each seed's candidates are its second half's checkpoints with their logged
    validation score and what ``velogym stress`` says of them; its choice is the rule's
    (the sweep's own rule's where none is eligible); and :func:`reselect` of the finished
    sweep chooses the same."""
    out = tiny_sweep
    rule = StressRule(rides=8)
    assert json.loads((out / "sweep.json").read_text())["stress_selection"] == rule.to_json()
    summary = json.loads((out / "summary.json").read_text())
    baseline_run = stress_run("ride", STRESS_BASELINE["ride"], 8, 3, rule.seed)
    baseline = failures_of(baseline_run.report)
    assert summary["selection"]["stress_baseline"] == {"name": "pid-both", "failures": baseline}
    assert summary["selection"]["text"].startswith(rule.describe())
    said = []
    doc = reselect(out, rule, say=said.append)
    assert doc["rule"] == rule.to_json() and doc["baseline"]["failures"] == baseline
    assert [s["seed"] for s in doc["per_seed"]] == [0, 1] and len(said) == 2
    for seed_doc, entry in zip(doc["per_seed"], summary["per_seed"], strict=True):
        rows = read_log(out / f"seed-{entry['seed']}")
        steps = [int(r["steps"]) for r in rows if r["steps"] >= 0.5 * entry["steps_trained"]]
        mine = entry["stress_validation"]
        assert [c["step"] for c in mine["candidates"]] == steps
        assert mine["candidates"] == seed_doc["candidates"]  # the sweep and reselect agree
        last = mine["candidates"][-1]
        policy = out / f"seed-{entry['seed']}" / "checkpoints" / f"step-{last['step']:012d}"
        run = stress_run("ride", str(policy / "policy.npz"), 8, 3, rule.seed)
        assert last["failures"] == stress_failures("ride", str(policy / "policy.npz"), 8, 3,
                                                   rule.seed)  # fmt: skip
        assert last["paired"] == paired_against(run, baseline_run)
        assert last["val_score"] == rows[-1]["val_score"]
        want = choose(mine["candidates"])
        assert mine["chosen_step"] == seed_doc["chosen_step"] == (want and want["step"])
        assert entry["selected_met_rule"] == (want is not None)
        if want is not None:
            assert entry["selected_step"] == want["step"]
            assert seed_doc["test"]["pid-both"]["normalized_score"] > 0
    assert any(s["chosen_step"] is not None for s in doc["per_seed"])  # the rule's branch ran
    with pytest.raises(TrainingError, match="not a finished sweep"):
        reselect(tmp_path, rule)


def test_select_stress_needs_seeds_and_a_whole_number_of_rides(tmp_path, capsys):
    base = ["train", "--task", "ride", "--algo", "ppo", "--steps", "64", "--out",
            str(tmp_path / "run")]  # fmt: skip
    assert main([*base, "--select-stress", "8"]) == 2
    assert "give them with --seeds" in capsys.readouterr().err
    assert main([*base, "--seeds", "2", "--select-stress", "0"]) == 2
    assert "--select-stress 0: expected a whole number of rides in [1, 100000]" in (
        capsys.readouterr().err)  # fmt: skip
    assert not (tmp_path / "run").exists()


def test_the_reselection_tool_records_every_seeds_choice_and_the_best(tiny_sweep, tmp_path):
    """``tools/reselect_by_stress.py``: the record holds the rule, each seed's candidates
    and choice as :func:`reselect` gives them, each choice's stress test failures, and the
    choice over seeds by validation score."""
    tools = Path(__file__).resolve().parent.parent / "tools"
    sys.path.insert(0, str(tools))
    try:
        spec = importlib.util.spec_from_file_location("reselect_by_stress",
                                                      tools / "reselect_by_stress.py")  # fmt: skip
        tool = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tool)
    finally:
        sys.path.remove(str(tools))
    path = tmp_path / "record.json"
    argv = ["--rides", "8", "--stress", "4", "--json", str(path), f"tiny={tiny_sweep}"]
    assert tool.main(argv) == 0
    doc = json.loads(path.read_text())
    rule = StressRule(rides=8)
    assert doc["rule"] == rule.to_json() and {"cpu", "cores"} <= set(doc["machine"])
    ((sweep),) = doc["sweeps"]
    again = reselect(tiny_sweep, rule, say=lambda _: None)
    assert sweep["per_seed"][0]["candidates"] == again["per_seed"][0]["candidates"]
    chosen = [p for p in sweep["per_seed"] if p["chosen_step"] is not None]
    assert chosen and all(set(p["stress"]) == set(STRESS_KINDS) for p in chosen)
    first = chosen[0]
    policy = (
        tiny_sweep / f"seed-{first['seed']}" / "checkpoints" / f"step-{first['chosen_step']:012d}"
    )
    ridden = stress_run("ride", str(policy / "policy.npz"), 4, 3)
    assert first["stress_paired"] == paired_against(ridden, stress_run("ride", "pid-both", 4, 3))
    assert first["stress"] == failures_of(ridden.report)
    score = {p["seed"]: next(c["val_score"] for c in p["candidates"] if c["step"] == p["chosen_step"])
             for p in chosen}  # fmt: skip
    assert doc["chosen"] == {"sweep": "tiny", "seed": max(score, key=score.get)}
    assert sweep["stress"]["rides"] == 4 and set(sweep["stress"]["baseline"]) == {"pid-both"}
