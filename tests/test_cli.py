"""The velogym command line: simulate and power-curve."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest
import velogym
from velogym.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "velogym.cli", *args], capture_output=True, text=True, check=False
    )


def test_simulate_writes_the_csv_and_plot(tmp_path):
    out, plot = tmp_path / "trace.csv", tmp_path / "trace.png"
    result = run_cli("simulate", str(ROOT / "examples/hilly_ride.toml"),
                     "--out", str(out), "--plot", str(plot))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "distance" in result.stdout
    with out.open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(velogym.TRACE_COLUMNS)
    assert len(rows) == 1 + 3001
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.csv", "trace.png"]


def test_csv_matches_the_python_api(tmp_path):
    out = tmp_path / "t.csv"
    assert (
        main(["simulate", str(ROOT / "examples/thesis_uncontrolled.json"), "--out", str(out)]) == 0
    )
    trace = velogym.simulate(ROOT / "examples/thesis_uncontrolled.json")
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert [float(r["cadence_rpm"]) for r in rows] == trace["cadence_rpm"].tolist()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[drivetrain]\nwheel_radius_m = 0\n", "drivetrain.wheel_radius_m = 0"),
        ("[rider]\nmass_kg = -5\n", "rider.mass_kg = -5"),
        ("surprise = 1\n", "unknown field `surprise`"),
        ("[course]\nkind = 'gpx'\npath = 'nowhere.gpx'\n", "nowhere.gpx"),
    ],
)
def test_bad_scenario_exits_2_with_a_message_and_no_file(tmp_path, text, needle):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    out, plot = tmp_path / "trace.csv", tmp_path / "trace.png"
    result = run_cli("simulate", str(scenario), "--out", str(out), "--plot", str(plot))
    assert result.returncode == 2
    assert needle in result.stderr and "bad.toml" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_scenario_file_exits_2(tmp_path):
    result = run_cli("simulate", str(tmp_path / "none.toml"), "--out", str(tmp_path / "t.csv"))
    assert result.returncode == 2
    assert "none.toml" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_power_curve_prints_and_plots(tmp_path, capsys):
    plot = tmp_path / "pc.png"
    assert main(["power-curve", "--plot", str(plot)]) == 0
    text = capsys.readouterr().out
    assert "roadster" in text and "ultimate_hpv" in text
    assert plot.stat().st_size > 10_000
