"""The ``velogym`` command line.

| command | does |
| --- | --- |
| ``simulate SCENARIO --out trace.csv [--plot p.png]`` | one scenario file, its trace as CSV |
| ``power-curve [--plot p.png]`` | resistive power against speed for the presets |
| ``reproduce [--out DIR]`` | the thesis's chapter 4: figures, metrics.json, report.md |
| ``evaluate --task T --policy P [--compare P2 ...] [--suite S / --scenario FILE] [--vecnormalize PATH] [--env-kwargs JSON] [--ray [ADDRESS]]`` | policies on a benchmark suite: results.json, episodes.csv, plots; a ``.zip`` model with what it was trained with (:mod:`~velogym.policies.model_files`); with ``--ray`` the batches run as Ray tasks (the ``ray`` extra) |
| ``stress --task T --policy P --rides N [--profile harsh] [--ray [ADDRESS]]`` | rides from a harsh distribution: failure rates, percentiles, worst rides; ``--ray`` as for evaluate |
| ``train --task T --algo ppo/sac [--backend sb3/sbx/rllib] [--seeds N [--ray [ADDRESS]]] [--steps N] [--out DIR] [--resume]`` | Stable-Baselines3 (the ``train`` extra), SBX (the ``sbx`` extra) or RLlib PPO (the ``ray`` extra) training with validation, checkpoints, a log, a learning curve and a final comparison; ``--seeds``: several seeds, each one's checkpoint chosen by a recorded rule, and a summary (:mod:`velogym.train`) |
| ``bench fuzzy / env / suite / stress / ray / train`` | throughput figures (``ray``: stress through Ray against local, and RLlib's sampling) |

Bad input (a ``ValueError`` or ``OSError``: a scenario field, a numeric
option outside its range, an output that is an input) prints one line
``velogym: error: ...`` on stderr and exits with status 2, with nothing
written. An unexpected internal error prints one line asking for a report
and exits with status 70 (``VELOGYM_DEBUG=1`` prints the traceback too).

Outputs (``velogym.output``): a command's files are written all or nothing
(temporary files renamed into place when every output is complete; output
folders built beside their target and renamed into place), created with
the user's umask; an output that resolves to an input is refused; pipes,
devices and ``-`` (stdout) are written directly, and the summary then goes
to stderr.

SIGINT / SIGTERM stop any command within half a second, remove its
temporary files, print one line and exit with 130 / 143; previous outputs
are left as they were. ``stress`` writes a partial report first (if a
ride finished; a policy blocked in ``predict`` holds it at most
``velogym.stress.STOP_GRACE_S``); ``train`` finishes the update in progress
and writes a checkpoint first.
"""

from __future__ import annotations

import argparse
import os
import sys

from velogym import _core, output
from velogym.agents import AGENTS
from velogym.cli.commands import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    _add_model_options,
    _add_ray_option,
    cmd_bench,
    cmd_evaluate,
    cmd_power_curve,
    cmd_reproduce,
    cmd_simulate,
    cmd_train,
)
from velogym.cli.stress_command import cmd_stress
from velogym.policies.loading import BASELINES


def _add_task_version(parser: argparse.ArgumentParser, default: str) -> None:
    from velogym import evaluation

    parser.add_argument("--task-version", type=int, default=None, choices=evaluation.VERSIONS,
                        help=f"the task version (default: {default}; v2 prices bursts, "
                        "reversals and force dithering)")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="velogym", description=__doc__)
    parser.add_argument("--version", action="version", version=_core.__version__)
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run a scenario file and write its trace as CSV")
    sim.add_argument("scenario", help="a .toml or .json scenario file")
    sim.add_argument("--out", required=True, help="CSV trace to write")
    sim.add_argument("--plot", help="PNG of speed, cadence, grade, gear and power")
    sim.set_defaults(run=cmd_simulate)

    pc = sub.add_parser("power-curve", help="resistive power against speed for the presets")
    pc.add_argument("--plot", help="PNG to write (thesis Figure 4-3)")
    pc.add_argument("--max-speed", type=float, default=20.0, help="m/s (default 20)")
    pc.add_argument("--step", type=float, default=0.5, help="m/s (default 0.5)")
    pc.set_defaults(run=cmd_power_curve)

    rep = sub.add_parser(
        "reproduce", help="the thesis's chapter 4: figures, metrics.json, report.md"
    )
    rep.add_argument("--out", default="out/reproduce", help="folder (default out/reproduce)")
    rep.set_defaults(run=cmd_reproduce)

    from velogym.train import config as train_config
    from velogym.train import recipes as train_recipes

    tasks = list(train_config.TASKS)
    ev = sub.add_parser(
        "evaluate",
        help="policies on a benchmark suite: metrics, bootstrap CIs, normalized score, plots",
        description="Evaluate a policy (and others to compare) on every episode of a benchmark "
        "suite for a task. Writes results.json, episodes.csv, cadence_error.png, "
        "example_ride.png and pareto.png into --out (replaced only when complete) and prints "
        "a table (the score: the IQM over scenarios of the per-scenario normalized scores). "
        "The normalized score is 0 for the constant policy and 100 for the task's fuzzy "
        "baseline (cadence: fuzzy-force, shift: fuzzy-shift, ride: fuzzy-both); both are run "
        "when not asked for.",
    )
    policy_help = (f"a baseline ({', '.join(BASELINES)}); a shipped agent ({', '.join(AGENTS)}); a "
                   "Stable-Baselines3 or sb3-contrib model path/model.zip (what it was trained with is found in "
                   "velogym train's and RL Zoo's folders: --vecnormalize, --env-kwargs); "
                   "or a policy of your own as module:attr or path/to/file.py:attr")  # fmt: skip
    ev.add_argument("--task", required=True, choices=tasks,
                    help="the task (velogym/<Task>-v<--task-version>)")  # fmt: skip
    _add_task_version(ev, "the version the trained policies were trained on, else 1")
    ev.add_argument("--policy", required=True, help=f"the policy to evaluate: {policy_help}")
    ev.add_argument("--compare", nargs="+", action="extend", default=[], metavar="POLICY",
                    help="more policies to compare with it (same forms)")  # fmt: skip
    where = ev.add_mutually_exclusive_group()
    where.add_argument("--suite", default=None,
                       help="benchmark suite (default standard-v1)")  # fmt: skip
    where.add_argument("--scenario", metavar="FILE",
                       help="one scenario file instead of a suite (suite format, or a worst "
                       "ride written by `velogym stress`)")  # fmt: skip
    ev.add_argument("--out", default="out/evaluate", help="output folder (default out/evaluate)")
    ev.add_argument("--seed", type=int, default=0,
                    help="seed of the bootstrap resampling (default 0); episode seeds come "
                    "from the suite")  # fmt: skip
    ev.add_argument("--reps", type=int, default=2000,
                    help="bootstrap resamples for the CIs (default 2000)")  # fmt: skip
    ev.add_argument("--batch", type=int, default=64,
                    help="episodes per vector env, and per Ray task with --ray (default 64; "
                    "results do not depend on it)")  # fmt: skip
    _add_model_options(ev)
    _add_ray_option(ev)
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(run=cmd_evaluate)

    st = sub.add_parser(
        "stress",
        help="many rides from a harsh distribution: failure rates, percentiles, worst rides",
        description="Ride N rides from a randomization profile (ride k reset with seed S + k), "
        "count failures by kind with 95 % Wilson intervals, give percentiles of every episode "
        "metric, and write the worst rides as scenario files that `velogym evaluate "
        "--scenario` replays; --compare rides the same rides with other policies and pairs "
        "them. Writes report.json, rides.csv and worst/ into --out. Ctrl-C or "
        "SIGTERM stops within a second with a partial report (exit 130 / 143).",
    )
    st.add_argument("--task", required=True, choices=tasks,
                    help="the task (velogym/<Task>-v<--task-version>)")  # fmt: skip
    _add_task_version(st, "the version the policy was trained on, else 1")
    st.add_argument("--policy", required=True, help=f"the policy: {policy_help}")
    st.add_argument("--rides", type=int, required=True, help="number of rides")
    st.add_argument("--profile", default="harsh",
                    help="randomization profile: "
                    f"{', '.join(_core.RANDOMIZATION_PROFILES)} (default harsh)")  # fmt: skip
    st.add_argument("--seed", type=int, default=0, help="ride k is reset with seed + k (default 0)")
    st.add_argument("--worst", type=int, default=5,
                    help="worst rides (lowest return) written as scenario files (default 5)")  # fmt: skip
    st.add_argument("--compare", nargs="+", default=[], metavar="POLICY",
                    help="ride the same rides with each of these policies after --policy's, "
                    "and give each failure kind's difference with its paired 95 %% interval "
                    "(report.json: compared)")  # fmt: skip
    st.add_argument("--out", default="out/stress", help="output folder (default out/stress)")
    st.add_argument("--batch", type=int, default=512,
                    help="rides per vector env, and per Ray task with --ray (default 512; results "
                    "do not depend on it)")  # fmt: skip
    _add_model_options(st)
    _add_ray_option(st)
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.set_defaults(run=cmd_stress)

    tr = sub.add_parser(
        "train",
        help="train a Stable-Baselines3 agent (PPO or SAC) on a task (the train extra), or "
        "RLlib PPO with --backend rllib (the ray extra)",
        description="Train PPO or SAC on the native batch with observation normalization, a "
        "progress bar, validation on a held-out split of the suite (seeds 2**63 + 1000..1003) "
        "every --eval-every steps, checkpoints that --resume continues from, log.csv and "
        "learning_curve.png, and at the end model.zip, vecnormalize.pkl, velogym.json, "
        "policy.npz (numpy-only) and evaluate/: the final model against the task's fuzzy "
        "baseline on the suite's test seeds. Ctrl-C writes a checkpoint and stops (exit 130). "
        "Needs pip install 'velogym[train]'. With --backend rllib: RLlib PPO on Ray env runners "
        "(--env-runners, --envs-per-runner), the same folder without model.zip and "
        "vecnormalize.pkl (the checkpoints hold RLlib's state); needs pip install 'velogym[ray]'.",
    )
    tr.add_argument("--recipe", default=None, choices=list(train_recipes.RECIPES),
                    help="train as a shipped agent was trained: the recipe's task, version, "
                    "algorithm, steps, --set, --env-kwargs, --reward, --reward-until and "
                    "--warm-start; options given here win (see velogym.train.recipes)")  # fmt: skip
    tr.add_argument("--task", default=None, choices=tasks,
                    help="the task (velogym/<Task>-v<--task-version>); required without --recipe")  # fmt: skip
    _add_task_version(tr, f"{train_config.DEFAULT_TASK_VERSION}; on --resume the checkpoint's")
    tr.add_argument("--algo", default=None, choices=["ppo", "sac"],
                    help="the algorithm; required without --recipe")  # fmt: skip
    tr.add_argument("--steps", type=int, default=None,
                    help="total env-steps, counting those of a resumed run (default 1000000, "
                    "or the recipe's)")  # fmt: skip
    tr.add_argument("--backend", choices=["sb3", "sbx", "rllib"], default=None,
                    help="sb3: Stable-Baselines3 on PyTorch; sbx: SBX, Stable-Baselines in JAX; "
                    "rllib: RLlib PPO on Ray (the ray extra); default "
                    f"{train_config.DEFAULT_BACKEND} (see velogym.train)")  # fmt: skip
    tr.add_argument("--envs", type=int, default=None,
                    help=f"rides in the batch (default {train_config.DEFAULT_ENVS['ppo']} for PPO, "
                    f"{train_config.DEFAULT_ENVS['sac']} for SAC; --backend sb3 or sbx)")  # fmt: skip
    tr.add_argument("--env-runners", type=int, default=None, metavar="K",
                    help="RLlib env runners, each a Ray actor (default 1; 0: sampling in this "
                    "process; --backend rllib)")  # fmt: skip
    tr.add_argument("--envs-per-runner", type=int, default=None, metavar="M",
                    help="rides in each env runner's batch (default 16; --backend rllib)")  # fmt: skip
    tr.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="--backend rllib: run the env runners on the Ray cluster at ADDRESS "
                    "(host:port of the head node, auto, ray://...; default: RAY_ADDRESS, else a "
                    "local runtime); --backend sb3 with --seeds: train each seed as a Ray task "
                    "there (without ADDRESS on a local runtime)")  # fmt: skip
    tr.add_argument("--seeds", default=None, metavar="N|S1,S2,...",
                    help="train several seeds into <out>/seed-<s>/ (N: seeds 0..N-1, from --seed "
                    "if given; or a list), choose each one's checkpoint by the selection rule, "
                    "evaluate it and write summary.json, summary.md and learning_curves.png")  # fmt: skip
    tr.add_argument("--select-shift-ratio", type=float, default=None, metavar="X",
                    help="with --seeds: a checkpoint qualifies when it shifts at most X times as "
                    "often as the fuzzy baseline on validation (default 1)")  # fmt: skip
    tr.add_argument("--select-stall-rate", type=float, default=None, metavar="R",
                    help="with --seeds: ... and stalls in at most this share of the validation "
                    "episodes (default 0)")  # fmt: skip
    tr.add_argument("--select-stress", type=int, default=None, metavar="RIDES",
                    help="with --seeds: choose each seed's checkpoint by stress validation too: "
                    "the best validation score among the second half's checkpoints that never "
                    "chatter and fail no more often than the classical baseline beyond the paired "
                    "95 %% interval on the same RIDES harsh rides, apart from the stress test's "
                    "(velogym.train.stress_selection)")  # fmt: skip
    tr.add_argument("--seed", type=int, default=None,
                    help="sub-env i is seeded with seed + i (default 0)")  # fmt: skip
    tr.add_argument("--out", default=None,
                    help="output folder (default out/train/<task>-<algo>, with -rllib for "
                    "--backend rllib)")  # fmt: skip
    tr.add_argument("--resume", action="store_true",
                    help="continue from the latest checkpoint in --out")  # fmt: skip
    tr.add_argument("--eval-every", type=int, default=None,
                    help="env-steps between validations and checkpoints (default 500000 for PPO, "
                    "100000 for SAC)")  # fmt: skip
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="change a hyperparameter (VALUE as JSON), e.g. --set n_steps=512 "
                    "--set net_arch=[128,128]; see velogym.train")  # fmt: skip
    tr.add_argument("--env-kwargs", default=None, metavar="JSON",
                    help='env kwargs to train with, e.g. \'{"lookahead_m": [50, 100, 200]}\'')  # fmt: skip
    tr.add_argument("--reward", default=None, metavar="JSON",
                    help='reward terms for the training env only, e.g. \'{"shift_cost": 0.3}\' '
                    "(validation and the final evaluation keep the task's reward)")  # fmt: skip
    tr.add_argument("--reward-until", type=int, default=None, metavar="N",
                    help="train on --reward up to env-step N, then on the task's own reward "
                    "(a curriculum, e.g. cheap shifts first; sb3 and sbx backends)")  # fmt: skip
    tr.add_argument("--profile", default=None,
                    help="randomization profile of the training envs: "
                    f"{', '.join(_core.RANDOMIZATION_PROFILES)} (default: default; harsh: "
                    "velogym stress's distributions; harsh_riders: the default roads and winds "
                    "with harsh's riders, targets and bikes; wide_cadence, wide_mass: the default "
                    "ones with harsh's target cadences, rider masses); validation and the final "
                    "evaluation ride the suite either way")  # fmt: skip
    tr.add_argument("--profile-from", action="append", default=None, metavar="STEP=PROFILE",
                    help="a curriculum: from env-step STEP on, draw the training episodes from "
                    "PROFILE (the episodes going on ride on); repeat for more stages, e.g. "
                    "--profile-from 6000000=harsh_riders --profile-from 10000000=harsh "
                    "(sb3 and sbx backends)")  # fmt: skip
    tr.add_argument("--warm-start", default=None, metavar="BASELINE",
                    help="fit the new PPO model to a baseline's rides (pid-both, fuzzy-both, "
                    "...) before its first update (see velogym.train.warm_start)")  # fmt: skip
    tr.add_argument("--warm-start-steps", type=int, default=None, metavar="N",
                    help="env-steps the --warm-start baseline rides (default 262144)")  # fmt: skip
    tr.add_argument("--torch-threads", type=int, default=1,
                    help="PyTorch threads (default 1: small networks gain little from more)")  # fmt: skip
    tr.add_argument("--quiet", action="store_true", help="no progress bar or validation lines")
    tr.set_defaults(run=cmd_train)

    bench = sub.add_parser("bench", help="throughput benchmarks")
    bench.add_argument("what", choices=["fuzzy", "env", "suite", "stress", "ray", "train"],
                       help="what to measure: the fuzzy engine, env steps, the evaluation of "
                       "a suite, stress rides, stress rides through Ray against local (the ray "
                       "extra), SB3 PPO training (the train extra)")  # fmt: skip
    bench.add_argument("--seconds", type=float, default=0.5,
                       help="time per measurement (fuzzy, env)")  # fmt: skip
    bench.add_argument("--runs", type=int, default=3, help="runs, best reported (suite, stress)")
    bench.add_argument("--rides", type=int, default=2048, help="rides (stress; default 2048)")
    bench.add_argument("--batch", type=int, default=512, help="batch (stress; default 512)")
    bench.set_defaults(run=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with output.handle_signals():
            return args.run(args)
    except output.Interrupted as stop:
        output.exit_interrupted(stop.signum)  # does not return
        raise
    except KeyboardInterrupt:  # a SIGINT outside the handled block
        output.remove_temporaries()
        print("velogym: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `velogym power-curve | head`
        sys.stderr.close()
        return 0
    except (ValueError, OSError) as err:
        print(f"velogym: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:  # the last-resort handler
        if os.environ.get("VELOGYM_DEBUG", "") not in ("", "0"):
            import traceback

            traceback.print_exc()
        text = " ".join(str(err).split()) or "(no message)"
        if len(text) > 500:
            text = text[:497] + "..."
        print(f"velogym: internal error: {type(err).__name__}: {text}; please report it with "
              "the command line (VELOGYM_DEBUG=1 prints the traceback)", file=sys.stderr)  # fmt: skip
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
