"""The checked phrases of the training page, the agents page and the README's words on
``agent-ride-v3`` (see ``tests/doc_figures/__init__.py``).

Each figure is rebuilt from where it is decided: ``velogym train``'s defaults
(:mod:`velogym.train.config`, :mod:`velogym.train.warm_start`, the CLI's exit status, the
RL Zoo files), the shipped agents' recipes (:data:`velogym.train.recipes.RECIPES`), their
metadata (:data:`velogym.agents.SELECTED_AT`, the ``-recorded.npz`` files), the baselines'
own dwell, the recorded sweeps (``docs/training/sweeps-v3.json``,
``sweeps-shift-v3.json``, ``train-table.json``: which seed and sweep were shipped, what
each sweep changed, the machine) and issue 20's goals (``tools/readme_figures.py``) with
the generated goals blocks they are checked against.
"""

import ast
import csv
import inspect
import itertools
import json
import re
import statistics
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TRAINING, AGENTS, README = "docs/training.md", "docs/agents.md", "README.md"
ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth", 6: "sixth",
            7: "seventh", 8: "eighth", 9: "ninth", 10: "tenth", 11: "eleventh",
            12: "twelfth", 13: "thirteenth", 19: "nineteenth",
            20: "twentieth", 22: "twenty-second", 23: "twenty-third",
            24: "twenty-fourth", 25: "twenty-fifth"}  # fmt: skip
WORDS = {
    3: "three",
    4: "four",
    9: "nine",
    10: "ten",
    12: "twelve",
    20: "twentieth",
    25: "twenty-fifth",
}
NUMBERS = {5: "Five", 9: "Nine"}


def _read(path: str) -> str:
    return (ROOT / path).read_text(encoding="utf-8")


def _g(x: float) -> str:
    return f"{x:g}"


def ride_power_weight() -> float:
    """The Ride tasks' default power weight, ``RIDE_POWER_WEIGHT`` of the core (the
    reward's ``w_power`` is None in a task's configuration: the task's default)."""
    source = _read("env-core/src/env/reward.rs")
    return float(re.search(r"pub const RIDE_POWER_WEIGHT: f64 = ([\d.]+);", source)[1])


def _spaced(n: int) -> str:
    """``n`` with its thousands apart, as the pages spell it (262 144)."""
    return f"{n:,}".replace(",", " ")


def _net(arch: list[int]) -> str:
    return "-".join(map(str, arch))


def _constant(path: str, name: str) -> object:
    """The value of the module-level assignment ``name`` of the Python file ``path``."""
    tree = ast.parse(_read(path))
    (value,) = (ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                and getattr(n.targets[0], "id", "") == name)  # fmt: skip
    return value


def _sweeps(name: str) -> list[dict]:
    return json.loads(_read(f"docs/training/{name}.json"))["sweeps"]


def _shipped(sweeps: list[dict], agent: str) -> tuple[int, dict, int]:
    """(index, sweep, seed) of the shipped agent ``agent`` in its sweeps' record: the sweep
    named after it, the seed whose validation log has the shipped log's row at the agent's
    checkpoint, asserted to be the best validation score of the seeds whose choice met the
    sweep's rule."""
    from velogym.agents import SELECTED_AT, log_path

    (k,) = (k for k, s in enumerate(sweeps) if s["name"].endswith(f"({agent})"))
    step = SELECTED_AT[agent]
    with log_path(agent).open(encoding="utf-8") as f:
        (row,) = (r for r in csv.DictReader(f) if r["steps"] and int(r["steps"]) == step)
    (seed,) = (int(s) for s, log in sweeps[k]["logs"].items()
               for r in log if r["steps"] == step and r["val_score"] == float(row["val_score"]))  # fmt: skip
    best = _best_admitted(sweeps[k])
    assert best["seed"] == seed and best["selected_step"] == step, (agent, seed)
    return k, sweeps[k], seed


def _tenth(sweeps: list[dict]) -> int:
    """The index of the tenth Ride-v3 sweep, whose stress-aware choice
    (``docs/training/reselection-v3.json``) was agent-ride-v3 before the thirteenth's."""
    (k,) = (k for k, s in enumerate(sweeps)
            if s["name"].endswith("(agent-ride-v3 before pid-both-v3's start)"))  # fmt: skip
    assert ORDINALS[k + 1] == "tenth"
    return k


def _drops(sweep: dict, after: float = 4e6) -> list[float]:
    """Each seed's largest fall of the validation score below its best so far, from
    ``after`` env-steps on (past the warm start's dip)."""
    drops = []
    for log in sweep["logs"].values():
        scores = [r["val_score"] for r in log if r["steps"] >= after]
        best = list(itertools.accumulate(scores, max))
        drops.append(max(b - x for b, x in zip(best, scores, strict=True)))
    return drops


def _changed(earlier: dict, later: dict) -> set[str]:
    """The options of the sweep record ``later`` that differ from ``earlier``'s."""
    a, b = earlier["sweep"], later["sweep"]
    return {key for key in a.keys() | b.keys() if a.get(key) != b.get(key)}


def _admitted(sweep: dict) -> list[float]:
    """The validation scores of the seeds whose choice met the sweep's rule."""
    return [p["selected_validation"]["val_score"] for p in sweep["summary"]["per_seed"]
            if p["selected_met_rule"]]  # fmt: skip


def _task_config() -> dict:
    """Ride-v3's own configuration, as the core reports it."""
    return json.loads(gym.make("velogym/Ride-v3").unwrapped.config_json)


def _task_reward() -> dict:
    """Ride-v3's own reward configuration (``w_power`` None: the core's default)."""
    return _task_config()["reward"]


def _band_rates(sweep: dict) -> list[float]:
    """Each seed's rate of leaving the cadence band under the stress test, lowest first."""
    return sorted(f["fail_cadence"]["rate"] for f in sweep["stress"]["per_seed"].values())


def _off_the_band(sweep: dict) -> dict[str, bool]:
    """By seed: whether its choice leaves the cadence band under the stress test more often
    than pid-both beyond the intervals."""
    stress = sweep["stress"]
    pid_hi = stress["baseline"]["pid-both"]["fail_cadence"]["hi"]
    return {seed: f["fail_cadence"]["lo"] > pid_hi for seed, f in stress["per_seed"].items()}


def _tenth_choice() -> tuple[float, dict]:
    """The validation score and stress failures of the tenth sweep's stress-aware choice
    (``docs/training/reselection-v3.json``), agent-ride-v3 before the thirteenth's."""
    record = json.loads(_read("docs/training/reselection-v3.json"))
    chosen = record["chosen"]
    (p,) = (p for w in record["sweeps"] if w["name"] == chosen["sweep"]
            for p in w["per_seed"] if p["seed"] == chosen["seed"])  # fmt: skip
    (score,) = (c["val_score"] for c in p["candidates"] if c["step"] == p["chosen_step"])
    return score, p["stress"]


def _after_the_tenth(sweeps: list[dict], k: int) -> tuple[tuple[str, int], str]:
    """The sweeps after the tenth (index ``k``), as the training page tells them: the
    eleventh's learning rate and env-steps, the twelfth's teacher; each claim of the page
    asserted."""
    tenth, eleventh, twelfth = sweeps[k], sweeps[k + 1], sweeps[k + 2]
    tenth_score, _ = _tenth_choice()
    # the eleventh: the tenth's command but for the learning rate and the env-steps
    b = eleventh["sweep"]
    assert _changed(tenth, eleventh) == {"overrides", "steps", "stress_selection"}
    # "its seeds' scores fell as far, one of them further"; "the best of its stress-aware
    # choices scored below the tenth's choice on validation"
    assert max(_drops(eleventh)) > max(_drops(tenth)) and min(_drops(eleventh)) > 0.5 * max(
        _drops(tenth))  # fmt: skip
    assert max(_admitted(eleventh)) < tenth_score
    lr = b["overrides"]["learning_rate"].removeprefix("lin_")
    # the twelfth: the tenth's command started from another teacher
    teacher = twelfth["sweep"]["warm_start"]["teacher"]
    start = [
        next(r["val_score"] for r in log if r["steps"] == 0) for log in twelfth["logs"].values()
    ]
    before = [
        next(r["val_score"] for r in log if r["steps"] == 0) for log in tenth["logs"].values()
    ]
    assert min(start) > max(before)  # "start from a better clone"
    assert max(_drops(twelfth)) < min(_drops(tenth))  # "climb without the falls"
    err = "mean_abs_cadence_error_rpm"
    mine = [p["test"][err]["point"] for p in twelfth["summary"]["per_seed"]]
    earlier = [p["test"][err]["point"] for s in sweeps[: k + 2] for p in s["summary"]["per_seed"]]
    baseline = twelfth["summary"]["per_seed"][0]["test"][teacher][err]["point"]
    assert max(mine) < min(earlier) and max(mine) < baseline
    # "two of them leave the cadence band far more often than pid-both"
    assert sum(_off_the_band(twelfth).values()) == 2
    assert len(_admitted(twelfth)) == 1 and _admitted(twelfth)[0] < tenth_score
    _thirteenth(sweeps, k + 3, teacher)
    _fourteenth(sweeps, k + 4)
    _fifteenth(sweeps, k + 5)
    _sixteenth(sweeps, k + 6)
    _seventeenth(sweeps, k + 7)
    _eighteenth(sweeps, k + 8)
    _nineteenth(sweeps, k + 9)
    _twentieth(sweeps, k + 10)
    _twenty_first(sweeps, k + 11)
    _twenty_second(sweeps, k + 12)
    _twenty_third(sweeps, k + 13)
    _twenty_fourth(sweeps, k + 14)
    _twenty_fifth(sweeps, k + 15)
    return (lr, b["steps"] // 10**6), teacher


def _thirteenth(sweeps: list[dict], k: int, teacher: str) -> None:
    """The training page's thirteenth sweep (index ``k``): the twelfth's command with the
    error integral observed; two seeds admitted by the stress-aware rule, the best above the
    tenth's choice and the teacher on validation, so it was agent-ride-v3 until the
    nineteenth; under the stress test that seed leaves the cadence band more often than
    pid-both beyond the intervals, and the tenth's choice does not."""
    from velogym.baselines import make_policy
    from velogym.evaluation.runner import make_vec_env
    from velogym.policies import BASELINE_ENV_KWARGS
    from velogym.policies.loading import BASELINES
    from velogym.train.validation import Validation

    twelfth, thirteenth = sweeps[k - 1], sweeps[k]
    assert _changed(twelfth, thirteenth) == {"env_kwargs"}
    integral = {**twelfth["sweep"]["env_kwargs"], "observe_error_integral": True}
    assert thirteenth["sweep"]["env_kwargs"] == integral
    tenth_score, tenth_stress = _tenth_choice()
    scores = _admitted(thirteenth)
    split = Validation.build("ride", BASELINE_ENV_KWARGS, version=3)
    split.run_references()
    split.vec = make_vec_env("ride", len(split.seeds), split.env_kwargs, version=3)
    pid = make_policy(BASELINES[teacher], split.vec)
    theirs = split.evaluate(lambda obs: pid.predict(obs)[0])["val_score"]
    split.vec.close()
    assert len(scores) == 2 and max(scores) > max(tenth_score, theirs), (scores, theirs)
    per_seed = thirteenth["summary"]["per_seed"]
    best = max((p for p in per_seed if p["selected_met_rule"]),
               key=lambda p: p["selected_validation"]["val_score"])  # fmt: skip
    assert best == _best_admitted(thirteenth) and best["seed"] == 0  # "its first seed"
    assert thirteenth["name"].endswith("(agent-ride-v3 before the cheaper shifts)")
    # "until the nineteenth": the nineteenth's agent came after it
    assert sweeps[k + 6]["name"].endswith("(agent-ride-v3 before the wide targets)")
    assert _off_the_band(thirteenth)[str(best["seed"])]
    pid_hi = thirteenth["stress"]["baseline"]["pid-both"]["fail_cadence"]["hi"]
    assert tenth_stress["fail_cadence"]["lo"] <= pid_hi  # "which the tenth's choice does not"


def _best_admitted(sweep: dict) -> dict:
    """The seed of ``sweep`` its rule ships: the best validation score of the seeds whose
    choice met the sweep's rule (the thirteenth's was agent-ride-v3 before the nineteenth's,
    the nineteenth's before the twenty-second's)."""
    return max((p for p in sweep["summary"]["per_seed"] if p["selected_met_rule"]),
               key=lambda p: p["selected_validation"]["val_score"])  # fmt: skip


def _fourteenth(sweeps: list[dict], k: int) -> None:
    """The training page's fourteenth sweep (index ``k``): the thirteenth's command on the
    ``harsh_riders`` profile; the best of its stress-aware choices below agent-ride-v3 on
    validation; under stress two of its seeds leave the cadence band more often than
    pid-both beyond the intervals."""
    thirteenth, fourteenth = sweeps[k - 1], sweeps[k]
    assert _changed(thirteenth, fourteenth) == {"profile"}
    assert fourteenth["sweep"]["profile"] == "harsh_riders"
    assert max(_admitted(fourteenth)) < max(_admitted(thirteenth))
    assert sum(_off_the_band(fourteenth).values()) == 2


def _fifteenth(sweeps: list[dict], k: int) -> None:
    """The training page's fifteenth sweep (index ``k``): the recipe (the thirteenth's
    command) with force changes priced at three steps' reward instead of the task's one;
    every seed's test force variation below every seed's of the thirteenth, one about half
    pid-both's; the best stress-aware choice below agent-ride-v3 on validation; under stress
    every seed leaves the cadence band more often than pid-both beyond the intervals."""

    thirteenth, fifteenth = sweeps[k - 2], sweeps[k]
    assert _changed(thirteenth, fifteenth) == {"reward"}
    task = _task_reward()["force_cost"]
    priced = {**thirteenth["sweep"]["reward"], "force_cost": 3}
    assert (task, fifteenth["sweep"]["reward"]) == (1, priced)
    var = "force_variation_per_s"

    def variation(sweep: dict) -> list[float]:
        return [p["test"][var]["point"] for p in sweep["summary"]["per_seed"]]

    pid = fifteenth["summary"]["per_seed"][0]["test"]["pid-both"][var]["point"]
    assert max(variation(fifteenth)) < min(variation(thirteenth))
    assert [0.4 < v / pid < 0.6 for v in variation(fifteenth)].count(True) == 1
    assert max(_admitted(fifteenth)) < max(_admitted(thirteenth))
    assert all(_off_the_band(fifteenth).values())


def _sixteenth(sweeps: list[dict], k: int) -> None:
    """The training page's sixteenth sweep (index ``k``): the recipe (the thirteenth's
    command) on the ``wide_cadence`` profile, chosen on twice as many stress-validation rides;
    no checkpoint admitted; under stress two of its seeds leave the cadence band more often
    than pid-both beyond the intervals and none stalls more often."""
    thirteenth, sixteenth = sweeps[k - 3], sweeps[k]
    assert _changed(thirteenth, sixteenth) == {"profile", "stress_selection"}
    assert sixteenth["sweep"]["profile"] == "wide_cadence"
    rides = [s["sweep"]["stress_selection"]["rides"] for s in (thirteenth, sixteenth)]
    assert rides[1] == 2 * rides[0] == sixteenth["stress"]["rides"]  # "as the stress test's"
    assert _admitted(sixteenth) == []
    assert sum(_off_the_band(sixteenth).values()) == 2
    stress = sixteenth["stress"]
    pid_hi = stress["baseline"]["pid-both"]["stalled"]["hi"]
    assert all(f["stalled"]["lo"] <= pid_hi for f in stress["per_seed"].values())


def _seventeenth(sweeps: list[dict], k: int) -> None:
    """The training page's seventeenth sweep (index ``k``): the recipe (the thirteenth's
    command) on the ``wide_mass`` profile, the stress tests' rider masses, which reach the
    suite's heavy and light riders and the default ones do not; one checkpoint admitted,
    below agent-ride-v3 on validation; under stress two seeds leave the cadence band more
    often than pid-both beyond the intervals."""
    from velogym import _core, suites
    from velogym.evaluation.basics import DEFAULT_SUITE

    thirteenth, seventeenth = sweeps[k - 4], sweeps[k]
    assert _changed(thirteenth, seventeenth) == {"profile"}
    assert seventeenth["sweep"]["profile"] == "wide_mass"
    lo, hi = json.loads(_core.randomization_profile("default"))["rider_mass_kg"]
    wide = json.loads(_core.randomization_profile("wide_mass"))["rider_mass_kg"]
    masses = {s.name: s.options["rider_mass_kg"] for s in suites.load(DEFAULT_SUITE).scenarios
              if s.name in ("heavy-rider", "light-rider")}  # fmt: skip
    assert all(not lo <= m <= hi and wide[0] <= m <= wide[1] for m in masses.values()), masses
    assert len(_admitted(seventeenth)) == 1
    assert max(_admitted(seventeenth)) < max(_admitted(thirteenth))
    assert sum(_off_the_band(seventeenth).values()) == 2


def _eighteenth(sweeps: list[dict], k: int) -> None:
    """The training page's eighteenth sweep (index ``k``): the recipe (the thirteenth's
    command) with twice the task's power weight in training; no checkpoint admitted; two of
    the fallback's choices above agent-ride-v3 on validation and in test return, both as
    high as pid-both-v3's within the intervals; under stress every seed leaves the cadence
    band more often than pid-both beyond the intervals and one stalls more often."""

    thirteenth, eighteenth = sweeps[k - 5], sweeps[k]
    assert _changed(thirteenth, eighteenth) == {"reward"}
    assert _task_reward()["w_power"] is None
    task = ride_power_weight()
    doubled = {**thirteenth["sweep"]["reward"], "w_power": 2 * task}
    assert eighteenth["sweep"]["reward"] == doubled
    phrase = f"""(`--reward '{{"w_power": {2 * task:.1f}}}'` over the task's {_g(task)};"""
    assert phrase in " ".join(_read(TRAINING).split()), phrase
    assert _admitted(eighteenth) == []
    shipped = _best_admitted(thirteenth)
    ours = shipped["selected_validation"]["val_score"]
    per_seed = eighteenth["summary"]["per_seed"]
    above = [p for p in per_seed if p["selected_validation"]["val_score"] > ours]
    assert len(above) == 2
    assert all(p["test"]["return"]["point"] > shipped["test"]["return"]["point"] for p in above)
    pid = per_seed[0]["test"]["pid-both-v3"]["return"]
    overlap = [p["test"]["return"]["lo"] <= pid["hi"] and pid["lo"] <= p["test"]["return"]["hi"]
               for p in above]  # fmt: skip
    assert all(overlap)
    assert all(_off_the_band(eighteenth).values())
    stress = eighteenth["stress"]
    pid_hi = stress["baseline"]["pid-both"]["stalled"]["hi"]
    assert [f["stalled"]["lo"] > pid_hi for f in stress["per_seed"].values()].count(True) == 1


def _nineteenth(sweeps: list[dict], k: int) -> None:
    """The training page's nineteenth sweep (index ``k``): the recipe as it was (the
    thirteenth's command) with half the task's shift cost in training, the recipe since; one
    checkpoint admitted, above the thirteenth's agent on validation, so it was agent-ride-v3
    until the twenty-second's; its test cadence error below pid-both-v3's and within the thirteenth's agent's
    interval; under stress it does not leave the cadence band more often than pid-both
    beyond the intervals, the other two seeds do."""
    from velogym.train.recipes import RECIPES

    thirteenth, nineteenth = sweeps[k - 6], sweeps[k]
    assert _changed(thirteenth, nineteenth) == {"reward"}
    task = _task_reward()["shift_cost"]
    halved = {**thirteenth["sweep"]["reward"], "shift_cost": task / 2}
    assert nineteenth["sweep"]["reward"] == halved == RECIPES["agent-ride-v3"].reward
    phrase = f"""(`--reward '{{"shift_cost": {_g(task / 2)}}}'` over the task's {_g(task)})"""
    assert phrase in " ".join(_read(TRAINING).split()), phrase
    before = _best_admitted(thirteenth)
    (admitted,) = _admitted(nineteenth)
    assert admitted > before["selected_validation"]["val_score"]
    per_seed = nineteenth["summary"]["per_seed"]
    (best,) = (p for p in per_seed if p["selected_met_rule"])
    assert best == _best_admitted(nineteenth) and best["seed"] == 0
    assert ORDINALS[k + 4] == "twenty-second"  # "until the twenty-second's" (its check)
    err = "mean_abs_cadence_error_rpm"
    ours = before["test"][err]["point"]
    assert best["test"][err]["point"] < best["test"]["pid-both-v3"][err]["point"]
    assert best["test"][err]["lo"] <= ours <= best["test"][err]["hi"]
    off = _off_the_band(nineteenth)
    assert not off[str(best["seed"])] and sum(off.values()) == 2


def _twentieth(sweeps: list[dict], k: int) -> None:
    """The training page's twentieth sweep (index ``k``): the nineteenth's command (the
    recipe) on the ``harsh_riders`` profile, as the fourteenth the thirteenth's; one
    checkpoint admitted, below agent-ride-v3 on validation; under stress its seeds close
    together, their median below the nineteenth's, two of three off the band beyond the
    intervals and every one more often than agent-ride-v3; on the test seeds every seed's
    cadence error above agent-ride-v3's, two seeds' force variation below pid-both's."""
    from velogym.train.recipes import RECIPES

    thirteenth, fourteenth, nineteenth, twentieth = (sweeps[k - i] for i in (7, 6, 1, 0))
    assert _changed(nineteenth, twentieth) == {"profile"} == _changed(thirteenth, fourteenth)
    assert twentieth["sweep"]["profile"] == fourteenth["sweep"]["profile"] == "harsh_riders"
    assert twentieth["sweep"]["reward"] == RECIPES["agent-ride-v3"].reward  # "the recipe"
    agent = _best_admitted(nineteenth)  # agent-ride-v3 then
    (admitted,) = _admitted(twentieth)
    assert admitted < agent["selected_validation"]["val_score"]

    ours = nineteenth["stress"]["per_seed"][str(agent["seed"])]["fail_cadence"]["rate"]
    theirs, before = _band_rates(twentieth), _band_rates(nineteenth)
    assert theirs[-1] - theirs[0] < 0.25 * (before[-1] - before[0])  # "close together"
    assert statistics.median(theirs) < statistics.median(before)
    assert sum(_off_the_band(twentieth).values()) == 2 and theirs[0] > ours
    err, var = "mean_abs_cadence_error_rpm", "force_variation_per_s"
    per_seed = twentieth["summary"]["per_seed"]
    assert all(p["test"][err]["point"] > agent["test"][err]["point"] for p in per_seed)
    pid = per_seed[0]["test"]["pid-both"][var]["point"]
    assert [p["test"][var]["point"] < pid for p in per_seed].count(True) == 2


def _twenty_first(sweeps: list[dict], k: int) -> None:
    """The training page's twenty-first sweep (index ``k``): the recipe with a shift cost in
    training between the task's and the nineteenth's; every seed shifting less than every
    seed of the nineteenth and at most half as often as pid-both-v3 (which agent-ride-v3
    does not, the thirteenth's agent did); two checkpoints admitted, both below agent-ride-v3
    on validation; under stress two seeds within pid-both's intervals, their median below the
    nineteenth's; every seed's test cadence error above agent-ride-v3's."""
    from velogym.train.recipes import RECIPES

    thirteenth, nineteenth, last = sweeps[k - 8], sweeps[k - 2], sweeps[k]
    assert _changed(nineteenth, last) == {"reward"}
    task = _task_reward()["shift_cost"]
    cost = last["sweep"]["reward"]["shift_cost"]
    assert last["sweep"]["reward"] == {**RECIPES["agent-ride-v3"].reward, "shift_cost": cost}
    assert nineteenth["sweep"]["reward"]["shift_cost"] < cost < task
    phrase = f"""(`--reward '{{"shift_cost": {_g(cost)}}}'`)"""
    assert phrase in " ".join(_read(TRAINING).split()), phrase
    agent = _best_admitted(nineteenth)  # agent-ride-v3 then
    km, err = "shifts_per_km", "mean_abs_cadence_error_rpm"

    def shifts(sweep: dict) -> list[float]:
        return [p["test"][km]["point"] for p in sweep["summary"]["per_seed"]]

    pid_v3 = last["summary"]["per_seed"][0]["test"]["pid-both-v3"][km]["point"]
    assert max(shifts(last)) < min(shifts(nineteenth)) and max(shifts(last)) <= 0.5 * pid_v3
    assert agent["test"][km]["point"] > 0.5 * pid_v3  # "which agent-ride-v3 does not"
    assert _best_admitted(thirteenth)["test"][km]["point"] <= 0.5 * pid_v3
    admitted = _admitted(last)
    assert len(admitted) == 2 and max(admitted) < agent["selected_validation"]["val_score"]
    off = _off_the_band(last)
    assert sum(off.values()) == 1

    assert statistics.median(_band_rates(last)) < statistics.median(_band_rates(nineteenth))
    assert all(p["test"][err]["point"] > agent["test"][err]["point"]
               for p in last["summary"]["per_seed"])  # fmt: skip


def _twenty_second(sweeps: list[dict], k: int) -> None:
    """The training page's twenty-second sweep (index ``k``): the nineteenth's command (the
    recipe then) on the ``wide_cadence`` profile, the recipe since; two checkpoints
    admitted, the better above the nineteenth's agent on validation, so it is agent-ride-v3
    now; on the test seeds it shifts less than the nineteenth's agent with a cadence error
    within that agent's interval; under stress the seeds lie close together, their median
    below the nineteenth's, but every one leaves the cadence band more often than pid-both
    beyond the intervals and than the nineteenth's agent."""
    from velogym.train.recipes import RECIPES

    nineteenth, last = sweeps[k - 3], sweeps[k]
    assert _changed(nineteenth, last) == {"profile"}
    assert last["sweep"]["profile"] == RECIPES["agent-ride-v3"].profile == "wide_cadence"
    before = _best_admitted(nineteenth)
    admitted = _admitted(last)
    assert len(admitted) == 2 and max(admitted) > before["selected_validation"]["val_score"]
    assert _best_admitted(last)["seed"] == 1  # "its seed 1 was agent-ride-v3"
    best = _best_admitted(last)
    km, err = "shifts_per_km", "mean_abs_cadence_error_rpm"
    assert best["test"][km]["point"] < before["test"][km]["point"]
    assert best["test"][err]["lo"] <= before["test"][err]["point"] <= best["test"][err]["hi"]
    theirs, earlier = _band_rates(last), _band_rates(nineteenth)
    assert theirs[-1] - theirs[0] < 0.03 and statistics.median(theirs) < statistics.median(earlier)
    ours = nineteenth["stress"]["per_seed"][str(before["seed"])]["fail_cadence"]["rate"]
    assert all(_off_the_band(last).values()) and theirs[0] > ours


def _twenty_third(sweeps: list[dict], k: int) -> None:
    """The training page's twenty-third sweep (index ``k``): the recipe (the twenty-second's
    command) with a curriculum of profiles, its checkpoints chosen by the paired test on
    2000 rides; one seed's checkpoint admitted, the first any Ride-v3 sweep has under that
    test, so it is agent-ride-v3 now; under stress on the test's own rides it meets the
    stress goal against pid-both, where the twenty-second's agent did not, and the other
    seed 2's choice (the sweep's own rule's) does not."""
    from velogym.train.recipes import RECIPES
    from velogym.train.stress_selection import StressRule

    before, last = sweeps[k - 1], sweeps[k]
    recipe = RECIPES["agent-ride-v3"]
    assert _changed(before, last) == {"profile_from", "stress_selection"}
    assert [tuple(st) for st in last["sweep"]["profile_from"]] == list(recipe.profile_from)
    assert last["sweep"]["stress_selection"] == StressRule(rides=recipe.select_stress).to_json()
    assert recipe.select_stress == StressRule().rides
    assert _admitted(last) == [_best_admitted(last)["selected_validation"]["val_score"]]
    assert _shipped(sweeps, "agent-ride-v3")[::2] == (k, 1)  # "its seed 1"
    # its validation score below the twenty-second's agent's, which the paired test refuses
    assert max(_admitted(last)) < _best_admitted(before)["selected_validation"]["val_score"]
    off = _off_the_band(last)
    assert not off["1"] and off["2"], off
    # the curriculum's first stages
    assert recipe.profile == "wide_cadence" and [n for _, n in recipe.profile_from] == [
        "harsh_riders", "harsh"]  # fmt: skip


def _shipped_row(sweeps: list[dict]) -> dict:
    """The per-seed summary of the seed agent-ride-v3 was shipped from (its choice is the
    shipped checkpoint: :func:`_shipped` asserts it)."""
    _, sweep, seed = _shipped(sweeps, "agent-ride-v3")
    (row,) = (p for p in sweep["summary"]["per_seed"] if p["seed"] == seed)
    return row


def _twenty_fourth(sweeps: list[dict], k: int) -> None:
    """The training page's twenty-fourth sweep (index ``k``): the recipe with the force
    change priced three times over in training; every seed's force varies less on the test
    seeds than the shipped agent's, no checkpoint meets the paired stress test, every seed's
    choice leaves the cadence band more often than pid-both under the stress test, and every
    seed has checkpoints from the harsh stage on that stall more often than pid-both."""
    from velogym.train.recipes import RECIPES

    before, last = sweeps[k - 1], sweeps[k]
    assert ORDINALS[k + 1] == "twenty-fourth"
    assert _changed(before, last) == {"reward"}
    recipe_reward = dict(RECIPES["agent-ride-v3"].reward)
    assert last["sweep"]["reward"] == {
        **recipe_reward,
        "force_cost": 3 * _task_reward()["force_cost"],
    }
    # "as the fifteenth did" (index 14)
    assert sweeps[14]["sweep"]["reward"]["force_cost"] == last["sweep"]["reward"]["force_cost"]
    assert _admitted(last) == []
    var = "force_variation_per_s"
    agent = _shipped_row(sweeps)
    assert (
        max(p["test"][var]["point"] for p in last["summary"]["per_seed"])
        < agent["test"][var]["point"]
    )
    assert all(_off_the_band(last).values())
    harsh = max(step for step, _ in last["sweep"]["profile_from"])
    for p in last["summary"]["per_seed"]:
        late = [c for c in p["stress_validation"]["candidates"] if c["step"] >= harsh]
        assert any(c["paired"]["stalled"]["lo"] > 0 for c in late), p["seed"]


def _twenty_fifth(sweeps: list[dict], k: int) -> None:
    """The training page's twenty-fifth sweep (index ``k``): the recipe (the twenty-third's
    command) with twice as many force levels; every seed's force varies less on the test
    seeds than the shipped agent's, two seeds' choices shift at most half as often as
    pid-both-v3, no checkpoint meets the paired stress test and no seed's validation score
    reaches the shipped agent's."""
    from velogym.train.recipes import RECIPES

    recipe, last = RECIPES["agent-ride-v3"], sweeps[k]
    assert ORDINALS[k + 1] == "twenty-fifth"
    assert _changed(sweeps[k - 2], last) == {"env_kwargs"}
    default = _task_config()["force_levels"]
    levels = last["sweep"]["env_kwargs"]["force_levels"]
    assert last["sweep"]["env_kwargs"] == {**recipe.env_kwargs, "force_levels": levels}
    assert levels - 1 == 2 * (default - 1)  # each level half the size
    assert _admitted(last) == []
    agent = _shipped_row(sweeps)
    seeds = last["summary"]["per_seed"]
    var, shifts = "force_variation_per_s", "shifts_per_km"
    assert max(p["test"][var]["point"] for p in seeds) < agent["test"][var]["point"]
    half = [p["test"][shifts]["point"] <= 0.5 * p["test"]["pid-both-v3"][shifts]["point"]
            for p in seeds]  # fmt: skip
    assert sum(half) == 2
    best = max(r["val_score"] for log in last["logs"].values() for r in log)
    assert best < agent["selected_validation"]["val_score"]


def _median_score(sweep: dict) -> float:
    return statistics.median(p["selected_validation"]["val_score"]
                             for p in sweep["summary"]["per_seed"])  # fmt: skip


def _curve_captions(page: str, stem: str) -> dict[int, str]:
    """The alt text of each sweep's learning-curve figure on ``page``, by the sweep's index."""
    found = re.findall(rf"!\[([^\]]*)\]\(learning-curves/{stem}-(\d+)\.png\)", _read(page))
    return {int(k): alt for alt, k in found}


def _goal_row(page: str, block: str, title: str) -> list[str]:
    """The cells of the row ``title`` of the generated goals block ``block`` of ``page``."""
    text = _read(page)
    body = text[text.index(f"<!-- {block}:begin") : text.index(f"<!-- {block}:end -->")]
    (row,) = (line for line in body.splitlines() if line.startswith(f"| {title} |"))
    return [c.strip() for c in re.split(r"(?<!\\)\|", row.strip("|"))]


def phrases() -> list[tuple[str, str]]:
    """(page, phrase) for each figure of these pages' prose, rebuilt from the code."""
    return [
        *_defaults(),
        *_ride_v3_sweeps(),
        *_shift_v3_sweeps(),
        *_agents(),
        *_goals(),
        *_stress_choice(),
        *_paired_choice(),
    ]


def _defaults() -> list[tuple[str, str]]:
    """``velogym train``'s defaults, limits and outputs as the training page states them."""
    from velogym.cli.commands import EXIT_BAD_INPUT
    from velogym.policies.loading import reference
    from velogym.train import config, warm_start
    from velogym.train.validation import Validation

    ppo, envs, every = config.PPO_DEFAULTS, config.DEFAULT_ENVS, config.DEFAULT_EVAL_EVERY
    # the validation seeds: 2^63 + offset + k
    seeds = config.VALIDATION_SEEDS
    power = seeds[0].bit_length() - 1
    offset = seeds[0] - 2**power
    assert seeds == tuple(2**power + offset + k for k in range(len(seeds)))
    # the score: 0 at constant's returns, 100 at the task's reference baseline's
    low, high = np.array([1.0, -3.0]), np.array([5.0, 7.0])
    split = Validation("ride", {}, 1, [0, 1], [None, None], np.array([0, 1]), 2,
                       ref_returns={reference("ride", 1): high, "constant": low})  # fmt: skip
    zero, hundred = split.score(low), split.score(high)
    # refused input: a TrainingError is a ValueError, which the CLI exits on with EXIT_BAD_INPUT
    assert issubclass(config.TrainingError, ValueError)
    assert "except (ValueError, OSError)" in _read("python/velogym/cli/parser.py")
    config.hyperparameters("ppo", envs["ppo"], {"net_arch": [8] * config.MAX_LAYERS})
    try:
        config.hyperparameters("ppo", envs["ppo"], {"net_arch": [8] * (config.MAX_LAYERS + 1)})
    except config.TrainingError:
        pass
    else:  # pragma: no cover
        raise AssertionError("more than MAX_LAYERS layers accepted")
    # "lin_<x>": SB3's LinearSchedule from x to its end at --steps
    (end,) = re.findall(r"LinearSchedule\(learning_rate_start\(value\), ([\d.]+), 1\.0\)",
                        inspect.getsource(config.schedule))  # fmt: skip
    # the candidates' seeds, and the RL Zoo file's envs
    candidates = json.loads(_read("docs/training/train-table.json"))["candidates"]
    (n_seeds,) = {len(c["summary"]["per_seed"]) for c in candidates}
    (zoo_envs,) = {
        int(n) for n in re.findall(r"n_envs: (\d+)", _read("python/velogym/zoo/ppo.yml"))
    }
    assert zoo_envs == envs["ppo"]
    return [
        (TRAINING, f"by default: {envs['ppo']} envs of {ppo['n_steps']}-step rollouts, "
         f"minibatches of {ppo['batch_size']}, {ppo['n_epochs']} epochs"),
        (TRAINING, f"steps (PPO {_spaced(every['ppo'])}, SAC {_spaced(every['sac'])}) the "
         "deterministic policy"),
        (TRAINING, f"with their own seeds (2^{power} + {offset} + k)"),
        (TRAINING, f"with the score ({zero:g} = constant, {hundred:g} = the task's reference "
         "baseline"),
        (TRAINING, f"These are refused with exit status {EXIT_BAD_INPUT} and a message"),
        (TRAINING, f"a boolean for a number, more than {config.MAX_LAYERS} layers)"),
        (TRAINING, f"decays it linearly to {float(end):g} at"),
        (AGENTS, f"The learning rate decays linearly to {float(end):g}."),
        (TRAINING, f"on each of {n_seeds} seeds, on the task's own reward"),
        (TRAINING, f"env-steps (default {_spaced(warm_start.DEFAULT_STEPS)})"),
        (TRAINING, f"the baseline's actions, {warm_start.DEFAULT_EPOCHS} passes in minibatches of "
         f"{warm_start.MINIBATCH} with the model's own Adam"),
        (TRAINING, f"each of its rare shifts counts {WORDS[round(warm_start.SHIFT_WEIGHT)]} times "
         "a step it held the gear"),
        (TRAINING, f"({zoo_envs} for PPO) rather than velogym's native batch"),
    ]  # fmt: skip


def _shows_the_sweep(agent: str, figure: str, pages: tuple[str, ...] = (README, AGENTS)) -> None:
    """``pages`` show, as every seed of ``agent``'s sweep, the learning curves ``figure`` of
    the sweep it was shipped from."""
    folders = {README: "docs/learning-curves", AGENTS: "learning-curves"}
    for page, folder in ((page, folders[page]) for page in pages):
        (shown,) = re.findall(rf"!\[every seed of {agent}'s sweep\]\({folder}/([^)]+)\)",
                              _read(page))  # fmt: skip
        assert shown == figure, (page, shown, figure)


def _ride_v3_sweeps() -> list[tuple[str, str]]:
    """The Ride-v3 sweeps as the training page tells them: what each changed (their
    record's options), the baselines' dwell, the fine error's scale, the figures' captions."""
    from velogym import agents
    from velogym.policies import baselines
    from velogym.policies.loading import load_policy
    from velogym.train.config import PPO_DEFAULTS

    sweeps = _sweeps("sweeps-v3")
    options = [s["sweep"] for s in sweeps]
    shipped, last, _ = _shipped(sweeps, "agent-ride-v3")
    tenth = _tenth(sweeps)
    # the second sweep: pid-both's own dwell
    dwell = baselines.PidBothPolicy(gym.make("velogym/Ride-v3")).config["min_interval_s"]
    assert options[0]["env_kwargs"] is None
    assert options[1]["env_kwargs"]["min_shift_interval_s"] == dwell
    # the third: GAE's lambda
    lam = options[2]["overrides"]["gae_lambda"]
    assert "gae_lambda" not in options[1]["overrides"]
    # the sixth: the force-ceiling cost
    assert options[4]["reward"] is None
    cost = options[5]["reward"]["force_ceiling_cost"]
    # the eighth: the wider network, at about half the env-steps a second
    net = options[7]["overrides"]["net_arch"]
    assert "net_arch" not in options[6]["overrides"]
    rate = [statistics.median(p["steps_per_s"] for p in sweeps[k]["summary"]["per_seed"])
            for k in (6, 7)]  # fmt: skip
    assert 0.4 < rate[1] / rate[0] < 0.6, rate
    # the ninth: the best median validation score of the first ten (the rule of the agents
    # shipped before the stress-aware choice); the shipped sweep's machine's cores
    ninth = max(range(tenth + 1), key=lambda k: _median_score(sweeps[k]))
    assert sweeps[ninth]["name"].endswith("(agent-ride-v3 before the stress-aware choice)")
    assert ninth == tenth - 1
    cores = last["machine"]["cores"]
    # the fine error: 1 rpm is a twenty-fifth of the spread the agent's inputs are scaled by
    agent = np.load(agents.path("agent-ride-v3"))
    seen = gym.make("velogym/Ride-v3", **load_policy("agent-ride-v3", "ride").env_kwargs)
    index = seen.unwrapped.observation_names.index("cadence_error_rpm")
    spread = 5 * round(float(np.sqrt(agent["obs_var"][index])) / 5)
    # the learning curves' captions, one per sweep in the record's order
    captions = _curve_captions(TRAINING, "sweep-v3")
    assert sorted(captions) == list(range(len(sweeps)))
    costs = {k: options[k]["reward"]["force_ceiling_cost"] for k in (ninth, tenth)}
    eleventh, twelfth = _after_the_tenth(sweeps, tenth)
    assert shipped == tenth + 13
    dearer = options[shipped - 2]["reward"]["shift_cost"]
    _shows_the_sweep("agent-ride-v3", f"sweep-v3-{shipped}.png")
    want = {
        2: f"every seed with the dwell and lambda {_g(lam)}",
        7: f"every seed with a {_net(net)} network",
        ninth: f"every seed with a force-ceiling cost of {_g(costs[ninth])}",
        tenth: f"every seed with a force-ceiling cost of {_g(costs[tenth])}",
        tenth + 1: f"every seed with the learning rate from {eleventh[0]} over {eleventh[1]} M "
        "env-steps",
        tenth + 2: f"every seed started from {twelfth}'s rides",
        tenth + 3: f"every seed started from {twelfth}'s rides with the error integral "
        "observed (agent-ride-v3 before the cheaper shifts)",
        tenth + 4: "every seed on the harsh riders' profile",
        tenth + 5: "every seed with force changes priced three times over",
        shipped - 4: "every seed with half the task's shift cost (agent-ride-v3 before the wide "
        "targets)",
        shipped - 3: "every seed of the nineteenth's command on the harsh riders' profile",
        shipped - 2: f"every seed with a shift cost of {_g(dearer)}",
        shipped - 1: "every seed on the stress tests' target cadences (agent-ride-v3 before the "
        "curriculum)",
        shipped: "every seed with a curriculum toward the harsh profile (agent-ride-v3)",
    }
    assert f"cost of {_g(costs[tenth])} (agent-ride-v3" in sweeps[tenth]["name"]
    for k, alt in want.items():
        assert captions[k] == alt, (k, captions[k], alt)
    lr = (options[tenth]["overrides"]["learning_rate"].removeprefix("lin_"),
          options[tenth]["steps"] // 10**6)  # fmt: skip
    return [
        (TRAINING, f"The eleventh trains the tenth's command with the learning rate decaying from "
         f"{eleventh[0]} over {eleventh[1]} M env-steps instead of from {lr[0]} over "
         f"{lr[1]} M"),
        (TRAINING, f"because the tenth's validation scores fell by up to "
         f"{WORDS[round(max(_drops(sweeps[tenth])))]} points"),
        (TRAINING, f"within three minutes of training on {cores} cores"),
        (TRAINING, f"'s own {_g(dwell)} s dwell between shifts"),
        (TRAINING, f"the third also sets GAE's λ to {_g(lam)}"),
        (TRAINING, f"1 rpm is a {WORDS[round(spread)]} of the spread of the cadence error"),
        (TRAINING, f"The sixth trains the fifth's agent with a cost of {_g(cost)} of a step's "
         "reward for each step at full force"),
        (TRAINING, f"The eighth trains the seventh's agent with a {_net(net)} network instead of "
         f"the default {_net(PPO_DEFAULTS['net_arch'])}"),
        *((TRAINING, alt) for alt in want.values()),
    ]  # fmt: skip


def _shift_v3_sweeps() -> list[tuple[str, str]]:
    """The Shift-v3 curriculum and its sweeps, from the recipe, the record and the task."""
    from velogym.policies import baselines
    from velogym.train.config import PPO_DEFAULTS
    from velogym.train.recipes import RECIPES

    recipe = RECIPES["agent-shift-v3"]
    sweeps = _sweeps("sweeps-shift-v3")
    options = [s["sweep"] for s in sweeps]
    k, first, _ = _shipped(sweeps, "agent-shift-v3")
    assert k == 0 and first["sweep"]["reward_until"] == recipe.reward_until
    _shows_the_sweep("agent-shift-v3", f"sweep-shift-v3-{k}.png", (README,))
    dwell = baselines.ThresholdShiftPolicy(gym.make("velogym/Shift-v3")).config["min_interval_s"]
    assert recipe.env_kwargs["min_shift_interval_s"] == dwell
    # the second sweep's gamma and its horizon, a control period / (1 - gamma)
    period = json.loads(gym.make("velogym/Shift-v3").unwrapped._core.config_json)["sim"][
        "control_period_s"
    ]
    gamma, default = options[1]["overrides"]["gamma"], PPO_DEFAULTS["gamma"]
    net = options[2]["overrides"]["net_arch"]
    captions = _curve_captions(TRAINING, "sweep-shift-v3")
    want = {1: f"every seed of the curriculum with gamma {_g(gamma)}",
            2: f"every seed of the curriculum with a {_net(net)} network"}  # fmt: skip
    for i, alt in want.items():
        assert captions[i] == alt, (i, captions[i], alt)
    return [
        (TRAINING, f"from env-step {recipe.reward_until / 1e6:.0f} M on trains on the task's "
         "own reward"),
        (TRAINING, f"'s {_g(dwell)} s dwell, a policy's choice"),
        (TRAINING, f"the same with \u03b3 {_g(gamma)} (a horizon of about "
         f"{period / (1 - gamma):.0f} s instead of {period / (1 - default):.0f} s"),
        (TRAINING, f"The third, the first with a {_net(net)} network"),
        *((TRAINING, alt) for alt in want.values()),
    ]  # fmt: skip


def _agents() -> list[tuple[str, str]]:
    """The shipped agents as the agents page describes them: their recipes, the sweeps they
    were chosen from, the recorded observations the tests check them on."""
    from velogym.policies import baselines
    from velogym.train.config import PPO_CLASSIC, PPO_DEFAULTS
    from velogym.train.recipes import RECIPES

    # the recorded observations of every shipped agent
    recorded = _constant("tools/ship_agent.py", "RECORDED")
    files = sorted((ROOT / "python/velogym/agents").glob("*-recorded.npz"))
    assert files and {len(np.load(f)["observations"]) for f in files} == {recorded}
    # agent-ride-v3's recipe and sweep
    ride = RECIPES["agent-ride-v3"]
    dwell = baselines.PidBothPolicy(gym.make("velogym/Ride-v3")).config["min_interval_s"]
    assert ride.env_kwargs["min_shift_interval_s"] == dwell
    lr = ride.overrides["learning_rate"].removeprefix("lin_")
    k, sweep, seed = _shipped(_sweeps("sweeps-v3"), "agent-ride-v3")
    assert {key: sweep["sweep"]["overrides"][key] for key in ride.overrides} == ride.overrides
    n_seeds = len(sweep["summary"]["per_seed"])
    rides = _constant("tools/readme_figures.py", "STRESS_RIDES")
    assert sweep["stress"]["rides"] == rides
    # agent-shift-v3's
    shift = RECIPES["agent-shift-v3"]
    _, shift_sweep, shift_seed = _shipped(_sweeps("sweeps-shift-v3"), "agent-shift-v3")
    assert shift_sweep["sweep"]["steps"] == shift.steps
    threshold = baselines.ThresholdShiftPolicy(gym.make("velogym/Shift-v3"))
    assert shift.env_kwargs["min_shift_interval_s"] == threshold.config["min_interval_s"]
    # agent-ride: the classic settings' envs, as the table's classic candidate ran them
    candidates = json.loads(_read("docs/training/train-table.json"))["candidates"]
    (classic,) = (c for c in candidates if c["overrides"]
                  == {key: PPO_CLASSIC[key] for key in c["overrides"]} != {})  # fmt: skip
    assert re.search(rf"--envs {classic['envs']} --set n_steps={PPO_CLASSIC['n_steps']} ",
                     _read(AGENTS))  # fmt: skip
    return [
        (AGENTS, f"actions on {recorded} recorded observations"),
        (AGENTS, f"with the learning rate decaying linearly from {lr}, GAE's λ at "
         f"{_g(ride.overrides['gae_lambda'])},"),
        (AGENTS, f"'s own {_g(dwell)} s dwell between shifts, and the fine cadence"),
        (AGENTS, f"a {_net(ride.overrides['net_arch'])} network instead of the default "
         f"{_net(PPO_DEFAULTS['net_arch'])}, and trained"),
        (AGENTS, f"It is seed {seed} of the {ORDINALS[k + 1]} {WORDS[n_seeds]}-seed sweep"),
        (AGENTS, f"on the suite's test seeds and on {rides} harsh rides"),
        (AGENTS, f"for {ride.profile_from[0][0] / 1e6:.0f} M env-steps, then their riders and "
         "bikes too"),
        (AGENTS, f"then from {ride.profile_from[1][0] / 1e6:.0f} M on the stress test's own "
         "distribution"),
        (AGENTS, f"seeds that, on {ride.select_stress} harsh rides apart from the"),
        (AGENTS, f"shifts at almost no cost for the first {shift.reward_until / 1e6:.0f} M "
         "env-steps"),
        (AGENTS, f"then the task's own reward up to {shift.steps / 1e6:.0f} M, holding"),
        (AGENTS, f"'s {_g(shift.env_kwargs['min_shift_interval_s'])} s dwell. Without the "
         "curriculum"),
        (AGENTS, f"It is seed {shift_seed} of a {WORDS[len(shift_sweep['summary']['per_seed'])]}"
         "-seed sweep"),
        (AGENTS, f": {classic['envs']} envs) and five changes"),
    ]  # fmt: skip


def _goals() -> list[tuple[str, str]]:
    """Issue 20's cadence-error goal (``tools/readme_figures.py``) as the README and the
    agents page measure the agents against it, from their generated goals blocks."""
    error = "mean_abs_cadence_error_rpm"
    (ride,) = (g[2] for g in _constant("tools/readme_figures.py", "SUITE_GOALS") if g[1] == error)
    (shift,) = (g[2] for g in _constant("tools/readme_figures.py", "SHIFT_GOALS") if g[1] == error)
    # agent-ride-v3 (README): "holds the cadence as closely as pid-both-v3 within the noise",
    # "shifts N % less often than pid-both-v3 (the goal asks for half)", "its force varies
    # less than pid-both-v3's and more than pid-both's", "its return is above pid-both's
    # beyond the noise and level with pid-both-v3's within it", "on harsh rides it stalls
    # less often than either PID and leaves the cadence band as often as pid-both within the
    # paired interval, but more often than pid-both-v3 beyond it"
    title = r"mean \|cadence error\| rpm ≤ {} x {}'s"
    row = _goal_row(README, "agent-ride-v3", title.format(_g(ride), "pid-both-v3"))
    agent, pid, pid_v3, fuzzy = map(float, row[1:5])
    low, high = map(float, re.search(r"\[([+-][\d.]+), ([+-][\d.]+)\]", row[5]).groups())
    assert pid_v3 < min(pid, fuzzy) and low < 0 < high and agent < min(pid, fuzzy), row
    row = _goal_row(README, "agent-ride-v3",
                    f"(not the goal) the same on feasible time, ≤ {_g(ride)} x pid-both-v3's")  # fmt: skip
    agent, *baselines = map(float, row[1:5])
    assert agent < min(baselines) and re.search(r"\[-[\d.]+, -[\d.]+\]", row[5]), row
    row = _goal_row(README, "agent-ride-v3", "shifts/km ≤ 0.5 x pid-both-v3's")
    agent, pid, pid_v3 = map(float, row[1:4])
    assert 0.5 * pid_v3 < agent < min(pid, pid_v3) and row[-1] == "**no**", row
    fewer = f"shifts {100 * (1 - agent / pid_v3):.0f} % less often than"  # pid-both-v3
    row = _goal_row(README, "agent-ride-v3", "force variation /s ≤ fuzzy-both's")
    agent, pid, pid_v3 = map(float, row[1:4])
    assert pid < agent < pid_v3, row
    row = _goal_row(README, "agent-ride-v3", "score above pid-both-v3's")
    assert re.search(r"return -\d+ \[-\d+, \+\d+\]", row[5]), row
    assert row[-1] == "**no** (within the noise)", row
    row = _goal_row(README, "agent-ride-v3", "score above pid-both's")
    assert re.search(r"return \+\d+ \[\+\d+, \+\d+\]", row[5]), row
    row = _goal_row(README, "agent-ride-v3", "stalled (all time)")
    assert all(re.fullmatch(r"-[\d.]+ \[-[\d.]+, -[\d.]+\]", cell) for cell in row[4:6]), row
    row = _goal_row(README, "agent-ride-v3", "fail_cadence")
    assert re.fullmatch(r"\+[\d.]+ \[-[\d.]+, \+[\d.]+\]", row[4]), row  # pid-both
    assert re.fullmatch(r"\+[\d.]+ \[\+[\d.]+, \+[\d.]+\]", row[5]) and row[-1] == "**no**", row
    # agent-shift-v3: above threshold-shift's beyond the noise, below fuzzy-shift's, but not by
    # the goal's margin
    row = _goal_row(AGENTS, "agent-shift-v3", title.format(_g(shift), "fuzzy-shift"))
    agent, fuzzy, threshold = map(float, row[1:4])
    assert shift * fuzzy < agent < fuzzy and agent > threshold, row
    row = _goal_row(AGENTS, "agent-shift-v3", title.format(1, "threshold-shift").replace(
        "≤ 1 x threshold-shift's", "≤ threshold-shift's"))  # fmt: skip
    low = float(re.search(r"\[([+-][\d.]+),", row[4])[1])
    assert low > 0, row  # beyond the noise
    return [(AGENTS, f"'s but not {100 * (1 - shift):.0f} % lower"), (README, fewer)]


def _stress_choice() -> list[tuple[str, str]]:
    """The stress-aware choice as the training and agents pages tell it, from its record
    (``docs/training/reselection-v3.json``) and the sweeps' (``sweeps-v3.json``)."""
    from velogym.evaluation import CONFIDENCE
    from velogym.train.stress_selection import eligible_by_overlap

    record = json.loads(_read("docs/training/reselection-v3.json"))
    sweeps = {s["name"]: s for s in _sweeps("sweeps-v3")}
    (net,) = {_net(sweeps[w["name"]]["sweep"]["overrides"]["net_arch"]) for w in record["sweeps"]}
    names = [w["name"] for w in record["sweeps"]]
    ninth, tenth = (list(sweeps).index(n) for n in names[-2:])
    assert (ORDINALS[ninth + 1], ORDINALS[tenth + 1]) == ("ninth", "tenth")
    # the seeds without an eligible checkpoint; the tenth's all have one
    seeds = [(w["name"], p) for w in record["sweeps"] for p in w["per_seed"]]
    without = sum(p["chosen_step"] is None for _, p in seeds)
    assert all(p["chosen_step"] is not None for n, p in seeds if n == names[-1])
    chosen = record["chosen"]["seed"]
    # on the stress test's rides: every choice reaches down to pid-both's force limit interval;
    # one, the tenth's seed 0, not to its cadence band
    tested = record["sweeps"][-1]["stress"]["baseline"]["pid-both"]
    above = [(n, p["seed"]) for n, p in seeds if p["chosen_step"] is not None
             and not eligible_by_overlap(p["stress"], tested)]  # fmt: skip
    ((where, worse),) = above
    assert where == names[-1]
    (fails,) = {k for k in ("fail_cadence", "fail_force_saturated")
                if p_stress(record, where, worse)[k]["lo"] > tested[k]["hi"]}  # fmt: skip
    assert fails == "fail_cadence"
    # the agent shipped before: the ninth's best seed by validation
    before = max(sweeps[names[-2]]["summary"]["per_seed"],
                 key=lambda p: p["selected_validation"]["val_score"])["seed"]  # fmt: skip
    return [
        (TRAINING, f"beyond the {100 * CONFIDENCE:.0f} % Wilson intervals, and takes the one"),
        (TRAINING, f"applied without training to the {WORDS[len(names)]} {net} sweeps' saved"),
        (
            TRAINING,
            f"{NUMBERS[without]} of the {NUMBERS[len(seeds)].lower()} seeds have no "
            "eligible checkpoint",
        ),
        (TRAINING, f"tenth sweep has one, and its seed {chosen} has the best validation score"),
        (TRAINING, f"other seeds' choices but the tenth's seed {worse}, which leaves the cadence"),
        (TRAINING, f"where the ninth's seed {before}, shipped before, scored above it"),
    ]


def _paired_choice() -> list[tuple[str, str]]:
    """The stress goal's own test as the training page tells it, from its record
    (``docs/training/reselection-paired-v3.json``) and the sweeps' (``sweeps-v3.json``)."""
    from velogym.train.stress_selection import StressRule, eligible

    record = json.loads(_read("docs/training/reselection-paired-v3.json"))
    sweeps = {s["name"]: s for s in _sweeps("sweeps-v3")}
    order = list(sweeps)
    names = [w["name"] for w in record["sweeps"]]
    assert [ORDINALS[order.index(n) + 1] for n in names] == [
        "nineteenth", "twentieth", "twenty-second"]  # fmt: skip
    # "the agent shipped then among them": the sweep before the shipped agent's
    assert _shipped(list(sweeps.values()), "agent-ride-v3")[0] == order.index(names[-1]) + 1
    assert record["rule"] == StressRule().to_json() and StressRule().rides == 2000
    seeds = [p for w in record["sweeps"] for p in w["per_seed"]]
    assert len(seeds) == 9 and not any(eligible(c) for p in seeds for c in p["candidates"])
    assert all(p["chosen_step"] is None for p in seeds) and record["chosen"] is None
    admitted = sum(p["selected_met_rule"] for n in names
                   for p in sweeps[n]["summary"]["per_seed"])  # fmt: skip
    # each seed's candidate nearest to eligible (the renderer's)
    nearest = [min(p["candidates"], key=lambda c: (max(q["lo"] for q in c["paired"].values()),
                                                   c["step"]))["paired"] for p in seeds]  # fmt: skip
    assert all(n["fail_cadence"]["lo"] > 0 and n["stalled"]["hi"] < 0 for n in nearest)
    assert 2 * sum(n["fail_force_saturated"]["lo"] > 0 for n in nearest) > len(nearest)
    # the rule before: Wilson intervals on 1000 rides, some 3 points on either side
    base = sweeps[names[-1]]["summary"]["selection"]["stress_baseline"]["failures"]["fail_cadence"]
    assert sweeps[names[-1]]["summary"]["selection"]["stress"]["rides"] == 1000
    half = round(100 * (base["hi"] - base["rate"]))
    assert half == 3, base
    goal = record["sweeps"][-1]["stress"]["rides"]
    assert goal == StressRule().rides == 2000
    return [
        (TRAINING, f"No checkpoint of the {WORDS[len(seeds)]} seeds is eligible"),
        (TRAINING, f"admitted checkpoints of {WORDS[admitted]} of them"),
        (TRAINING, "Wilson interval on 1000 rides reaches down to"),
        (
            TRAINING,
            f"is some {half} points wide on either side, so a checkpoint about "
            f"{2 * half} points worse passes",
        ),
        (TRAINING, f"controllers ride by ride on {goal} rides (Newcombe's interval"),
        (TRAINING, f"on the same {StressRule().rides} harsh rides as"),
        (TRAINING, f"(seeds {_spaced(StressRule().seed)} on), no failure kind"),
    ]


def p_stress(record: dict, sweep: str, seed: int) -> dict:
    """The stress test's failures of ``seed``'s choice in ``sweep`` of the record."""
    (w,) = (w for w in record["sweeps"] if w["name"] == sweep)
    (p,) = (p for p in w["per_seed"] if p["seed"] == seed)
    return p["stress"]
