"""agent-ride-v3's stress failures with the rides' target cadences clamped into the default
profile's range (tools/stress_targets.py, rendered as docs/agents.md's stress-targets block, whose
rides as ridden tools/readme_figures.py checks against ``velogym stress``): clamping changes
the target and nothing else, a record that differs is caught, and the record's first rides
ride now as it says."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import tool_modules

ROOT = Path(__file__).resolve().parent.parent
TOOL = ROOT / "tools" / "stress_targets.py"


def test_clamping_moves_the_target_into_the_range_and_nothing_else():
    tool = tool_modules.load("stress_targets")
    assert tool.default_range() == (70.0, 110.0)
    options = tool.ride_options(40)
    out = tool.clamped(options, 70.0, 110.0)
    moved = 0
    for before, after in zip(options, out, strict=True):
        t = before["target_cadence_rpm"]
        assert after["target_cadence_rpm"] == min(max(t, 70.0), 110.0)
        moved += after["target_cadence_rpm"] != t
        assert {k: v for k, v in after.items() if k != "target_cadence_rpm"} == {
            k: v for k, v in before.items() if k != "target_cadence_rpm"
        }
    assert moved > 0  # the harsh profile's targets reach past the range on both sides


def test_a_record_that_differs_is_caught():
    tool = tool_modules.load("stress_targets")
    doc = json.loads(tool.RECORD.read_text(encoding="utf-8"))
    rides = 300
    now = copy.deepcopy(doc)
    now["rides"] = rides
    now["target_cadence_rpm"] = doc["target_cadence_rpm"][:rides]
    for ways in now["failed"].values():
        for way, failed in ways.items():
            ways[way] = [k for k in failed if k < rides]
    assert tool.differences(doc, now) == []
    agent = tool.POLICIES[0]
    now["failed"][agent]["clamped"] = now["failed"][agent]["clamped"][1:]
    (line,) = tool.differences(doc, now)
    assert line.startswith(f"{agent} clamped: ")
    now["target_cadence_rpm"][0] += 1
    assert len(tool.differences(doc, now)) == 2


def test_the_record_is_what_the_rides_give():
    """``--check`` re-rides the record's first rides, both policies, both ways."""
    result = subprocess.run([sys.executable, str(TOOL), "--check", "--check-rides", "64"],
                            capture_output=True, text=True, cwd=ROOT / "tools", timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    doc = json.loads(tool_modules.load("stress_targets").RECORD.read_text(encoding="utf-8"))
    assert doc["rides"] == 2000 and doc["range_rpm"] == [70.0, 110.0]
    # The rides checked hold failures of each policy each way, so the check can fail.
    assert all(any(k < 64 for k in failed) for ways in doc["failed"].values()
               for failed in ways.values())  # fmt: skip
