"""Tunes the ``pid-both`` baseline's parameters on random training episodes
(never on a suite's seeds) and records the result, or checks the record
against the core (``--check``, run by ``tests/test_baselines.py``).

The objective is the task's own mean episode return over ``--episodes``
random episodes of ``--env-id`` (default ``velogym/Ride-v2``; any registered
Ride task id works unchanged), reset with the fixed seeds ``--seed-start``,
``--seed-start + 1``, ... in one native vector env (``gym.make_vec``) with
the env kwargs every baseline is evaluated with
(``velogym.policies.BASELINE_ENV_KWARGS``). The default seeds, from
``TUNING_SEED_START`` = 2**40, are far from the suite's test and validation
seeds (2**63 + 0..3, 2**63 + 1000..1003) and are random training episodes as
``velogym train`` samples them (reset seeds below 2**62).

The search is a coordinate descent: from ``START`` (the ``pid`` baseline's
gains and the issue's untuned shifter: ±6 rpm for 0.5 s, one shift in 2 s)
each parameter in turn is moved by its step (a factor for the gains, an
amount for the thresholds and times) up, then down, and keeps moving while
the return improves; a round without an improvement halves every step; the
search stops after ``--rounds`` rounds or when no step is left above its
floor. The best parameters are rounded to 3 significant digits,
re-evaluated, and written with the search space, the seeds, the metrics of
``pid-both``, ``fuzzy-both`` and ``pid`` on the same episodes (mean return,
mean |cadence error|, shifts per minute) and the command to the record of the
task tuned on: ``docs/baselines/pid-both-tuning.json`` for Ride-v2, whose
result is the defaults of ``velogym_core::policy::pid_both``, and
``docs/baselines/pid-both-v3-tuning.json`` for Ride-v3, whose result is
``velogym_core::policy::PID_BOTH_RIDE_V3``, the ``pid-both-v3`` baseline (the
script prints the Rust constants). The core is the one source of truth, and
``--check`` fails while a record and the core differ.

    python tools/tune_pid_both.py                            # tune on velogym/Ride-v2, write its record
    python tools/tune_pid_both.py --env-id velogym/Ride-v3   # pid-both-v3's record
    python tools/tune_pid_both.py --env-id velogym/Ride-v1 --out /tmp/v1.json
    python tools/tune_pid_both.py --check                    # the core == every record's result
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "docs" / "baselines" / "pid-both-tuning.json"
#: Each tuned parameter set's record, by the task it was tuned on: the ``pid_both``
#: defaults on Ride-v2, the ``pid-both-v3`` baseline (the core's ``PID_BOTH_RIDE_V3``) on
#: Ride-v3.
RECORDS = {
    "velogym/Ride-v2": RECORD,
    "velogym/Ride-v3": ROOT / "docs" / "baselines" / "pid-both-v3-tuning.json",
}
#: First reset seed of the tuning episodes: far below the suite's seeds (>= 2**63).
TUNING_SEED_START = 2**40
DEFAULT_EPISODES = 128
DEFAULT_ROUNDS = 8

#: Where the search starts: the ``pid`` baseline's gains and an untuned shifter.
START = {
    "kp": 0.03,
    "ki": 0.04,
    "kd": 0.003,
    "down_threshold_rpm": 6.0,
    "up_threshold_rpm": 6.0,
    "persistence_s": 0.5,
    "min_interval_s": 2.0,
}
#: The shortest minimum interval searched, s.
MIN_INTERVAL_LOW_S = 1.1
#: Each parameter's move: ``("factor", f)`` multiplies or divides by ``f``,
#: ``("add", d)`` adds or subtracts ``d``; the bounds it stays in; the smallest
#: move still tried (steps halve towards it).
SPACE: dict[str, dict[str, Any]] = {
    "kp": {"move": "factor", "step": 2.0, "floor": 1.1, "low": 1e-4, "high": 10.0},
    "ki": {"move": "factor", "step": 2.0, "floor": 1.1, "low": 1e-4, "high": 10.0},
    "kd": {"move": "factor", "step": 2.0, "floor": 1.1, "low": 1e-5, "high": 1.0},
    "down_threshold_rpm": {"move": "add", "step": 2.0, "floor": 0.25, "low": 0.5, "high": 30.0},
    "up_threshold_rpm": {"move": "add", "step": 2.0, "floor": 0.25, "low": 0.5, "high": 30.0},
    "persistence_s": {"move": "add", "step": 0.4, "floor": 0.05, "low": 0.0, "high": 10.0},
    # Above 1 s, as a production shifter's: three shifts within 2 s are the stress
    # tests' chatter failure, and a shift within 1 s of another is chatter.
    "min_interval_s": {
        "move": "add",
        "step": 1.0,
        "floor": 0.1,
        "low": MIN_INTERVAL_LOW_S,
        "high": 20.0,
    },
}
#: The policies compared on the tuning episodes.
COMPARED = ("pid-both", "fuzzy-both", "pid")


def _round(x: float) -> float:
    """``x`` to 3 significant digits (0 stays 0)."""
    return 0.0 if x == 0 else float(f"{x:.3g}")


class Objective:
    """Mean return and metrics of a baseline on fixed training episodes of a
    task id, in one native vector env reused for every evaluation."""

    def __init__(self, env_id: str, episodes: int, seed_start: int):
        import gymnasium as gym
        import velogym  # noqa: F401  (registers the tasks)
        from velogym.policies import BASELINE_ENV_KWARGS

        self.env_id = env_id
        self.env_kwargs = dict(BASELINE_ENV_KWARGS)
        self.seeds = [seed_start + i for i in range(episodes)]
        self.vec = gym.make_vec(env_id, num_envs=episodes, **self.env_kwargs)
        self.evaluations = 0
        self._returns: dict[tuple[float, ...], float] = {}

    def metrics(self, kind: str, params: Mapping[str, float] | None = None) -> dict[str, float]:
        """Mean return, mean |cadence error| (rpm) and shifts per minute of
        baseline ``kind`` (``velogym.baselines``) with ``params``."""
        from velogym.baselines import make_policy
        from velogym.evaluation import run_first_episodes

        policy = make_policy(kind, self.vec, **dict(params or {}))

        def actor(obs: np.ndarray, starts: np.ndarray) -> Any:
            return policy.predict(obs, episode_start=starts)[0]

        stats, finished, _ = run_first_episodes(self.vec, actor, self.seeds,
                                                [None] * len(self.seeds))  # fmt: skip
        if not finished.all():
            raise RuntimeError(f"{int((~finished).sum())} episodes did not finish")
        self.evaluations += 1
        return {
            "mean_return": float(np.mean(stats["return"])),
            "mean_abs_cadence_error_rpm": float(np.mean(stats["mean_abs_cadence_error_rpm"])),
            "shifts_per_min": float(np.mean(stats["shifts_per_min"])),
        }

    def __call__(self, params: Mapping[str, float]) -> float:
        """The mean return of ``pid_both`` with ``params`` (each point evaluated once)."""
        key = tuple(float(params[k]) for k in START)
        if key not in self._returns:
            self._returns[key] = self.metrics("pid_both", params)["mean_return"]
        return self._returns[key]


def _moved(name: str, value: float, step: float, sign: int) -> float:
    s = SPACE[name]
    v = value * step**sign if s["move"] == "factor" else value + sign * step
    return min(max(v, s["low"]), s["high"])


def coordinate_descent(objective: Objective, rounds: int, log: Any) -> tuple[dict, float, list]:
    """The best parameters found from :data:`START`, their return and the trace."""
    best = dict(START)
    best_value = objective(best)
    trace = [{"params": dict(best), "mean_return": best_value}]
    steps = {k: s["step"] for k, s in SPACE.items()}
    for r in range(rounds):
        improved = False
        for name in SPACE:
            if not (steps[name] > SPACE[name]["floor"]):
                continue
            for sign in (1, -1):
                moved_any = False
                while True:
                    candidate = dict(best, **{name: _moved(name, best[name], steps[name], sign)})
                    if candidate[name] == best[name]:
                        break
                    value = objective(candidate)
                    trace.append({"params": dict(candidate), "mean_return": value})
                    print(f"round {r + 1} {name} = {candidate[name]:.4g}: {value:.2f}"
                          f" (best {best_value:.2f})", file=log)  # fmt: skip
                    if value <= best_value:
                        break
                    best, best_value, moved_any, improved = candidate, value, True, True
                if moved_any:
                    break
        if not improved:
            steps = {k: (1 + v) / 2 if SPACE[k]["move"] == "factor" else v / 2
                     for k, v in steps.items()}  # fmt: skip
            if all(not (steps[k] > SPACE[k]["floor"]) for k in SPACE):
                break
    return best, best_value, trace


def rust_constants(params: Mapping[str, float], env_id: str = "velogym/Ride-v2") -> str:
    """The parameters as the lines of ``env-core/src/policy/pid_both.rs``: the defaults'
    constants for Ride-v2's record, ``PID_BOTH_RIDE_V3``'s fields for Ride-v3's."""
    if env_id == "velogym/Ride-v3":
        fields = "\n".join(f"    {k}: {float(v)!r}," for k, v in params.items())
        return f"pub const PID_BOTH_RIDE_V3: PidBothParams = PidBothParams {{\n{fields}\n}};"
    names = {"kp": "DEFAULT_PID_BOTH_KP", "ki": "DEFAULT_PID_BOTH_KI",
             "kd": "DEFAULT_PID_BOTH_KD", "down_threshold_rpm": "DEFAULT_DOWN_THRESHOLD_RPM",
             "up_threshold_rpm": "DEFAULT_UP_THRESHOLD_RPM",
             "persistence_s": "DEFAULT_PERSISTENCE_S",
             "min_interval_s": "DEFAULT_MIN_INTERVAL_S"}  # fmt: skip
    return "\n".join(f"pub const {names[k]}: f64 = {float(v)!r};" for k, v in params.items())


def core_parameters(env_id: str) -> dict[str, float]:
    """The core's ``pid_both`` parameters tuned on ``env_id``, read through the bindings:
    the defaults (Ride-v2), or ``pid-both-v3``'s (Ride-v3)."""
    from velogym.baselines import PidBothPolicy, PidBothV3Policy

    cls = PidBothV3Policy if env_id == "velogym/Ride-v3" else PidBothPolicy
    config = cls(env_config={"task": "ride"}).config
    return {k: float(config[k]) for k in START}


def check(record_path: Path) -> int:
    """0 if the core's parameters tuned on the record's task equal the record's result,
    else 1 (and says which differ)."""
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        result = record["result"]
        env_id = record["env_id"]
    except (OSError, ValueError, KeyError) as err:
        print(f"cannot read the tuning record {record_path}: {err}", file=sys.stderr)
        return 1
    core = core_parameters(env_id)
    wrong = {k: (core[k], result.get(k)) for k in START if result.get(k) != core[k]}
    extra = sorted(set(result) - set(START))
    if wrong or extra:
        for k, (c, r) in wrong.items():
            print(f"pid_both.{k}: the core's value for {env_id} is {c}, {record_path.name} "
                  f"says {r}", file=sys.stderr)  # fmt: skip
        if extra:
            print(f"{record_path.name} has unknown parameters {extra}", file=sys.stderr)
        print(f"rerun the tuning or set the core's parameters to:\n"
              f"{rust_constants(result, env_id)}", file=sys.stderr)  # fmt: skip
        return 1
    print(f"the core's pid_both parameters for {env_id} are {record_path.name}'s result "
          f"({record['episodes']} episodes)")  # fmt: skip
    return 0


def tune(args: argparse.Namespace) -> dict[str, Any]:
    """Runs the search and the comparison; the record."""
    started = time.perf_counter()
    objective = Objective(args.env_id, args.episodes, args.seed_start)
    best, _, trace = coordinate_descent(objective, args.rounds, sys.stderr)
    result = {k: _round(v) for k, v in best.items()}
    compared = {"pid-both": objective.metrics("pid_both", result),
                "fuzzy-both": objective.metrics("fuzzy_both"),
                "pid": objective.metrics("pid")}  # fmt: skip
    command = ["python", "tools/tune_pid_both.py", "--env-id", args.env_id,
               "--episodes", str(args.episodes), "--seed-start", str(args.seed_start),
               "--rounds", str(args.rounds)]  # fmt: skip
    return {
        "env_id": args.env_id,
        "env_kwargs": objective.env_kwargs,
        "objective": "mean episode return (the task's own reward) of pid_both",
        "seeds": {
            "start": args.seed_start,
            "count": args.episodes,
            "note": "reset seeds of random training episodes; the suite's test seeds "
            "are 2**63 + 0..3 and its validation seeds 2**63 + 1000..1003",
        },
        "episodes": args.episodes,
        "method": "coordinate descent from `start`, steps halved after a round without an "
        "improvement; the best point rounded to 3 significant digits",
        "search_space": SPACE,
        "start": START,
        "rounds": args.rounds,
        "evaluations": objective.evaluations,
        "seconds": round(time.perf_counter() - started, 1),
        "result": result,
        "metrics": compared,
        "trace": trace,
        "command": shlex.join(command),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env-id", default="velogym/Ride-v2", help="the Ride task to tune on")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help="training episodes per evaluation (one vector env)")  # fmt: skip
    parser.add_argument("--seed-start", type=int, default=TUNING_SEED_START,
                        help="first reset seed (below 2**62: training episodes)")  # fmt: skip
    parser.add_argument("--rounds", type=int, default=DEFAULT_ROUNDS, help="rounds at most")
    parser.add_argument("--out", type=Path,
                        help="the record to write (default: --env-id's in docs/baselines, "
                        "if it has one) or, with --check, to check")  # fmt: skip
    parser.add_argument("--check", action="store_true",
                        help="only check that the core's parameters are the records' results "
                        "(every record of docs/baselines, or --out)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.check:
        paths = [args.out] if args.out else list(RECORDS.values())
        return max(check(path) for path in paths)
    if args.out is None:
        if args.env_id not in RECORDS:
            parser.error(f"--env-id {args.env_id} has no record in docs/baselines: give --out")
        args.out = RECORDS[args.env_id]
    if args.episodes < 1 or args.rounds < 1:
        parser.error("--episodes and --rounds must be at least 1")
    if args.seed_start < 0 or args.seed_start + args.episodes > 2**62:
        parser.error(f"--seed-start = {args.seed_start}: the seeds must lie in [0, 2**62), "
                     "away from the suite's")  # fmt: skip
    record = tune(args)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    for name, m in record["metrics"].items():
        print(
            f"{name:>10}: return {m['mean_return']:.1f}, |error| "
            f"{m['mean_abs_cadence_error_rpm']:.2f} rpm, {m['shifts_per_min']:.2f} shifts/min"
        )
    print(f"tuned parameters ({record['evaluations']} evaluations, {record['seconds']} s), "
          f"written to {args.out}:\n{json.dumps(record['result'])}\n"
          f"the core's parameters (env-core/src/policy/pid_both.rs):\n"
          f"{rust_constants(record['result'], args.env_id)}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
