"""The classical shifters' cadence floor on Shift-v3 (tools/shift_floor.py, rendered as
docs/agents.md's shift-floor block): the grid's policies are the threshold shifter with
the grid's parameters, the record's best points evaluate now to what it says, and the
check fails on a record that differs."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import tool_modules
import velogym  # noqa: F401  (registers the tasks)

ROOT = Path(__file__).resolve().parent.parent
TOOL = ROOT / "tools" / "shift_floor.py"


def _tool():
    return tool_modules.load("shift_floor")


def test_each_grid_point_is_the_threshold_shifter_with_its_parameters():
    tool = _tool()
    assert (
        len(tool.GRID)
        == len(set(tool.GRID))
        == (len(tool.THRESHOLDS_RPM) * len(tool.PERSISTENCES_S) * len(tool.INTERVALS_S))
    )
    venv = gym.make_vec("velogym/Shift-v3", num_envs=2, **tool.BASELINE_ENV_KWARGS)
    for t, p, i in [tool.GRID[0], tool.GRID[-1], (7.0, 0.1, 1.1)]:
        config = getattr(tool, tool.attr_name(t, p, i))(venv).config
        assert config == {"kind": "threshold_shift", "down_threshold_rpm": t,
                          "up_threshold_rpm": t, "persistence_s": p,
                          "min_interval_s": i}  # fmt: skip
    venv.close()


def test_best_takes_the_lowest_error_among_the_allowed_points():
    tool = _tool()
    points = [{"mean_abs_cadence_error_rpm": e, "shifts_per_km": s, "n": k}
              for k, (e, s) in enumerate([(9.5, 5.0), (9.0, 100.0), (9.2, 8.0), (9.0, 50.0)])]  # fmt: skip
    assert tool.best(points)["n"] == 1  # the first of the tie
    assert tool.best(points, max_shifts_per_km=10.0)["n"] == 2
    assert tool.best(points, max_shifts_per_km=5.0)["n"] == 0


def test_the_record_is_what_the_grid_evaluates_to():
    """``--check`` re-evaluates the record's lowest point and its lowest with a minimum
    interval; a record whose figure differs fails, naming the point."""
    result = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True,
                            text=True, cwd=ROOT / "tools", timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    tool = _tool()
    doc = json.loads(tool.RECORD.read_text(encoding="utf-8"))
    assert len(doc["points"]) == len(tool.GRID)
    lowest = tool.best(doc["points"])
    lowest["mean_abs_cadence_error_rpm"] -= 0.01  # still the lowest, now wrong
    problems = tool.check(doc)
    assert len(problems) == 1 and "recorded" in problems[0], problems
