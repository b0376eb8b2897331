"""Measures ``velogym bench env`` (Ride-v1 and Ride-v2 side by side, and
issue 19's goals) and writes the measurement, with the machine it ran on,
to ``docs/benchmarks/bench-env.json``; ``tools/readme_figures.py`` renders
it into the ``bench-env`` block of ``docs/benchmarks.md`` and the
``bench-goals`` block of the README. Timings are minutes of a quiet
machine's time: run it there, then render::

    python tools/bench_table.py                 # about 4 minutes at the default 0.5 s runs
    python tools/readme_figures.py --block bench-env --block bench-goals

It prints the table as ``velogym bench env`` does.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from machine import cpu_model, instruction_set
from velogym import bench

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "benchmarks" / "bench-env.json"
#: The format of the file; readme_figures refuses others.
FORMAT = 1


def commit() -> str:
    """The checked-out commit, ``+`` if the work tree differs from it."""

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=False).stdout.strip()  # fmt: skip

    return git("rev-parse", "--short", "HEAD") + ("+" if git("status", "--porcelain") else "")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--seconds", type=float, default=0.5, help="length of each run (s)")
    parser.add_argument("--out", type=Path, default=OUT, help="the JSON file to write")
    parser.add_argument("--stress-rides", type=int, default=bench.STRESS_RIDES,
                        help=f"rides of the stress rows (default {bench.STRESS_RIDES})")  # fmt: skip
    args = parser.parse_args()
    bench.check_args("env", seconds=args.seconds)
    bench.check_args("stress", rides=args.stress_rides)
    load_before = os.getloadavg()
    results = bench.bench_env(seconds=args.seconds, stress_rides=args.stress_rides)
    bench.print_env_table(results)
    doc = {
        "format": FORMAT,
        "command": f"python tools/bench_table.py --seconds {args.seconds:g}"
        + (
            ""
            if args.stress_rides == bench.STRESS_RIDES
            else f" --stress-rides {args.stress_rides}"
        ),
        "stress_rides": args.stress_rides,
        "seconds": args.seconds,
        "runs": 5,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": commit(),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "simd": instruction_set(),
            "load_average_before": list(load_before),
            "load_average_after": list(os.getloadavg()),
        },
        "versions": {"python": platform.python_version(), "numpy": np.__version__},
        "sizes": list(results.sizes),
        "results": dict(results),
        "goals": bench.env_goals(results),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}; now: python tools/readme_figures.py --block bench-env "
          "--block bench-goals")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
