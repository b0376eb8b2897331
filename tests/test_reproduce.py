"""velogym reproduce: the thesis's chapter 4, asserted on the numbers it computes."""

import json

import numpy as np
import pytest
import velogym
from velogym.reproduce import compute, reproduce

# The one row outside its band, explained in docs/model.md (section "Power curves").
KNOWN_OUTSIDE = {("4-3", "roadster at 5 m/s")}


@pytest.fixture(scope="module")
def result():
    return compute()


def test_every_check_is_inside_its_band_but_the_documented_one(result):
    checks = {(c["figure"], c["quantity"]): c for c in result["checks"]}
    outside = {k for k, c in checks.items() if not c["pass"]}
    assert outside == KNOWN_OUTSIDE
    for c in checks.values():
        lo, hi = c["band"]
        assert c["pass"] == (lo <= c["ours"] <= hi)


def test_closed_loops_meet_the_thesis_bands(result):
    by = {(c["figure"], c["quantity"]): c["ours"] for c in result["checks"]}
    assert by[("4-7, 4-8", "overshoot")] <= 2.0
    assert 0.5 <= by[("4-7, 4-8", "steady-state error below the set point")] <= 3.0
    assert 5.0 <= by[("4-9, 4-10", "overshoot")] <= 15.0
    assert by[("4-9, 4-10", "settling time to ±5 %")] <= 6.0
    assert 0.5 <= by[("4-9, 4-10", "steady-state error above the set point")] <= 3.0
    assert by[("shift + force", "mean |cadence error| after 5 s")] <= 3.0


def test_figures_carry_titles_labels_and_set_points(result):
    ids = [f["id"] for f in result["figures"]]
    for fig in ["fig4-03", "fig4-05", "fig4-06", "fig4-07", "fig4-08", "fig4-09", "fig4-10",
                "fig4-12", "fig4-13", "fig4-14", "shift-applied", "shift-and-force"]:  # fmt: skip
        assert fig in ids
    for f in result["figures"]:
        assert f["title"] and "(" in f["x_label"]
        for p in f["panels"]:
            assert "(" in p["y_label"] or p["y_label"] == "force fraction"
    controlled = next(f for f in result["figures"] if f["id"] == "fig4-07")
    assert controlled["panels"][0]["set_point"] == 95.0


def test_gear_changes_mid_ride_jump_cadence_by_the_ratio(result):
    fig = next(f for f in result["figures"] if f["id"] == "shift-applied")
    cadence = np.array(fig["panels"][0]["series"][0]["y"])
    gear = np.array(fig["panels"][1]["series"][0]["y"])
    assert np.isfinite(cadence).all()
    shifts = np.flatnonzero(np.diff(gear)) + 1
    assert len(shifts) >= 3
    cogs = np.array([32, 28, 24, 21, 18, 15, 13, 11])
    trace = velogym.simulate({  # the same ride as a scenario, checked at each shift instant
        "bike": {"preset": "sports"}, "rider": {"mass_kg": 123 * 0.45359237},
        "drivetrain": {"gear": 3},
        "course": {"kind": "ramp", "grade": 0.05, "start_s": 10, "rate_per_s": 0.1},
        "force": {"kind": "constant", "fraction": 0.5},
        "shift": {"kind": "fuzzy", "min_shift_interval_s": 1.0},
        "sim": {"control_period_s": 0.01}, "duration_s": 60,
    })  # fmt: skip
    np.testing.assert_array_equal(trace["gear"], gear)
    for i in np.flatnonzero(np.diff(trace["gear"])) + 1:
        # The row of a shift already carries the new gear: its cadence is the
        # new ratio's at the unchanged speed (the Rust test
        # a_shift_changes_cadence_by_exactly_the_ratio_and_keeps_the_crank_angle
        # checks the instant itself).
        ratio = cogs[int(trace["gear"][i]) - 1] / 42
        expected = 60 * trace["speed_mps"][i] * ratio / (2 * np.pi * 0.325)
        assert trace["cadence_rpm"][i] == pytest.approx(expected, rel=1e-12)


def test_reproduce_writes_figures_metrics_and_report(tmp_path):
    metrics = reproduce(tmp_path)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 12
    assert all((tmp_path / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["checks"] == metrics["checks"]
    report = (tmp_path / "report.md").read_text()
    assert "| 4-9, 4-10 | overshoot | about 9 % |" in report
    assert "16 of 17 rows within their bands" in report
