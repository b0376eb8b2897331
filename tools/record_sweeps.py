"""Records finished ``velogym train --seeds`` sweeps for the docs: each sweep's
``sweep.json`` (what was asked for), ``summary.json`` (every seed, its
selected checkpoint's test-seed results with intervals, the baselines on the
same episodes) and every seed's validation log (``log.csv``, from which
``tools/learning_curves.py`` draws every seed's learning curves) into ``docs/training/sweeps-v<N>.json`` (N the sweeps' task
version), from which ``tools/readme_figures.py`` renders the ``training-vN``
block of ``docs/training.md``. Training is minutes a seed, so the docs render the
record rather than retrain.

    python tools/record_sweeps.py [--append] NAME=OUT [NAME=OUT ...]

``NAME`` is the row's label, ``OUT`` the sweep's ``--out`` folder. Each sweep
records the machine it was trained on (CPU, instruction set, cores); with
``--append`` the sweeps already recorded are kept and the new ones added after
them (a sweep of the same name is replaced).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from machine import cpu_model, instruction_set

ROOT = Path(__file__).resolve().parent.parent


def json_path(version: int) -> Path:
    """The record of the sweeps of task version ``version``."""
    return ROOT / "docs" / "training" / f"sweeps-v{version}.json"


def machine() -> dict:
    """This machine, as a sweep's record holds it."""
    return {"cpu": cpu_model(), "instruction_set": instruction_set(), "cores": os.cpu_count()}


def record(name: str, out: Path) -> dict:
    """The sweep's request, its summary, every seed's validation log and this machine."""
    from velogym.train.sweep import read_log, seed_folder

    sweep = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    logs = {str(s["seed"]): read_log(seed_folder(out, s["seed"])) for s in summary["per_seed"]}
    return {"name": name, "sweep": sweep, "summary": summary, "logs": logs, "machine": machine()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", metavar="NAME=OUT")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        help="the record to write (default: docs/training/sweeps-v<N>.json)",
    )
    parser.add_argument("--append", action="store_true",
                        help="keep the sweeps already recorded and add these after them")  # fmt: skip
    args = parser.parse_args(argv)
    rows = []
    for item in args.sweeps:
        name, sep, out = item.partition("=")
        if not sep or not (Path(out) / "summary.json").is_file():
            parser.error(f"{item!r}: expected NAME=OUT with OUT a finished sweep's folder")
        rows.append(record(name, Path(out)))
    versions = {int(r["summary"].get("task_version", 1)) for r in rows}
    if len(versions) != 1:
        parser.error(
            f"the sweeps are of task versions {sorted(versions)}; record one version at a time"
        )
    path = args.json or json_path(versions.pop())
    if args.append and path.is_file():
        old = json.loads(path.read_text(encoding="utf-8"))
        names = {r["name"] for r in rows}
        kept = [{**r, "machine": r.get("machine", old.get("machine"))}
                for r in old["sweeps"] if r["name"] not in names]  # fmt: skip
        rows = kept + rows
    doc = {"sweeps": rows}
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
