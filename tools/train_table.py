"""Measures the README's training table: each candidate trainer on Ride-v1 as
a ``velogym train --seeds`` sweep, side by side in one run, each seed given
the same wall-clock budget (its ``--steps`` set from a short measurement of
its rate), and writes every sweep's summary to ``docs/training/train-table.json``
(``tools/readme_figures.py`` renders the README's block from it).

    python tools/train_table.py                    # 3 seeds, 150 s a seed
    python tools/train_table.py --seeds 1 --seconds 60 --out /tmp/pilot --json /tmp/pilot.json

Needs the ``train`` extra. On 2 cores it takes about
candidates x seeds x (seconds + 40 s); run nothing else meanwhile.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

from velogym import train
from velogym.train.bench import bench_sb3

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "docs" / "training" / "train-table.json"

#: (name, --backend, --envs, --set overrides, --eval-every): the candidates measured.
CANDIDATES = (
    ("SB3, classic: 16 envs x 256 steps, minibatch 1024, 10 epochs", "sb3", 16,
     {"n_steps": 256, "batch_size": 1024, "n_epochs": 10}, 100_000),
    ("SB3: 512 envs x 32 steps, minibatch 8192, 2 epochs", "sb3", 512,
     {"n_steps": 32, "batch_size": 8192, "n_epochs": 2}, 500_000),
    ("SBX (JAX): 512 envs x 32 steps, minibatch 8192, 2 epochs", "sbx", 512,
     {"n_steps": 32, "batch_size": 8192, "n_epochs": 2}, 500_000),
    ("SB3: 256 envs x 64 steps, minibatch 4096, 4 epochs", "sb3", 256,
     {"n_steps": 64, "batch_size": 4096, "n_epochs": 4}, 500_000),
)  # fmt: skip


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def instruction_set() -> str:
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags")).split()  # fmt: skip
    except (OSError, StopIteration):
        return "unknown"
    return "AVX-512" if "avx512f" in flags else ("AVX2" if "avx2" in flags else "SSE")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=150.0, help="wall-clock budget a seed")
    parser.add_argument("--out", default="out/train-table")
    parser.add_argument("--json", default=str(JSON))
    parser.add_argument("--only", type=int, nargs="*", help="candidate indices to run")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)  # as velogym train (--torch-threads 1)
    rows = []
    for k, (name, backend, envs, overrides, eval_every) in enumerate(CANDIDATES):
        if args.only and k not in args.only:
            continue
        rate = bench_sb3("ride", "ppo", envs, overrides, 8.0, 0, backend)["steps_per_s"]
        rollout = envs * overrides.get("n_steps", train.PPO_DEFAULTS["n_steps"])
        steps = max(rollout, int(rate * args.seconds) // rollout * rollout)
        cfg = train.TrainConfig(task="ride", algo="ppo", out=Path(args.out) / f"candidate-{k}",
                                steps=steps, envs=envs, eval_every=eval_every, quiet=True,
                                overrides=dict(overrides), backend=backend)  # fmt: skip
        print(f"{name}: {rate:,.0f} env-steps/s measured, {steps:,} steps a seed", flush=True)
        t0 = time.perf_counter()
        result = train.train_seeds(cfg, list(range(args.seeds)), say=lambda _t: None)
        print(result.table, f"({time.perf_counter() - t0:.0f} s)", flush=True)
        rows.append({"name": name, "backend": backend, "envs": envs, "overrides": overrides, "steps": steps,
                     "eval_every": eval_every, "summary": result.summary})  # fmt: skip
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
