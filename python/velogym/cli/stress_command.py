"""``velogym stress``: the rides of a policy from a randomization profile, and with
``--compare`` the same rides of other policies, paired (:mod:`velogym.evaluation.stress`,
:mod:`velogym.evaluation.stress_compare`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from velogym import output
from velogym.cli.commands import (
    MAX_BATCH,
    MAX_RIDES,
    MAX_WORST,
    SEED_LIMIT,
    UsageError,
    _connect_ray,
    check_int,
    model_option_inputs,
    model_options,
    policy_inputs,
)


def _stress_started(text: str) -> None:
    print(f"velogym stress: {text}; Ctrl-C stops with a partial report", file=sys.stderr,
          flush=True)  # fmt: skip


def _compared_policies(args: argparse.Namespace, options: Any) -> list[str]:
    """``--compare``'s policies, each loaded once before any ride to check it and that it
    was trained on the task version ``--policy`` rides (as ``evaluate --compare`` checks)."""
    from velogym.evaluation.basics import resolve_version
    from velogym.policies.loading import load_policy

    names = [name.strip() for name in args.compare]
    if len(set(names)) < len(names):
        raise UsageError(f"--compare {' '.join(names)}: a policy named twice")
    if names:
        sources = [load_policy(args.policy, args.task, options),
                   *(load_policy(name, args.task, None) for name in names)]  # fmt: skip
        resolve_version(args.task_version, sources)
    return names


def cmd_stress(args: argparse.Namespace) -> int:
    from velogym.evaluation import stress, stress_compare

    check_int("--rides", args.rides, 1, MAX_RIDES)
    check_int("--batch", args.batch, 1, MAX_BATCH)
    check_int("--worst", args.worst, 0, MAX_WORST)
    check_int("--seed", args.seed, 0, SEED_LIMIT - 1)
    options = model_options(args)
    compared = _compared_policies(args, options)
    inputs = [*policy_inputs([args.policy, *compared], args.task), *model_option_inputs(options)]
    output.check_folder("--out", args.out, inputs, command="velogym stress",
                        owned=stress.OUTPUT_FILES)  # fmt: skip
    out = Path(args.out)
    _connect_ray(args.ray)
    flag = stress.StopFlag()
    common = {"task": args.task, "profile": args.profile, "seed": args.seed,
              "batch": args.batch, "quiet": args.quiet, "ray": args.ray is not None}  # fmt: skip
    with stress.stop_on_signals(flag):
        result = stress.stress_stoppably(flag, _stress_started, policy=args.policy,
                                         rides=args.rides, worst=args.worst, options=options,
                                         version=args.task_version, **common)  # fmt: skip
        if flag.signum is not None and (result is None or result.rides == 0):
            output.exit_interrupted(flag.signum)  # no ride finished: --out stays as it was
        others, cut_short = [], None
        for name in compared if flag.signum is None else ():
            other = stress.stress_stoppably(flag, _stress_started, policy=name,
                                            rides=result.rides, worst=0,
                                            version=result.config["task_version"], **common)  # fmt: skip
            if flag.signum is not None:  # a comparison cut short is left out
                cut_short = name, other is not None and other.abandoned
                break
            others.append(other)
        if others:
            stress_compare.add_comparisons(result, others)
        stress.write_outputs(result, out)
    print(stress.summary(result))
    if others:
        print("\n" + stress_compare.paired_summary(result))
    if cut_short is not None:
        name, abandoned = cut_short
        print(f"velogym: stopped by {stress.signal.Signals(flag.signum).name} while riding {name}: "
              f"the report in {out} holds {args.policy}'s rides and the {len(others)} "
              "comparisons finished before", file=sys.stderr)  # fmt: skip
        if abandoned:  # its policy is still blocked in predict
            output.exit_now(128 + int(flag.signum))
        return 128 + int(flag.signum)
    print("\nreport.json, rides.csv" + (" and worst/" if result.worst else "") + f" in {out}")
    if result.partial and flag.signum is not None:
        left_out = (f"; {result.left_out} rides that finished after an unfinished one in the "
                    "interrupted batch are left out") if result.left_out else ""  # fmt: skip
        print(f"velogym: stopped by {stress.signal.Signals(flag.signum).name}; the partial report "
              f"holds rides 0..{result.rides - 1} ({result.rides} rides){left_out}",
              file=sys.stderr)  # fmt: skip
        if result.abandoned:  # its policy is still blocked in predict
            output.exit_now(128 + int(flag.signum))
        return 128 + int(flag.signum)
    return 0
