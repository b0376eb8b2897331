"""Records finished ``velogym train --seeds`` sweeps for the docs: each sweep's
``sweep.json`` (what was asked for), ``summary.json`` (every seed, its
selected checkpoint's test-seed results with intervals, the baselines on the
same episodes) and every seed's validation log (``log.csv``, from which
``tools/learning_curves.py`` draws every seed's learning curves) into ``docs/training/sweeps-v<N>.json`` (N the sweeps' task
version), from which ``tools/readme_figures.py`` renders the ``training-vN``
block of ``docs/training.md``. Training is minutes a seed, so the docs render the
record rather than retrain.

    python tools/record_sweeps.py [--append] [--stress RIDES] NAME=OUT [NAME=OUT ...]

``NAME`` is the row's label, ``OUT`` the sweep's ``--out`` folder. Each sweep
records the machine it was trained on (CPU, instruction set, cores); with
``--append`` the sweeps already recorded are kept and the new ones added after
them (a sweep of the same name is replaced where it stands). With ``--stress``
every seed's selected checkpoint (``seed-K/selected/policy.npz``) and the
task's classical baseline (``pid-both`` on Ride) ride ``velogym stress``'s
``RIDES`` harsh rides, and their failure rates are recorded beside the test
seeds' results (issue 20's stress goals are for every seed, not only the
shipped one).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from machine import cpu_model, instruction_set
from velogym.train.stress_selection import STRESS_BASELINE, stress_failures

ROOT = Path(__file__).resolve().parent.parent


def json_path(version: int, task: str = "ride") -> Path:
    """The record of the sweeps of ``task`` version ``version``: ``sweeps-v<N>.json`` for
    Ride, ``sweeps-<task>-v<N>.json`` for the others."""
    stem = f"sweeps-v{version}" if task == "ride" else f"sweeps-{task}-v{version}"
    return ROOT / "docs" / "training" / f"{stem}.json"


def machine() -> dict:
    """This machine, as a sweep's record holds it."""
    return {"cpu": cpu_model(), "instruction_set": instruction_set(), "cores": os.cpu_count()}


def record(name: str, out: Path, stress_rides: int = 0) -> dict:
    """The sweep's request, its summary, every seed's validation log and this machine;
    with ``stress_rides``, the stress failures of every seed's selected checkpoint and
    of the baseline."""
    from velogym.train.sweep import read_log, seed_folder

    sweep = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    logs = {str(s["seed"]): read_log(seed_folder(out, s["seed"])) for s in summary["per_seed"]}
    entry = {"name": name, "sweep": sweep, "summary": summary, "logs": logs, "machine": machine()}
    if stress_rides:
        task, version = summary["task"], int(summary.get("task_version", 1))
        baseline = STRESS_BASELINE[task]
        entry["stress"] = {
            "rides": stress_rides,
            "per_seed": {str(s["seed"]): stress_failures(
                task, str(seed_folder(out, s["seed"]) / "selected" / "policy.npz"),
                stress_rides, version) for s in summary["per_seed"]},
            "baseline": {baseline: stress_failures(task, baseline, stress_rides, version)},
        }  # fmt: skip
    return entry


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", metavar="NAME=OUT")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        help="the record to write (default: docs/training/sweeps-v<N>.json for Ride, "
        "sweeps-<task>-v<N>.json for the others)",
    )
    parser.add_argument("--append", action="store_true",
                        help="keep the sweeps already recorded and add these after them")  # fmt: skip
    parser.add_argument("--stress", type=int, default=0, metavar="RIDES",
                        help="also stress-test every seed's selected checkpoint on RIDES rides")  # fmt: skip
    args = parser.parse_args(argv)
    rows = []
    for item in args.sweeps:
        name, sep, out = item.partition("=")
        if not sep or not (Path(out) / "summary.json").is_file():
            parser.error(f"{item!r}: expected NAME=OUT with OUT a finished sweep's folder")
        rows.append(record(name, Path(out), args.stress))
    kinds = {(r["summary"]["task"], int(r["summary"].get("task_version", 1))) for r in rows}
    if len(kinds) != 1:
        parser.error(f"the sweeps are of tasks and versions {sorted(kinds)}; record one task "
                     "version at a time")  # fmt: skip
    task, version = kinds.pop()
    path = args.json or json_path(version, task)
    if args.append and path.is_file():
        old = json.loads(path.read_text(encoding="utf-8"))
        new = {r["name"]: r for r in rows}
        kept = [new.pop(r["name"], {**r, "machine": r.get("machine", old.get("machine"))})
                for r in old["sweeps"]]  # fmt: skip
        rows = kept + list(new.values())
    doc = {"sweeps": rows}
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
