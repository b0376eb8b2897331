"""The ``velogym`` command line.

| command | does |
| --- | --- |
| ``simulate SCENARIO --out trace.csv [--plot p.png]`` | one scenario file, its trace as CSV |
| ``power-curve [--plot p.png]`` | resistive power against speed for the presets |
| ``reproduce [--out DIR]`` | the thesis's chapter 4: figures, metrics.json, report.md |
| ``evaluate --task T --policy P [--compare P2 ...] [--suite S / --scenario FILE] [--vecnormalize PATH] [--env-kwargs JSON] [--ray [ADDRESS]]`` | policies on a benchmark suite: results.json, episodes.csv, plots; a ``.zip`` model with what it was trained with (:mod:`velogym.model_files`); with ``--ray`` the batches run as Ray tasks (the ``ray`` extra) |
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
and writes a checkpoint first (about a second on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from velogym import _core, output
from velogym.simulation import power_curves, run_writing_csv

EXIT_BAD_INPUT = 2

EXIT_INTERNAL = 70

#: Allowed ranges of the numeric options (``bench``'s are in ``velogym.bench``):
#: power-curve speeds in (low, high] m/s and at most MAX_CURVE_POINTS of them
#: (a bigger table says nothing more and only costs memory); counts in [1, MAX].
STEP_RANGE_MPS = (0.0, 100.0)
MAX_SPEED_RANGE_MPS = (0.0, 200.0)
MAX_CURVE_POINTS = 100_000
MAX_RIDES = 1_000_000
MAX_BATCH = 65_536
MAX_WORST = 1_000
MAX_REPS = 100_000
SEED_LIMIT = 2**64


class UsageError(ValueError):
    """A command-line option outside its allowed range."""


def _fmt(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def check_real(option: str, value: float, lo: float, hi: float, unit: str = "") -> float:
    """``value`` must be finite and in ``(lo, hi]``."""
    if not (math.isfinite(value) and lo < value <= hi):
        unit = f" {unit}" if unit else ""
        raise UsageError(f"{option} = {_fmt(value)} is outside the allowed range "
                         f"({_fmt(lo)}, {_fmt(hi)}]{unit}")  # fmt: skip
    return value


def check_int(option: str, value: int, lo: int, hi: int) -> int:
    """``value`` must be in ``[lo, hi]``."""
    if not lo <= value <= hi:
        shown = f"{value}" if abs(value) < 10**15 else f"{value:.3e}"
        raise UsageError(f"{option} = {shown} is outside the allowed range [{lo}, {hi}]")
    return value


def _say(to_stderr: bool):
    stream = sys.stderr if to_stderr else sys.stdout

    def say(*parts: Any) -> None:
        print(*parts, file=stream)

    return say


def _user_paths(err: OSError, replacements: dict[str, str]) -> OSError:
    """``err`` with temporary paths in its message replaced by the user's."""
    text = str(err)
    for tmp, user in replacements.items():
        text = text.replace(tmp, user)
    return type(err)(text) if text != str(err) else err


def scenario_inputs(scenario: str) -> list[tuple[str, str]]:
    """The scenario file and the GPX file its course names (read cheaply;
    a file that does not parse is left to the core to report)."""
    files = [("scenario", scenario)]
    path = Path(scenario)
    try:
        if path.stat().st_size > 16 << 20:
            return files
        text = path.read_text(encoding="utf-8")
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import tomllib  # Python >= 3.11; on 3.10 the GPX file is not checked

            data = tomllib.loads(text)
    except (OSError, ValueError, ImportError, RecursionError):
        return files
    course = data.get("course") if isinstance(data, dict) else None
    if isinstance(course, dict) and course.get("kind") == "gpx":
        gpx = course.get("path")
        if isinstance(gpx, str) and gpx:
            files.append(("course.path", str(path.parent / gpx)))
    return files


def policy_inputs(specs: list[str], task: str) -> Iterator[tuple[str, str]]:
    """Files a policy spec reads: a model and the files it was trained with, or a .py file."""
    from velogym import model_files

    for spec in specs:
        spec = spec.strip()
        if spec.endswith(".zip"):
            yield ("--policy", spec)
            for path in model_files.inputs(Path(spec), task):
                yield (f"--policy ({path.name})", str(path))
        elif spec.endswith(".npz"):
            yield ("--policy", spec)
        elif ":" in spec:
            module = spec.rpartition(":")[0]
            if module.endswith(".py") or "/" in module or os.sep in module:
                yield ("--policy", module)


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
    output.check_files([("--out", args.out), ("--plot", args.plot)],
                       scenario_inputs(args.scenario))  # fmt: skip
    if args.plot:
        from velogym.plots import check_plot_path

        check_plot_path("--plot", args.plot)
    with output.OutputSet() as outs:
        csv_tmp = outs.add("--out", args.out)
        plot_tmp = outs.add("--plot", args.plot) if args.plot else None
        try:
            trace = output.run_in_worker(run_writing_csv, args.scenario, csv_tmp)
        except OSError as err:
            raise _user_paths(err, {str(csv_tmp): args.out}) from None
        if plot_tmp is not None:
            from velogym.plots import save_figure, trace_figure

            try:
                save_figure(trace_figure(trace, title=Path(args.scenario).stem), plot_tmp)
            except OSError as err:
                raise _user_paths(err, {str(plot_tmp): args.plot}) from None
        outs.commit()
    say = _say(outs.to_stdout)
    say(f"{args.scenario}:")
    say(summarize(trace))
    say(f"trace           {args.out}")
    if args.plot:
        say(f"plot            {args.plot}")
    return 0


def curve_speeds(max_speed: float, step: float) -> np.ndarray:
    """0, step, 2 step, ... up to ``max_speed``, the options checked first."""
    check_real("--step", step, *STEP_RANGE_MPS, "m/s")
    check_real("--max-speed", max_speed, *MAX_SPEED_RANGE_MPS, "m/s")
    points = math.floor(max_speed / step + 1e-9) + 1
    if points > MAX_CURVE_POINTS:
        raise UsageError(f"--max-speed {_fmt(max_speed)} with --step {_fmt(step)} asks for "
                         f"{points} speeds, more than the allowed {MAX_CURVE_POINTS}; use a "
                         "larger --step")  # fmt: skip
    return np.arange(0.0, max_speed + 1e-9, step)


def cmd_power_curve(args: argparse.Namespace) -> int:
    speeds = curve_speeds(args.max_speed, args.step)
    output.check_files([("--plot", args.plot)])
    if args.plot:
        from velogym.plots import check_plot_path

        check_plot_path("--plot", args.plot)
    with output.OutputSet() as outs:
        plot_tmp = outs.add("--plot", args.plot) if args.plot else None
        speeds, curves = output.run_in_worker(power_curves, speeds)
        if plot_tmp is not None:
            from velogym.plots import power_curve_figure, save_figure

            try:
                save_figure(power_curve_figure(speeds, curves), plot_tmp)
            except OSError as err:
                raise _user_paths(err, {str(plot_tmp): args.plot}) from None
        outs.commit()
    say = _say(outs.to_stdout)
    names = list(curves)
    say("speed_mps " + " ".join(f"{n:>14}" for n in names))
    for i, s in enumerate(speeds):
        if abs(s - round(s)) < 1e-9:
            say(f"{s:9.1f} " + " ".join(f"{curves[n][i]:14.1f}" for n in names))
    if args.plot:
        say(f"plot: {args.plot}")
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
    from velogym import evaluation

    check_int("--reps", args.reps, 1, MAX_REPS)
    check_int("--seed", args.seed, 0, SEED_LIMIT - 1)
    check_int("--batch", args.batch, 1, MAX_BATCH)
    policies = [args.policy, *args.compare]
    options = model_options(args)
    inputs = [("--scenario", args.scenario), *policy_inputs(policies, args.task),
              *model_option_inputs(options)]  # fmt: skip
    # An existing folder is replaced whole, so it may hold only a previous
    # run's files; one that holds an input is refused.
    output.check_folder("--out", args.out, inputs, command="velogym evaluate",
                        owned=evaluation.OUTPUT_FILES)  # fmt: skip
    out = Path(args.out)
    _connect_ray(args.ray)
    ev = output.run_in_worker(evaluation.evaluate, args.task, policies, suite=args.suite,
                              scenario_file=args.scenario, seed=args.seed, reps=args.reps,
                              quiet=args.quiet, batch=args.batch,
                              ray=args.ray is not None, options=options)  # fmt: skip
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


def model_options(args: argparse.Namespace) -> Any:
    """``--vecnormalize`` and ``--env-kwargs`` of ``evaluate`` and ``stress``
    (None when neither is given)."""
    from velogym.model_files import ModelOptions

    env_kwargs = _json_object("--env-kwargs", args.env_kwargs)
    if args.vecnormalize is None and env_kwargs is None:
        return None
    return ModelOptions(args.vecnormalize, env_kwargs)


def model_option_inputs(options: Any) -> list[tuple[str, str]]:
    if options is None or options.vecnormalize is None:
        return []
    return [("--vecnormalize", options.vecnormalize)]


def _add_model_options(parser: argparse.ArgumentParser) -> None:
    """``--vecnormalize PATH`` and ``--env-kwargs JSON`` of ``evaluate`` and ``stress``."""
    parser.add_argument("--vecnormalize", metavar="PATH", default=None,
                        help="the VecNormalize statistics (a .pkl, a pickle: trusted files only) "
                        "the --policy model was trained with, instead of those found beside it "
                        "(velogym train's vecnormalize.pkl, RL Zoo's <env>/vecnormalize.pkl)")  # fmt: skip
    parser.add_argument("--env-kwargs", metavar="JSON", default=None,
                        help="env kwargs the --policy model was trained with, over those found "
                        "beside it (velogym.json, RL Zoo's config.yml / args.yml); only how a "
                        "policy sees and acts is applied")  # fmt: skip


def _add_ray_option(parser: argparse.ArgumentParser) -> None:
    """``--ray [ADDRESS]`` of ``evaluate`` and ``stress``."""
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="run the batches as Ray tasks (pip install 'velogym[ray]'): on the "
                        "cluster at ADDRESS (auto, host:port of the head node, ray://...), or "
                        "without ADDRESS on a local Ray runtime started for the run; the results "
                        "are the same, bit for bit")  # fmt: skip


def _connect_ray(address: str | None) -> None:
    """``--ray [ADDRESS]``: connect (or start a local runtime) before the run."""
    if address is None:
        return
    from velogym import cluster

    cluster.connect(address or None)


def _stress_started(text: str) -> None:
    print(f"velogym stress: {text}; Ctrl-C stops with a partial report", file=sys.stderr,
          flush=True)  # fmt: skip


def cmd_stress(args: argparse.Namespace) -> int:
    from velogym import stress

    check_int("--rides", args.rides, 1, MAX_RIDES)
    check_int("--batch", args.batch, 1, MAX_BATCH)
    check_int("--worst", args.worst, 0, MAX_WORST)
    check_int("--seed", args.seed, 0, SEED_LIMIT - 1)
    options = model_options(args)
    inputs = [*policy_inputs([args.policy], args.task), *model_option_inputs(options)]
    output.check_folder("--out", args.out, inputs, command="velogym stress",
                        owned=stress.OUTPUT_FILES)  # fmt: skip
    out = Path(args.out)
    _connect_ray(args.ray)
    flag = stress.StopFlag()
    with stress.stop_on_signals(flag):
        result = stress.stress_stoppably(flag, _stress_started, task=args.task,
                                         policy=args.policy, rides=args.rides,
                                         profile=args.profile, seed=args.seed, worst=args.worst,
                                         batch=args.batch, quiet=args.quiet,
                                         ray=args.ray is not None, options=options)  # fmt: skip
        if flag.signum is not None and (result is None or result.rides == 0):
            output.exit_interrupted(flag.signum)  # no ride finished: --out stays as it was
        stress.write_outputs(result, out)
    print(stress.summary(result))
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


def _json_object(option: str, text: str | None) -> dict | None:
    """``text`` parsed as a JSON object, or None when the option was not given."""
    if text is None:
        return None
    try:
        value = json.loads(text)
    except ValueError as err:
        raise UsageError(f"{option} {text!r}: not valid JSON ({err})") from None
    if not isinstance(value, dict):
        raise UsageError(f"{option} {text!r}: expected a JSON object")
    return value


def _parse_seeds(text: str | None) -> list[int] | None:
    """``--seeds``: a count N (seeds 0..N-1, or S..S+N-1 with ``--seed S``) or a list ``3,7,11``."""
    if text is None:
        return None
    from velogym import train

    items = [t.strip() for t in text.split(",")]
    try:
        values = [int(t) for t in items]
    except ValueError:
        raise UsageError(f"--seeds {text!r}: expected a count (e.g. 3) or a list of seeds "
                         "(e.g. 0,1,2)") from None  # fmt: skip
    if len(values) == 1:
        check_int("--seeds", values[0], 1, train.MAX_SEEDS)
        return list(range(values[0]))
    for v in values:
        check_int("--seeds", v, 0, train.MAX_SEED)
    if len(set(values)) != len(values):
        raise UsageError(f"--seeds {text!r}: a seed is given twice")
    return values


def cmd_train(args: argparse.Namespace) -> int:
    from velogym import train

    check_int("--steps", args.steps, 1, train.MAX_STEPS)
    check_int("--torch-threads", args.torch_threads, 1, 256)
    if args.envs is not None:
        check_int("--envs", args.envs, 1, train.MAX_ENVS)
    if args.seed is not None:
        check_int("--seed", args.seed, 0, train.MAX_SEED)
    if args.eval_every is not None:
        check_int("--eval-every", args.eval_every, 1, train.MAX_STEPS)
    if args.env_runners is not None:
        check_int("--env-runners", args.env_runners, 0, 1024)
    if args.envs_per_runner is not None:
        check_int("--envs-per-runner", args.envs_per_runner, 1, train.MAX_ENVS)
    seeds = _parse_seeds(args.seeds)
    if seeds is not None and args.seed is not None:
        if len(args.seeds.split(",")) > 1:
            raise UsageError("--seed and a list of --seeds: give one of them")
        seeds = [args.seed + s for s in seeds]
        check_int("--seed", seeds[-1], 0, train.MAX_SEED)
    args.backend = args.backend or train.DEFAULT_BACKEND
    env_kwargs = _json_object("--env-kwargs", args.env_kwargs)
    reward = _json_object("--reward", args.reward)
    suffix = "-rllib" if args.backend == "rllib" else ""
    out = args.out or f"out/train/{args.task}-{args.algo}{suffix}"
    # The folder is added to, never replaced: only its name and place are checked here.
    output.check_folder("--out", out, command="velogym train")
    if args.ray is not None and args.backend != "rllib" and seeds is None:
        raise UsageError(f"--ray with --backend {args.backend} trains the seeds of --seeds as Ray tasks; "
                         "give --seeds, or --backend rllib to sample on Ray")  # fmt: skip
    sweep_ray = seeds is not None and args.backend != "rllib" and args.ray is not None
    ray_address = (args.ray or None) if not sweep_ray else None
    if args.ray == "" and args.backend == "rllib":
        ray_address = None  # a bare --ray: RLlib's own local runtime
    cfg = train.TrainConfig(task=args.task, algo=args.algo, out=Path(out), steps=args.steps,
                            envs=args.envs, seed=args.seed, eval_every=args.eval_every,
                            resume=args.resume, quiet=args.quiet,
                            overrides=train.parse_set(args.set), env_kwargs=env_kwargs,
                            reward=reward, torch_threads=args.torch_threads,
                            backend=args.backend, env_runners=args.env_runners,
                            envs_per_runner=args.envs_per_runner,
                            ray_address=ray_address, profile=args.profile)  # fmt: skip
    if seeds is not None:
        return _train_sweep(args, cfg, seeds, sweep_ray)
    if args.select_shift_ratio is not None or args.select_stall_rate is not None:
        raise UsageError("--select-shift-ratio / --select-stall-rate choose each seed's "
                         "checkpoint of a sweep: give them with --seeds")  # fmt: skip
    result = train.train(cfg)
    if result.stopped_by is not None:
        return _stopped(result.stopped_by, f"at step {result.steps:,}; checkpoint written in "
                        f"{Path(out) / 'checkpoints'}")  # fmt: skip
    print(result.table)
    rate = result.steps / result.wall_s if result.wall_s > 0 else float("nan")
    last = result.rows[-1] if result.rows else None
    if last is not None:
        print(f"\nvalidation at step {int(last['steps']):,}: score {last['val_score']:.1f}, mean "
              f"return {last['val_mean_return']:.1f}")  # fmt: skip
    model = "" if args.backend == "rllib" else "model.zip, vecnormalize.pkl, "
    print(f"{result.steps:,} env-steps in {result.wall_s:.0f} s of training ({rate:,.0f} "
          f"steps/s overall); {model}velogym.json, policy.npz, log.csv, "
          f"learning_curve.png, checkpoints/ and evaluate/ in {out}")  # fmt: skip
    return 0


def _stopped(signum: int, where: str) -> int:
    import signal

    print(f"velogym: stopped by {signal.Signals(signum).name} {where}; continue with the same "
          "command and --resume", file=sys.stderr)  # fmt: skip
    return 128 + int(signum)


def _train_sweep(args: argparse.Namespace, cfg: Any, seeds: list[int], ray: bool) -> int:
    from velogym import train

    rule = train.SelectionRule(
        max_shift_ratio=1.0 if args.select_shift_ratio is None else args.select_shift_ratio,
        max_stall_rate=0.0 if args.select_stall_rate is None else args.select_stall_rate,
    )
    result = train.train_seeds(cfg, seeds, rule=rule, ray=ray,
                               ray_address=(args.ray or None) if ray else None)  # fmt: skip
    if result.stopped_by is not None:
        seed = "" if result.stopped_seed is None else f"while training seed {result.stopped_seed} "
        return _stopped(result.stopped_by, f"{seed}(the finished seeds are kept in {cfg.out})")
    print(result.table)
    print(f"summary.json, summary.md, learning_curves.png, sweep.json and seed-*/ in {cfg.out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from velogym import bench

    bench.check_args(args.what, seconds=args.seconds, runs=args.runs, rides=args.rides,
                     batch=args.batch)  # fmt: skip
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
    if args.what == "ray":
        rates = bench.bench_stress_ray(rides=args.rides, batch=args.batch, runs=args.runs)
        print(f"velogym stress, fuzzy-both on Ride-v1, harsh profile, {args.rides} rides, "
              f"batches of {args.batch} (best of {args.runs}):")  # fmt: skip
        print(f"  local:           {rates['local']:8,.0f} rides/s")
        print(f"  Ray (local, {os.cpu_count()} CPUs): {rates['ray']:8,.0f} rides/s "
              f"({rates['ray'] / rates['local']:.2f} of local)")  # fmt: skip
        import ray

        from velogym import rllib

        ray.shutdown()  # RLlib's runs start a runtime with a logical CPU per env runner and learner
        print("RLlib sampling on Ride-v1, 256 sub-envs per env runner (untrained PPO module):")
        for r in rllib.bench_sampling("ride", env_runners=(1, 2), envs_per_runner=256,
                                      seconds=max(2.0, 10 * args.seconds)):  # fmt: skip
            print(f"  {r['env_runners']} env runner(s), {r['mode']:<18} {r['steps_per_s']:9,.0f} "
                  f"env-steps/s ({r['steps_per_s_per_runner']:,.0f} per runner)")  # fmt: skip
        return 0
    if args.what == "train":
        seconds = max(5.0, 40 * args.seconds)
        print(f"Training on Ride-v1, each backend at its defaults, ~{seconds:.0f} s each "
              f"(1 PyTorch thread, {os.cpu_count()} CPUs):")  # fmt: skip
        for r in bench.bench_train(seconds):
            share = "n/a" if r["env_share"] is None else f"{100 * r['env_share']:.1f} %"
            print(f"  {r['name']:<40} {r['steps_per_s']:9,.0f} env-steps/s over {r['steps']:,} "
                  f"steps; the env's share of the time {share}")  # fmt: skip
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

    from velogym.train import config as train_config

    tasks = list(train_config.TASKS)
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
    policy_help = ("fuzzy-force, fuzzy-shift, fuzzy-both, pid, pid-both, constant; a "
                   "Stable-Baselines3 or sb3-contrib model path/model.zip (what it was trained with is found in "
                   "velogym train's and RL Zoo's folders: --vecnormalize, --env-kwargs); "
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
    tr.add_argument("--task", required=True, choices=tasks, help="the task (velogym/<Task>-v1)")
    tr.add_argument("--algo", required=True, choices=["ppo", "sac"], help="the algorithm")
    tr.add_argument("--steps", type=int, default=1_000_000,
                    help="total env-steps, counting those of a resumed run (default 1000000)")  # fmt: skip
    tr.add_argument("--backend", choices=["sb3", "sbx", "rllib"], default=None,
                    help="sb3: Stable-Baselines3 on PyTorch; sbx: SBX, Stable-Baselines in JAX; "
                    "rllib: RLlib PPO on Ray (the ray extra); default "
                    f"{train_config.DEFAULT_BACKEND} (see velogym.train)")  # fmt: skip
    tr.add_argument("--envs", type=int, default=None,
                    help="rides in the batch (default 256 for PPO, 16 for SAC; --backend sb3)")  # fmt: skip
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
    tr.add_argument("--profile", default=None,
                    help="randomization profile of the training envs (default: default; also "
                    "harsh, the distributions of velogym stress); validation and the final "
                    "evaluation ride the suite either way")  # fmt: skip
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
