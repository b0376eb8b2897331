"""Records the stress-aware choice of checkpoints (``velogym.train.stress_selection``)
over finished sweeps for the docs: every seed's candidates with their validation
score and stress-validation failures, the classical baseline's on the same rides,
each seed's choice with its test results on the suite and, with ``--stress``, its
``velogym stress`` failures on the stress test's own rides (seeds 0 on) with
their paired comparison with the baseline's on those rides, and the
choice over all the sweeps' seeds. ``tools/readme_figures.py`` renders the record
(``docs/training/reselection-v<N>.json``) in ``docs/training.md``.

    python tools/reselect_by_stress.py [--rides 1000] [--stress 2000] [--json PATH] NAME=OUT ...

``NAME`` is a sweep's name in ``docs/training/sweeps-v<N>.json``, ``OUT`` its
``--out`` folder, which must still hold every seed's checkpoints.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from record_sweeps import ROOT, machine
from velogym.train.checkpoints import checkpoint_name
from velogym.train.reselection import reselect
from velogym.train.stress_selection import (
    STRESS_BASELINE,
    StressRule,
    failures_of,
    paired_against,
    stress_run,
)


def json_path(version: int) -> Path:
    return ROOT / "docs" / "training" / f"reselection-v{version}.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", metavar="NAME=OUT")
    parser.add_argument("--rides", type=int, default=StressRule.rides,
                        help="stress-validation rides per candidate (default %(default)s)")  # fmt: skip
    parser.add_argument("--stress", type=int, default=0, metavar="RIDES",
                        help="also stress-test every seed's choice on the stress test's rides")  # fmt: skip
    parser.add_argument("--json", type=Path, default=None,
                        help="the record to write (default: docs/training/reselection-v<N>.json)")  # fmt: skip
    args = parser.parse_args(argv)
    rule = StressRule(rides=args.rides)
    sweeps, folders = [], {}
    for item in args.sweeps:
        name, sep, out = item.partition("=")
        if not sep or not (Path(out) / "summary.json").is_file():
            parser.error(f"{item!r}: expected NAME=OUT with OUT a finished sweep's folder")
        folders[name] = Path(out)
        sweeps.append({"name": name, **reselect(Path(out), rule)})
    kinds = {(s["task"], s["task_version"]) for s in sweeps}
    if len(kinds) != 1:
        parser.error(f"the sweeps are of tasks and versions {sorted(kinds)}; one at a time")
    task, version = kinds.pop()
    if args.stress:
        from velogym.train.sweep import seed_folder

        name = STRESS_BASELINE[task]  # the same rides for every sweep: ridden once
        tested = stress_run(task, name, args.stress, version)
        baseline = {"rides": args.stress, "baseline": {name: failures_of(tested.report)}}
        for sweep in sweeps:
            out = folders[sweep["name"]]
            for seed in sweep["per_seed"]:
                if seed["chosen_step"] is not None:
                    policy = (seed_folder(out, seed["seed"]) / "checkpoints"
                              / checkpoint_name(seed["chosen_step"]) / "policy.npz")  # fmt: skip
                    run = stress_run(task, str(policy), args.stress, version)
                    seed["stress"] = failures_of(run.report)
                    seed["stress_paired"] = paired_against(run, tested)
            sweep["stress"] = baseline
    scores = [(c["val_score"], sweep["name"], seed["seed"]) for sweep in sweeps
              for seed in sweep["per_seed"] for c in seed["candidates"]
              if c["step"] == seed["chosen_step"]]  # fmt: skip
    best = max(scores, default=None)
    doc = {"rule": rule.to_json(), "sweeps": sweeps,
           "chosen": best and {"sweep": best[1], "seed": best[2]},
           "machine": machine()}  # fmt: skip
    path = args.json or json_path(version)
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
