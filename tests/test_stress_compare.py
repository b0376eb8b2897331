"""``velogym stress --compare``: the same rides under several policies, paired by ride, with
Newcombe's interval for the difference of paired proportions."""

import csv
import json
import signal
import subprocess
import sys
import time

import pytest
import velogym
from velogym.cli import main
from velogym.evaluation.stress_compare import PAIRED_KINDS, paired_difference

ARGS = ["stress", "--task", "ride", "--task-version", "3", "--rides", "24", "--seed", "7",
        "--worst", "1", "--batch", "8", "--quiet"]  # fmt: skip


def test_newcombes_interval_matches_the_published_example():
    # Fagerland, Lydersen & Laake, Statistical Analysis of Contingency Tables (2017), ch. 8:
    # complete response before and after consolidation therapy (Cavo et al. 2012), the
    # table [[59, 6], [16, 80]]: -0.0621 (95 % CI -0.1186 to -0.0046), as the
    # contingencytables package's tests give it.
    d, lo, hi = paired_difference(both=59, only_a=6, only_b=16, n=161)
    assert (round(d, 4), round(lo, 4), round(hi, 4)) == (-0.0621, -0.1186, -0.0046)


@pytest.mark.parametrize(("both", "only_a", "only_b", "n"),
                         [(59, 6, 16, 161), (1, 1, 7, 21), (586, 152, 35, 2000), (0, 4, 0, 2000),
                          (0, 0, 0, 10), (10, 0, 0, 10)])  # fmt: skip
def test_the_interval_holds_the_difference_and_turns_with_the_order(both, only_a, only_b, n):
    d, lo, hi = paired_difference(both, only_a, only_b, n)
    assert -1 <= lo <= d <= hi <= 1 and d == pytest.approx((only_a - only_b) / n, abs=1e-15)
    assert paired_difference(both, only_b, only_a, n) == pytest.approx((-d, -hi, -lo))


def test_a_few_discordant_rides_are_not_a_difference():
    # 4 rides failed by one policy only, none by the other: the exact McNemar test gives
    # p = 2 / 2**4 = 0.125, and the interval reaches below 0
    assert paired_difference(0, 4, 0, 2000)[1] < 0 < paired_difference(0, 12, 0, 2000)[1]


@pytest.mark.parametrize(("counts", "message"),
                         [((5, -1, 0, 10), r"only_a = -1 is outside the allowed range 0 or more"),
                          ((5, 4, 3, 10), r"both \+ only_a \+ only_b = 12 is outside the allowed range 0\.\.=10"),
                          ((0, 0, 0, 0), r"n = 0 is outside the allowed range 1 or more")])  # fmt: skip
def test_impossible_counts_are_refused_by_name(counts, message):
    with pytest.raises(velogym.StatsError, match=message):
        paired_difference(*counts)


def _failures(path):
    with (path / "rides.csv").open(newline="") as f:
        return {int(r["ride"]): {k: float(r[v]) > 0 for k, v in PAIRED_KINDS.items()}
                for r in csv.DictReader(f)}  # fmt: skip


def test_compare_pairs_each_ride_with_the_same_ride_of_the_other_policy(tmp_path, capsys):
    assert main([*ARGS, "--policy", "agent-ride-v3", "--compare", "fuzzy-both", "pid-both",
                 "--out", str(tmp_path / "a")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "the same 24 rides, agent-ride-v3 against each" in out
    for policy in ("agent-ride-v3", "fuzzy-both", "pid-both"):
        assert main([*ARGS, "--policy", policy, "--out", str(tmp_path / policy)]) == 0
    # --compare changes nothing of the policy's own rides
    for name in ("rides.csv", *(p.name for p in (tmp_path / "a" / "worst").iterdir())):
        name = name if name == "rides.csv" else f"worst/{name}"
        assert (tmp_path / "a" / name).read_bytes() == (
            tmp_path / "agent-ride-v3" / name
        ).read_bytes()
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    alone = json.loads((tmp_path / "agent-ride-v3" / "report.json").read_text())
    assert report["failures_feasible"] == alone["failures_feasible"]
    mine = _failures(tmp_path / "agent-ride-v3")
    for other in ("fuzzy-both", "pid-both"):
        theirs = _failures(tmp_path / other)
        entry = report["compared"][other]
        assert entry["failures_feasible"] == json.loads(
            (tmp_path / other / "report.json").read_text())["failures_feasible"]  # fmt: skip
        for kind, p in entry["paired"].items():
            a = [mine[k][kind] for k in range(24)]
            b = [theirs[k][kind] for k in range(24)]
            both = sum(x and y for x, y in zip(a, b, strict=True))
            only_a = sum(x and not y for x, y in zip(a, b, strict=True))
            only_b = sum(y and not x for x, y in zip(a, b, strict=True))
            assert (p["count_a"], p["count_b"]) == (both + only_a, both + only_b), kind
            assert (p["only_a"], p["only_b"]) == (only_a, only_b), kind
            d, lo, hi = paired_difference(both, only_a, only_b, 24)
            assert (p["difference"], p["lo"], p["hi"], p["more_often"]) == (d, lo, hi, lo > 0)


@pytest.mark.parametrize(("compare", "needle"),
                         [(["bang-bang"], "unknown policy 'bang-bang'"),
                          (["pid-both", "pid-both"], "--compare pid-both pid-both: a policy named twice"),
                          (["agent-ride"], "--task-version 3: the policies were trained on another "
                           "version (agent-ride on v1)")])  # fmt: skip
def test_a_bad_comparison_exits_2_before_any_ride(tmp_path, capsys, compare, needle):
    out = tmp_path / "s"
    assert main([*ARGS, "--policy", "fuzzy-both", "--compare", *compare, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("velogym: error: ") and needle in err  # before the first ride
    assert list(tmp_path.iterdir()) == []


def test_a_signal_during_a_comparison_keeps_the_policys_report(tmp_path):
    out = tmp_path / "stress"
    proc = subprocess.Popen(
        [sys.executable, "-m", "velogym.cli", "stress", "--task", "ride", "--task-version", "3",
         "--policy", "pid-both-v3", "--compare", "agent-ride-v3", "--rides", "4000",
         "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    try:
        assert "with pid-both-v3" in proc.stderr.readline()
        assert "with agent-ride-v3" in proc.stderr.readline()  # the comparison has started
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "stopped by SIGINT while riding agent-ride-v3" in stderr
    report = json.loads((out / "report.json").read_text())
    assert report["rides"] == 4000 and not report["partial"] and "compared" not in report
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stress"]
