"""Measures the README's training table: each candidate trainer on Ride-v1 as
a ``velogym train --seeds`` sweep, side by side in one run, each seed given
the same wall-clock budget (its ``--steps`` set from a short measurement of
its rate), and writes every sweep's summary to ``docs/training/train-table.json``
(``tools/readme_figures.py`` renders the README's block from it).

    python tools/train_table.py                    # 3 seeds, 200 s a seed
    python tools/train_table.py --seeds 1 --seconds 60 --out /tmp/pilot --json /tmp/pilot.json

Needs the ``train`` extra. On 2 cores it takes about
candidates x seeds x (seconds + 40 s); run nothing else meanwhile.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

from machine import cpu_model, instruction_set
from velogym import train
from velogym.train.bench import bench_sb3
from velogym.train.sweep import SelectionRule, sweep_document

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "docs" / "training" / "train-table.json"

#: (name, --backend, --envs, --set overrides, --eval-every): the candidates measured.
CANDIDATES = (
    ("SB3, classic: 16 envs x 256 steps, minibatch 1024, 10 epochs, lr 3e-4", "sb3", 16,
     {"n_steps": 256, "batch_size": 1024, "n_epochs": 10, "learning_rate": 3e-4}, 100_000),
    ("SB3: 512 envs x 32 steps, minibatch 8192, 2 epochs, lr 1e-3", "sb3", 512,
     {"n_steps": 32, "batch_size": 8192, "n_epochs": 2, "learning_rate": 1e-3}, 500_000),
    ("SBX (JAX): 512 envs x 32 steps, minibatch 8192, 2 epochs, lr 1e-3", "sbx", 512,
     {"n_steps": 32, "batch_size": 8192, "n_epochs": 2, "learning_rate": 1e-3}, 500_000),
)  # fmt: skip


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=200.0, help="wall-clock budget a seed")
    parser.add_argument("--out", default="out/train-table")
    parser.add_argument("--json", default=str(JSON))
    parser.add_argument("--only", type=int, nargs="*", help="candidate indices to run")
    parser.add_argument("--summarize", action="store_true",
                        help="train nothing: choose, evaluate and summarize the seeds in --out "
                        "again, with the steps recorded in --json")  # fmt: skip
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)  # as velogym train (--torch-threads 1)
    chosen = [(k, c) for k, c in enumerate(CANDIDATES) if not args.only or k in args.only]
    seeds = list(range(args.seeds))
    configs = {}
    for k, (_name, backend, envs, overrides, eval_every) in chosen:
        cfg = train.TrainConfig(task="ride", algo="ppo", out=Path(args.out) / f"candidate-{k}",
                                steps=0, envs=envs, eval_every=eval_every, quiet=True,
                                overrides=dict(overrides), backend=backend)  # fmt: skip
        configs[k] = cfg
    steps: dict[int, list[int]] = {k: [] for k, _ in chosen}
    # Round robin (seed 0 of every candidate, then seed 1, ...), so that the machine's load
    # weighs on every candidate alike; each run's --steps from its rate measured just before.
    if args.summarize:
        recorded = json.loads(Path(args.json).read_text(encoding="utf-8"))["candidates"]
        steps = {k: next(c["steps"] for c in recorded if c["name"] == name)
                 for k, (name, *_rest) in chosen}  # fmt: skip
    for seed in [] if args.summarize else seeds:
        for k, (name, backend, envs, overrides, _) in chosen:
            rate = bench_sb3("ride", "ppo", envs, overrides, 8.0, seed, backend)["steps_per_s"]
            rollout = envs * overrides.get("n_steps", train.PPO_DEFAULTS["n_steps"])
            n = max(rollout, int(rate * args.seconds) // rollout * rollout)
            steps[k].append(n)
            print(f"{name}, seed {seed}: {rate:,.0f} env-steps/s, {n:,} steps", flush=True)
            cfg = dataclasses.replace(configs[k], steps=n, seed=seed, final_evaluation=False,
                                      out=configs[k].out / f"seed-{seed}")  # fmt: skip
            train.train(cfg, say=lambda _t: None)
    rows = []
    for k, (name, backend, envs, overrides, eval_every) in chosen:
        # Every seed is trained: the sweep only chooses, evaluates and summarizes.
        cfg = dataclasses.replace(configs[k], steps=max(steps[k]), resume=True)
        (cfg.out / "sweep.json").write_text(
            json.dumps(sweep_document(cfg, seeds, SelectionRule(), ray=False)), "utf-8"
        )
        result = train.train_seeds(cfg, seeds, say=lambda _t: None)
        print(result.table, flush=True)
        rows.append({"name": name, "backend": backend, "envs": envs, "overrides": overrides,
                     "steps": steps[k], "eval_every": eval_every, "summary": result.summary})  # fmt: skip
    doc = {"task": "ride", "algorithm": "PPO", "backend": "sb3", "seconds_per_seed": args.seconds,
           "machine": {"cpu": cpu_model(), "instruction_set": instruction_set(),
                       "cores": os.cpu_count()}, "candidates": rows}  # fmt: skip
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
