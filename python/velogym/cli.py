"""The ``velogym`` command line.

| command | does |
| --- | --- |
| ``simulate SCENARIO --out trace.csv [--plot p.png]`` | one scenario file, its trace as CSV |
| ``power-curve [--plot p.png]`` | resistive power against speed for the presets |
| ``reproduce [--out DIR]`` | the thesis's chapter 4: figures, metrics.json, report.md |
| ``evaluate --task T --policy P [--compare P2 ...] [--suite S / --scenario FILE]`` | policies on a benchmark suite: results.json, episodes.csv, plots |
| ``stress --task T --policy P --rides N [--profile harsh]`` | rides from a harsh distribution: failure rates, percentiles, worst rides |
| ``bench fuzzy / env / suite / stress`` | throughput figures |

Bad input (a ``ValueError`` or ``OSError``) prints one line ``velogym: error:
...`` on stderr and exits with status 2, with nothing written. ``stress``
stopped by SIGINT / SIGTERM writes a partial report and exits with 130 / 143.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from velogym import _core
from velogym.simulation import power_curves, simulate

EXIT_BAD_INPUT = 2


def summarize(trace: dict[str, np.ndarray]) -> str:
    """A few lines describing a ride."""
    t, v, c = trace["t_s"], trace["speed_mps"], trace["cadence_rpm"]
    shifts = int(np.count_nonzero(np.diff(trace["gear"])))
    return "\n".join(
        [
            f"duration        {t[-1]:.1f} s ({len(t)} control steps)",
            f"distance        {trace['distance_m'][-1]:.1f} m",
            f"speed           mean {v.mean():.2f} m/s, final {v[-1]:.2f} m/s",
            f"cadence         mean {c.mean():.1f} rpm, final {c[-1]:.1f} rpm",
            f"rider power     mean {trace['rider_power_w'].mean():.1f} W",
            f"gear changes    {shifts}",
        ]
    )


def cmd_simulate(args: argparse.Namespace) -> int:
    trace = simulate(args.scenario, csv_path=args.out)
    print(f"{args.scenario}:")
    print(summarize(trace))
    print(f"trace           {args.out}")
    if args.plot:
        from velogym.plots import save_atomically, trace_figure

        save_atomically(trace_figure(trace, title=Path(args.scenario).stem), args.plot)
        print(f"plot            {args.plot}")
    return 0


def cmd_power_curve(args: argparse.Namespace) -> int:
    speeds, curves = power_curves(np.arange(0.0, args.max_speed + 1e-9, args.step))
    names = list(curves)
    print("speed_mps " + " ".join(f"{n:>14}" for n in names))
    for i, s in enumerate(speeds):
        if abs(s - round(s)) < 1e-9:
            print(f"{s:9.1f} " + " ".join(f"{curves[n][i]:14.1f}" for n in names))
    if args.plot:
        from velogym.plots import power_curve_figure, save_atomically

        save_atomically(power_curve_figure(speeds, curves), args.plot)
        print(f"plot: {args.plot}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from velogym.reproduce import reproduce

    metrics = reproduce(args.out)
    checks = metrics["checks"]
    for c in checks:
        mark = "ok " if c["pass"] else "OUT"
        lo, hi = c["band"]
        print(f"{mark} {c['figure']:<11} {c['quantity']:<45} {c['ours']:9.3g} {c['unit']:<8} "
              f"[{lo:g}, {hi:g}]")  # fmt: skip
    passed = sum(c["pass"] for c in checks)
    print(f"{passed} of {len(checks)} within their bands; computed in "
          f"{metrics['compute_seconds']:.2f} s; figures and report.md in {args.out}")  # fmt: skip
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from velogym import evaluation, report

    out = report.check_out_dir(args.out)
    ev = evaluation.evaluate(args.task, [args.policy, *args.compare], suite=args.suite,
                             scenario_file=args.scenario, seed=args.seed, reps=args.reps,
                             quiet=args.quiet)  # fmt: skip
    evaluation.write_outputs(ev, out)
    cfg = ev.config
    where = (f"suite {cfg['suite']['name']} (version {cfg['suite']['version']})" if cfg["suite"]
             else f"scenario file {cfg['scenario_file']}")  # fmt: skip
    print(f"{cfg['env_id']} on {where}: {len(ev.scenarios)} scenario(s), "
          f"{len(ev.episodes)} episodes per policy")  # fmt: skip
    for note in ev.notes:
        print(note)
    print()
    print(evaluation.summary_table(ev))
    replay = ev.results.get("replay")
    if replay is not None:
        print()
        if replay["matches"]:
            print(f"replay of {replay['scenario']!r} (seed {replay['seed']}) with "
                  f"{replay['policy']}: every recorded metric matches")  # fmt: skip
        else:
            print(f"replay of {replay['scenario']!r} (seed {replay['seed']}) with "
                  f"{replay['policy']}: {len(replay['mismatches'])} metric(s) differ from the "
                  "recorded ones:")  # fmt: skip
            for key, d in replay["mismatches"].items():
                print(f"  {key}: recorded {d['expected']!r}, now {d['got']!r}")
    print()
    for run in ev.runs:
        print(f"{run.policy.name}: {run.steps} steps of {len(ev.episodes)} episodes in "
              f"{run.seconds:.2f} s")  # fmt: skip
    print(f"total {ev.seconds:.2f} s; results.json, episodes.csv, cadence_error.png and "
          f"example_ride.png in {out}")  # fmt: skip
    return 0


def _stress_started(text: str) -> None:
    print(f"velogym stress: {text}; Ctrl-C stops with a partial report", file=sys.stderr,
          flush=True)  # fmt: skip


def cmd_stress(args: argparse.Namespace) -> int:
    from velogym import report, stress

    out = report.check_out_dir(args.out)
    flag = stress.StopFlag()
    with stress.stop_on_signals(flag):
        result = stress.stress(args.task, args.policy, args.rides, profile=args.profile,
                               seed=args.seed, worst=args.worst, batch=args.batch,
                               quiet=args.quiet, should_stop=flag,
                               signum=lambda: flag.signum, on_start=_stress_started)  # fmt: skip
        stress.write_outputs(result, out)
    print(stress.summary(result))
    print("\nreport.json, rides.csv" + (" and worst/" if result.worst else "") + f" in {out}")
    if result.partial and flag.signum is not None:
        left_out = (f"; {result.left_out} rides that finished after an unfinished one in the "
                    "interrupted batch are left out") if result.left_out else ""  # fmt: skip
        print(f"velogym: stopped by {stress.signal.Signals(flag.signum).name}; the partial report "
              f"holds rides 0..{result.rides - 1} ({result.rides} rides){left_out}",
              file=sys.stderr)  # fmt: skip
        return 128 + int(flag.signum)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from velogym import bench

    if args.what == "suite":
        seconds = bench.bench_suite(runs=args.runs)
        print(f"velogym evaluate, fuzzy-both on Ride-v1, suite standard-v1: {seconds:.2f} s per "
              f"suite (best of {args.runs})")  # fmt: skip
        return 0
    if args.what == "stress":
        rate = bench.bench_stress(rides=args.rides, batch=args.batch, runs=args.runs)
        print(f"velogym stress, fuzzy-both on Ride-v1, harsh profile, {args.rides} rides in "
              f"batches of {args.batch}: {rate:,.0f} ride-minutes simulated per second "
              f"(best of {args.runs})")  # fmt: skip
        return 0
    if args.what == "fuzzy":
        results = bench.bench_fuzzy(args.seconds)
        bench.print_table("Thesis force controller, evaluations per second (speed-up vs scikit-fuzzy):",
                          results, "scikit-fuzzy ControlSystemSimulation", "eval/s")  # fmt: skip
    else:
        results = bench.bench_env(args.seconds)
        bench.print_table("Ride-v1 env-steps per second (ratio to the numpy batch at N=4096):",
                          results, "numpy-vectorized Ride N=4096", "steps/s")  # fmt: skip
    return 0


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

    tasks = ["cadence", "shift", "ride"]
    ev = sub.add_parser(
        "evaluate",
        help="policies on a benchmark suite: metrics, bootstrap CIs, normalized score, plots",
        description="Evaluate a policy (and others to compare) on every episode of a benchmark "
        "suite for a task. Writes results.json, episodes.csv, cadence_error.png and "
        "example_ride.png into --out (replaced only when complete) and prints a table. "
        "The normalized score is 0 for the constant policy and 100 for the task's fuzzy "
        "baseline (cadence: fuzzy-force, shift: fuzzy-shift, ride: fuzzy-both); both are run "
        "when not asked for.",
    )
    policy_help = ("fuzzy-force, fuzzy-shift, fuzzy-both, pid, constant; a Stable-Baselines3 "
                   "model path/model.zip (vecnormalize.pkl and velogym.json beside it are used); "
                   "or a policy of your own as module:attr or path/to/file.py:attr")  # fmt: skip
    ev.add_argument("--task", required=True, choices=tasks, help="the task (velogym/<Task>-v1)")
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
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(run=cmd_evaluate)

    st = sub.add_parser(
        "stress",
        help="many rides from a harsh distribution: failure rates, percentiles, worst rides",
        description="Ride N rides from a randomization profile (ride k reset with seed S + k), "
        "count failures by kind with 95 % Wilson intervals, give percentiles of every episode "
        "metric, and write the worst rides as scenario files that `velogym evaluate "
        "--scenario` replays. Writes report.json, rides.csv and worst/ into --out. Ctrl-C or "
        "SIGTERM stops within a second with a partial report (exit 130 / 143).",
    )
    st.add_argument("--task", required=True, choices=tasks, help="the task (velogym/<Task>-v1)")
    st.add_argument("--policy", required=True, help=f"the policy: {policy_help}")
    st.add_argument("--rides", type=int, required=True, help="number of rides")
    st.add_argument("--profile", default="harsh",
                    help="randomization profile (default harsh; also: default)")  # fmt: skip
    st.add_argument("--seed", type=int, default=0, help="ride k is reset with seed + k (default 0)")
    st.add_argument("--worst", type=int, default=5,
                    help="worst rides (lowest return) written as scenario files (default 5)")  # fmt: skip
    st.add_argument("--out", default="out/stress", help="output folder (default out/stress)")
    st.add_argument("--batch", type=int, default=512,
                    help="rides per vector env (default 512; results do not depend on it)")  # fmt: skip
    st.add_argument("--quiet", action="store_true", help="no progress bar")
    st.set_defaults(run=cmd_stress)

    bench = sub.add_parser("bench", help="throughput benchmarks")
    bench.add_argument("what", choices=["fuzzy", "env", "suite", "stress"],
                       help="what to measure: the fuzzy engine, env steps, the evaluation of "
                       "a suite, stress rides")  # fmt: skip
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
        return args.run(args)
    except KeyboardInterrupt:  # Ctrl-C outside `stress` (which writes a partial report)
        print("velogym: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `velogym power-curve | head`
        sys.stderr.close()
        return 0
    except (ValueError, OSError) as err:
        print(f"velogym: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
