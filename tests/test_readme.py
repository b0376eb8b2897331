"""The README's measured tables come from the code: regenerating them gives
the README's text."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_suite_table_is_what_evaluate_gives():
    result = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "readme_figures.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
