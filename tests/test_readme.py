"""The README's measured tables come from the code: regenerating them gives
the README's text (tools/readme_figures.py --check), and a number that
drifts from the code fails the check."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TOOL = ROOT / "tools" / "readme_figures.py"
#: The blocks that are quick to recompute (the suite table needs an evaluation).
QUICK = ["--block", "thesis-table", "--block", "measured-figures"]


def run_tool(*args):
    return subprocess.run([sys.executable, str(TOOL), *args], capture_output=True, text=True,
                          check=False)  # fmt: skip


#: The blocks in groups of about a minute's computing each, so that pytest-xdist's workers
#: share them (all of them in one process took 4.5 minutes); blocks that read the same
#: cached evaluation stay together.
GROUPS = [
    ("suite-table",),
    ("agent-ride",),
    ("suite-table-v2", "stress-v2"),
    ("suite-table-v3", "thesis-table", "measured-figures", "training-table", "training-v2",
     "training-v3", "training-shift-v3", "reselection-v3", "reselection-paired-v3", "shift-floor",
     "bench-env-2026-12-18", "bench-env", "bench-goals"),
    ("agent-ride-v3", "cadence-by-scenario", "force-by-scenario", "stress-targets"),
    ("return-terms-v3", "agent-shift-v3"),
]  # fmt: skip


def test_the_groups_hold_every_block_once():
    spec = importlib.util.spec_from_file_location("readme_figures", TOOL)
    sys.path.insert(0, str(TOOL.parent))
    try:
        tool = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tool)
    finally:
        sys.path.remove(str(TOOL.parent))
    grouped = [name for group in GROUPS for name in group]
    assert sorted(grouped) == sorted(tool.BLOCKS)


@pytest.mark.parametrize("group", GROUPS, ids=lambda group: group[0])
def test_every_measured_table_is_what_the_code_gives(group):
    result = run_tool("--check", *(arg for name in group for arg in ("--block", name)))
    assert result.returncode == 0, result.stderr


def test_a_number_drifting_from_the_code_fails_the_check(tmp_path):
    blocks = run_tool("--print", *QUICK)
    assert blocks.returncode == 0, blocks.stderr
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{blocks.stdout}\ntext after\n", encoding="utf-8")
    assert run_tool("--check", "--readme", str(readme), *QUICK).returncode == 0
    for old, new in [("| 9.2 s |", "| 9.3 s |"), ("1.84 rpm", "1.8 rpm"), ("5.6e-5", "5.5e-5")]:
        assert old in blocks.stdout, old
        readme.write_text(f"# title\n\n{blocks.stdout.replace(old, new, 1)}\n", encoding="utf-8")
        result = run_tool("--check", "--readme", str(readme), *QUICK)
        assert result.returncode == 1, (old, result.stderr)
        assert new.strip("| ") in result.stderr


def test_a_missing_block_fails_the_check(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# a README without the measured tables\n", encoding="utf-8")
    result = run_tool("--check", "--readme", str(readme), *QUICK)
    assert result.returncode == 1
    assert "thesis-table" in result.stderr
