"""``tools/record_sweeps.py``: a re-recorded sweep keeps its place, and ``--stress``
records every seed's stress failures beside the baseline's, which the docs' sweep
block renders."""

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pytest
from velogym import agents
from velogym.train.sweep import LOG_COLUMNS

ROOT = Path(__file__).resolve().parent.parent


def _tool(name: str):
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(ROOT / "tools"))


def fake_sweep(folder: Path, seeds=(0, 1)) -> Path:
    """A finished sweep's files, each seed's selected policy the shipped agent-ride-v3."""
    per_seed = [{"seed": s, "test": {}} for s in seeds]
    folder.mkdir()
    (folder / "sweep.json").write_text("{}", encoding="utf-8")
    summary = {"task": "ride", "task_version": 3, "per_seed": per_seed}
    (folder / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    for s in seeds:
        (folder / f"seed-{s}" / "selected").mkdir(parents=True)
        (folder / f"seed-{s}" / "log.csv").write_text(
            ",".join(LOG_COLUMNS) + "\n", encoding="utf-8"
        )
        shutil.copy(agents.path("agent-ride-v3"), folder / f"seed-{s}" / "selected" / "policy.npz")
    return folder


def test_a_re_recorded_sweep_keeps_its_place_and_gets_its_stress(tmp_path):
    record = _tool("record_sweeps")
    out = fake_sweep(tmp_path / "b")
    doc = tmp_path / "sweeps.json"
    first = [
        {"name": n, "machine": {"cpu": "x", "instruction_set": "y", "cores": 2}} for n in "abc"
    ]
    doc.write_text(json.dumps({"sweeps": first}), encoding="utf-8")
    assert record.main(["--append", "--stress", "8", "--json", str(doc), f"b={out}"]) == 0
    sweeps = json.loads(doc.read_text(encoding="utf-8"))["sweeps"]
    assert [s["name"] for s in sweeps] == ["a", "b", "c"]
    stress = sweeps[1]["stress"]
    assert stress["rides"] == 8 and set(stress["per_seed"]) == {"0", "1"}
    assert set(stress["baseline"]) == {"pid-both"}
    # both seeds are the same policy on the same rides: the same failures
    assert stress["per_seed"]["0"] == stress["per_seed"]["1"]
    for failure in [*stress["per_seed"]["0"].values(), *stress["baseline"]["pid-both"].values()]:
        assert 0.0 <= failure["lo"] <= failure["rate"] <= failure["hi"] <= 1.0
    lines = _tool("readme_figures").sweep_stress({"sweeps": sweeps})
    assert (
        lines[0] == "| run | seed | stalled | fail_cadence | fail_chatter | fail_force_saturated |"
    )
    assert [line.split(" | ")[:2] for line in lines[2:4]] == [["| b", "0"], ["| b", "1"]]
    assert lines[4].startswith("| pid-both (baseline) | |")
    assert "8 rides of the harsh profile" in lines[-2]


def test_a_folder_that_is_not_a_finished_sweep_is_refused(tmp_path, capsys):
    record = _tool("record_sweeps")
    with pytest.raises(SystemExit) as err:
        record.main(["--json", str(tmp_path / "s.json"), f"x={tmp_path}"])
    assert err.value.code == 2
    assert "expected NAME=OUT with OUT a finished sweep's folder" in capsys.readouterr().err
