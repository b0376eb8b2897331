"""The ``velogym`` commands, one function each (``cmd_simulate``, ...), and the
checks of their inputs; the parser and the entry point are in :mod:`velogym.cli.parser`."""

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

from velogym import output
from velogym.sim.simulation import power_curves, run_writing_csv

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
    from velogym.policies import model_files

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
        from velogym.sim.plots import check_plot_path

        check_plot_path("--plot", args.plot)
    with output.OutputSet() as outs:
        csv_tmp = outs.add("--out", args.out)
        plot_tmp = outs.add("--plot", args.plot) if args.plot else None
        try:
            trace = output.run_in_worker(run_writing_csv, args.scenario, csv_tmp)
        except OSError as err:
            raise _user_paths(err, {str(csv_tmp): args.out}) from None
        if plot_tmp is not None:
            from velogym.sim.plots import save_figure, trace_figure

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
        from velogym.sim.plots import check_plot_path

        check_plot_path("--plot", args.plot)
    with output.OutputSet() as outs:
        plot_tmp = outs.add("--plot", args.plot) if args.plot else None
        speeds, curves = output.run_in_worker(power_curves, speeds)
        if plot_tmp is not None:
            from velogym.sim.plots import power_curve_figure, save_figure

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
    from velogym.sim.reproduce import reproduce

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
                              ray=args.ray is not None, options=options,
                              version=args.task_version)  # fmt: skip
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
    print(f"total {ev.seconds:.2f} s; results.json, episodes.csv, cadence_error.png, "
          f"example_ride.png and pareto.png in {out}")  # fmt: skip
    return 0


def model_options(args: argparse.Namespace) -> Any:
    """``--vecnormalize`` and ``--env-kwargs`` of ``evaluate`` and ``stress``
    (None when neither is given)."""
    from velogym.policies.model_files import ModelOptions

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


#: ``velogym train``'s env-steps without ``--steps`` or a recipe.
DEFAULT_TRAIN_STEPS = 1_000_000


def apply_recipe(args: argparse.Namespace) -> None:
    """``args`` of ``velogym train`` with ``--recipe``'s options where none was given
    (``--set``, ``--env-kwargs`` and ``--reward`` key by key), the defaults without one;
    :class:`UsageError` for a ``--task``, ``--task-version`` or ``--algo`` other than the
    recipe's, or for a missing ``--task`` / ``--algo`` without a recipe."""
    from velogym.train.recipes import RECIPES

    if args.recipe is None:
        for option, value in (("--task", args.task), ("--algo", args.algo)):
            if value is None:
                raise UsageError(f"{option} is required without --recipe (recipes: "
                                 f"{', '.join(RECIPES)})")  # fmt: skip
        args.steps = DEFAULT_TRAIN_STEPS if args.steps is None else args.steps
        return
    recipe = RECIPES[args.recipe]
    for option, name in (
        ("--task", "task"),
        ("--task-version", "task_version"),
        ("--algo", "algo"),
    ):
        given, wanted = getattr(args, name), getattr(recipe, name)
        if given is not None and given != wanted:
            raise UsageError(f"{option} {given} with --recipe {args.recipe}, which trains "
                             f"{option} {wanted}: drop {option} or the recipe")  # fmt: skip
        setattr(args, name, wanted)
    for name in ("steps", "reward_until", "profile", "warm_start") + ("select_stress",) * bool(
            args.seeds):  # fmt: skip
        if getattr(args, name) is None:
            setattr(args, name, getattr(recipe, name))
    if args.profile_from is None and recipe.profile_from:
        args.profile_from = [f"{step}={name}" for step, name in recipe.profile_from]
    args.set = [f"{key}={json.dumps(value)}" for key, value in recipe.overrides.items()] + args.set
    for option, name in (("--env-kwargs", "env_kwargs"), ("--reward", "reward")):
        given = _json_object(option, getattr(args, name)) or {}
        merged = {**getattr(recipe, name), **given}
        setattr(args, name, json.dumps(merged) if merged else None)


def train_config(args: argparse.Namespace) -> tuple[Any, list[int] | None, bool]:
    """The run ``velogym train``'s ``args`` ask for, checked: its
    :class:`~velogym.train.config.TrainConfig`, the seeds of ``--seeds`` (None for one run) and
    whether they run as Ray tasks. Nothing is written."""
    from velogym import train

    apply_recipe(args)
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
    out = args.out or f"out/train/{args.recipe or f'{args.task}-{args.algo}'}{suffix}"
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
                            reward=reward, reward_until=args.reward_until,
                            torch_threads=args.torch_threads,
                            backend=args.backend, env_runners=args.env_runners,
                            envs_per_runner=args.envs_per_runner,
                            ray_address=ray_address, profile=args.profile,
                            profile_from=train.parse_profile_from(args.profile_from),
                            task_version=args.task_version, warm_start=args.warm_start,
                            warm_start_steps=args.warm_start_steps)  # fmt: skip
    selects = (args.select_shift_ratio, args.select_stall_rate, args.select_stress)
    if seeds is None and any(x is not None for x in selects):
        raise UsageError("--select-shift-ratio / --select-stall-rate / --select-stress choose "
                         "each seed's checkpoint of a sweep: give them with --seeds")  # fmt: skip
    return cfg, seeds, sweep_ray


def cmd_train(args: argparse.Namespace) -> int:
    from velogym import train

    cfg, seeds, sweep_ray = train_config(args)
    if seeds is not None:
        return _train_sweep(args, cfg, seeds, sweep_ray)
    out = cfg.out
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
    stress = None if args.select_stress is None else train.StressRule(rides=args.select_stress)
    result = train.train_seeds(cfg, seeds, rule=rule, stress=stress, ray=ray,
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

        from velogym.train import rllib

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
