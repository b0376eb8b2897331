"""A Ray Tune grid over two PPO hyperparameters, the learning rate and the
entropy coefficient, on a velogym task; every trial is RLlib PPO built by
:func:`velogym.rllib.ppo_config` (the native vector env, velogym's PPO
defaults, normalized observations).

    python examples/tune_sweep.py --task shift --iterations 50
    python examples/tune_sweep.py --task ride --lr 1e-4 3e-4 1e-3 --entropy 0 0.001 0.01 \\
        --iterations 200 --env-runners 4 --envs-per-runner 64

Each trial trains for ``--iterations`` PPO iterations of ``--train-batch``
env-steps; the trials are ranked by their last iteration's
``env_runners/episode_return_mean`` (RLlib's moving mean of the training
episodes' returns: higher is better), and the table of trials and the best
one are printed. Tune writes each trial's results under ``--storage``/``--name``.
Needs ``pip install 'velogym[ray]'``.

On a cluster: install the same velogym with the ``ray`` extra on every node,
start Ray (``ray start --head`` on one node, ``ray start --address=HEAD:6379``
on the others), then run this script on a node of the cluster with
``--address auto`` (or from outside it with ``--address ray://HEAD:10001``).
Tune spreads the trials over the nodes, each reserving 1 CPU for its learner
and 1 per env runner (``--max-concurrent`` caps how many run at once), and
``--storage`` must be a folder every node sees (NFS) or a URI such as
``s3://bucket/velogym-tune``, where the trials' results are gathered.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

#: The metric the trials are ranked by (higher is better).
METRIC = "env_runners/episode_return_mean"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="A Ray Tune grid of RLlib PPO on a velogym task: learning rate x entropy "
        "coefficient.",
    )
    parser.add_argument("--task", default="shift", help="cadence, shift or ride (default shift)")
    parser.add_argument("--lr", type=float, nargs="+", default=[1e-4, 3e-4, 1e-3],
                        help="learning rates of the grid (default 1e-4 3e-4 1e-3)")  # fmt: skip
    parser.add_argument("--entropy", type=float, nargs="+", default=[0.0, 0.001, 0.01],
                        help="entropy coefficients of the grid (default 0 0.001 0.01)")  # fmt: skip
    parser.add_argument("--iterations", type=int, default=20,
                        help="PPO iterations per trial (default 20)")  # fmt: skip
    parser.add_argument("--train-batch", type=int, default=4096,
                        help="env-steps per iteration (default 4096)")  # fmt: skip
    parser.add_argument("--env-runners", type=int, default=1,
                        help="remote env runners per trial (default 1; 0: in the trial's process)")  # fmt: skip
    parser.add_argument("--envs-per-runner", type=int, default=16,
                        help="native sub-envs per env runner (default 16)")  # fmt: skip
    parser.add_argument("--max-episode-steps", type=int, default=None,
                        help="episode horizon (default the task's, 6000 steps of 0.1 s)")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="every trial's seed (default 0)")
    parser.add_argument("--max-concurrent", type=int, default=0,
                        help="trials at once (default 0: as many as the CPUs allow)")  # fmt: skip
    parser.add_argument("--storage", default="out/tune",
                        help="where Tune writes the trials' results (default out/tune)")  # fmt: skip
    parser.add_argument("--name", default="velogym-ppo-grid", help="the experiment's folder name")
    parser.add_argument("--address", default=None,
                        help="a Ray cluster (auto, HOST:PORT, ray://HOST:10001); default: the "
                        "runtime already up in this process, else a local one")  # fmt: skip
    return parser


def _check(args: argparse.Namespace) -> None:
    """Refuse budgets that cannot run (argparse's error: exit 2)."""
    for option, value, low in (("--iterations", args.iterations, 1),
                               ("--train-batch", args.train_batch, 1),
                               ("--env-runners", args.env_runners, 0),
                               ("--envs-per-runner", args.envs_per_runner, 1),
                               ("--max-concurrent", args.max_concurrent, 0)):  # fmt: skip
        if value < low:
            build_parser().error(f"{option} = {value}: expected an integer >= {low}")
    if args.max_episode_steps is not None and args.max_episode_steps < 1:
        build_parser().error(f"--max-episode-steps = {args.max_episode_steps}: expected >= 1")
    for option, values in (("--lr", args.lr), ("--entropy", args.entropy)):
        if any(not (v >= 0) for v in values) or (option == "--lr" and 0 in values):
            build_parser().error(f"{option} {values}: expected positive learning rates and "
                                 "entropy coefficients >= 0")  # fmt: skip


def sweep(args: argparse.Namespace) -> Any:
    """Run the grid (Ray must be up); Tune's ``ResultGrid``."""
    from ray import tune
    from velogym import rllib

    env_kwargs = {}
    if args.max_episode_steps is not None:
        env_kwargs["max_episode_steps"] = args.max_episode_steps
    config = rllib.ppo_config(args.task, env_runners=args.env_runners,
                              envs_per_runner=args.envs_per_runner, env_kwargs=env_kwargs,
                              seed=args.seed,
                              hyperparameters={"train_batch_size_per_learner": args.train_batch})  # fmt: skip
    config.training(lr=tune.grid_search(list(args.lr)),
                    entropy_coeff=tune.grid_search(list(args.entropy)))  # fmt: skip
    tune_config = tune.TuneConfig(metric=METRIC, mode="max",
                                  max_concurrent_trials=args.max_concurrent or None)  # fmt: skip
    run_config = tune.RunConfig(name=args.name, storage_path=os.path.abspath(args.storage),
                                stop={"training_iteration": args.iterations}, verbose=0)  # fmt: skip
    # The class, not "PPO": Tune would look the name up by importing every RLlib algorithm.
    tuner = tune.Tuner(config.algo_class, param_space=config, tune_config=tune_config,
                       run_config=run_config)  # fmt: skip
    return tuner.fit()


def _metric(result: Any) -> float:
    value = result.metrics.get("env_runners", {}).get("episode_return_mean")
    return float("nan") if value is None else float(value)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep and print every trial and the best one; 1 if a trial failed."""
    args = build_parser().parse_args(argv)
    _check(args)
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(address=args.address, include_dashboard=False)
    try:
        results = sweep(args)
    finally:
        if started:
            ray.shutdown()
    print(f"{'lr':>10} {'entropy':>10} {'iterations':>10} {'episode return':>15}")
    for result in results:
        cfg = result.config
        print(f"{cfg['lr']:>10g} {cfg['entropy_coeff']:>10g} "
              f"{result.metrics.get('training_iteration', 0):>10} {_metric(result):>15.2f}")  # fmt: skip
    if results.errors:
        print(f"{len(results.errors)} trial(s) failed: {results.errors[0]}", file=sys.stderr)
        return 1
    best = results.get_best_result()
    print(f"best: lr {best.config['lr']:g}, entropy_coeff {best.config['entropy_coeff']:g}: "
          f"{METRIC} {_metric(best):.2f} after {best.metrics['training_iteration']} iterations "
          f"({best.path})")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
