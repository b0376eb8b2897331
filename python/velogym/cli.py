"""The ``velogym`` command line."""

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


def cmd_bench(args: argparse.Namespace) -> int:
    from velogym import bench

    if args.what == "fuzzy":
        results = bench.bench_fuzzy(args.seconds)
        bench.print_table("Thesis force controller, evaluations per second (speed-up vs scikit-fuzzy):",
                          results, "scikit-fuzzy ControlSystemSimulation", "eval/s")  # fmt: skip
    else:
        results = bench.bench_env(args.seconds)
        bench.print_table("Ride-v0 env-steps per second (ratio to the numpy batch at N=4096):",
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

    bench = sub.add_parser("bench", help="throughput benchmarks")
    bench.add_argument("what", choices=["fuzzy", "env"], help="what to measure")
    bench.add_argument("--seconds", type=float, default=0.5, help="time per measurement")
    bench.set_defaults(run=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except BrokenPipeError:  # e.g. `velogym power-curve | head`
        sys.stderr.close()
        return 0
    except (ValueError, OSError) as err:
        print(f"velogym: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
