"""How much of agent-ride-v3's excess of stress cadence failures the rides' target cadences
explain: the 2000 harsh rides of issue 20's stress goal (``velogym stress --task ride
--task-version 3 --rides 2000``, ride k reset with seed k) ridden by the agent and by
``pid-both`` as they are, and again with each ride's target cadence clamped into the
default profile's range (the default training distribution's; the stress tests' targets
reach beyond it on both sides), everything else of the ride the same:
the ride's reset options as ``VectorEnv.replay_options`` gives them, the same reset seed,
so the same wind. A ride whose target already lies in the range is the same ride both
ways. Written to ``docs/training/stress-targets-v3.json`` (the rides that leave the cadence
band on feasible time, ``fail_cadence_feasible``, by policy and way), or checked against
it with ``--check`` (run by ``tests/test_stress_targets.py``), which re-rides the first
``--check-rides`` rides. :func:`render` gives the record as the ``stress-targets`` block of ``docs/agents.md``
(``tools/readme_figures.py`` writes it). The rides are deterministic: the record
is the same on any machine.

    python tools/stress_targets.py           # ride 4 x 2000 rides (minutes), write the record
    python tools/stress_targets.py --check   # re-ride the first 200 of each, compare
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from velogym import _core
from velogym.evaluation.runner import make_vec_env, run_first_episodes
from velogym.evaluation.stress_compare import paired_difference
from velogym.policies.loading import load_policy

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "docs" / "training" / "stress-targets-v3.json"
FORMAT = 1
TASK, VERSION, PROFILE, SEED, RIDES = "ride", 3, "harsh", 0, 2000
#: The agent and the baseline it is compared with (issue 20's stress goal).
POLICIES = ("agent-ride-v3", "pid-both")
#: The failure counted: leaving the cadence band on feasible time.
STAT = "fail_cadence_feasible"
#: Rides per vector env.
BATCH = 500


def profile(name: str) -> dict[str, Any]:
    """A randomization profile's distributions, as the core gives them."""
    value = _core.randomization_profile(name)
    return json.loads(value) if isinstance(value, str) else value


def default_range() -> tuple[float, float]:
    """The default profile's target cadences, rpm."""
    lo, hi = profile("default")["target_cadence_rpm"]
    return float(lo), float(hi)


def ride_options(rides: int) -> list[dict[str, Any]]:
    """Each ride's reset options (ride k reset with seed ``SEED + k``)."""
    probe = make_vec_env(TASK, 1, {"randomization": profile(PROFILE)}, None, VERSION)
    options = []
    for k in range(rides):
        probe.reset_each([SEED + k], [None])
        options.append(dict(probe.replay_options(0)))
    probe.close()
    return options


def clamped(options: list[dict[str, Any]], lo: float, hi: float) -> list[dict[str, Any]]:
    """The same options with the target cadence clamped into ``[lo, hi]``."""
    return [{**o, "target_cadence_rpm": min(max(float(o["target_cadence_rpm"]), lo), hi)}
            for o in options]  # fmt: skip


def failures(policy: str, options: list[dict[str, Any]] | None, rides: int) -> list[int]:
    """The rides in ``0 .. rides - 1`` that ``policy`` fails (:data:`STAT`), ridden with
    ``options`` (None: as ``velogym stress`` rides them, from the seed alone)."""
    source = load_policy(policy, TASK)
    kwargs = {**source.env_kwargs, "randomization": profile(PROFILE)}
    failed: list[int] = []
    for first in range(0, rides, BATCH):
        m = min(BATCH, rides - first)
        vec = make_vec_env(TASK, m, kwargs, source.name, VERSION)
        seeds = [SEED + first + i for i in range(m)]
        opts = [None] * m if options is None else options[first : first + m]
        stats, finished, _ = run_first_episodes(vec, source.actor(vec), seeds, opts)
        vec.close()
        if not finished.all():
            raise RuntimeError(f"{policy}: rides {first}..{first + m - 1} did not all end")
        failed += [first + int(i) for i in np.flatnonzero(stats[STAT] > 0)]
    return failed


def ride_all(rides: int) -> dict[str, Any]:
    """Every policy's failing rides, both ways, and each ride's target cadence."""
    lo, hi = default_range()
    options = ride_options(rides)
    return {
        "format": FORMAT, "task": TASK, "task_version": VERSION, "profile": PROFILE,
        "seed": SEED, "rides": rides, "stat": STAT, "range_rpm": [lo, hi],
        "target_cadence_rpm": [round(float(o["target_cadence_rpm"]), 6) for o in options],
        "failed": {name: {"as_ridden": failures(name, None, rides),
                          "clamped": failures(name, clamped(options, lo, hi), rides)}
                   for name in POLICIES},
    }  # fmt: skip


def differences(doc: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """Where ``now``, a ride of the first ``now["rides"]`` rides, differs from the record
    ``doc``: the rides' target cadences, and each policy's failing rides each way."""
    rides = now["rides"]
    wrong = []
    if now["range_rpm"] != doc["range_rpm"]:
        wrong.append(f"the range is {now['range_rpm']}, the record's {doc['range_rpm']}")
    if now["target_cadence_rpm"] != doc["target_cadence_rpm"][:rides]:
        wrong.append("the rides' target cadences differ from the record's")
    for name, ways in doc["failed"].items():
        for way, recorded in ways.items():
            want = [k for k in recorded if k < rides]
            got = now["failed"].get(name, {}).get(way)
            if got != want:
                wrong.append(f"{name} {way}: rides {got} fail now, the record says {want}")
    return wrong


def _difference(doc: dict[str, Any], way: str, rides: set[int]) -> tuple[float, float, float]:
    """The agent's failure rate less the baseline's on ``rides``, with Newcombe's paired
    95 % interval."""
    agent, baseline = ({k for k in doc["failed"][name][way] if k in rides} for name in POLICIES)
    return paired_difference(len(agent & baseline), len(agent - baseline),
                             len(baseline - agent), len(rides))  # fmt: skip


def _pp(difference: tuple[float, float, float]) -> str:
    d, lo, hi = (100 * x for x in difference)
    return f"{d:+.1f} [{lo:+.1f}, {hi:+.1f}]"


def _verdict(difference: tuple[float, float, float]) -> str:
    _, lo, hi = difference
    where = "holds zero" if lo <= 0 <= hi else ("lies above zero" if lo > 0 else "lies below zero")
    return f"and the paired interval {where}"


def render(doc: dict[str, Any] | None = None) -> str:
    """The record as a table by the rides' target cadence, and what it says."""
    if doc is None:
        doc = json.loads(RECORD.read_text(encoding="utf-8"))
    lo, hi = doc["range_rpm"]
    targets = doc["target_cadence_rpm"]
    inside = {k for k, t in enumerate(targets) if lo <= t <= hi}
    bands = {f"under {lo:g} rpm": {k for k, t in enumerate(targets) if t < lo},
             f"{lo:g}-{hi:g} rpm (the default profile's)": inside,
             f"above {hi:g} rpm": {k for k, t in enumerate(targets) if t > hi},
             "all": set(range(doc["rides"]))}  # fmt: skip
    agent, baseline = POLICIES
    ways = ("as_ridden", "clamped")
    failed = {(name, way): set(doc["failed"][name][way]) for name in POLICIES for way in ways}
    for name in POLICIES:  # a ride in the range is the same ride both ways
        assert failed[name, "as_ridden"] & inside == failed[name, "clamped"] & inside, name
    rows = [f"| target cadence of the ride | rides | {agent} fails, as ridden | {baseline} "
            f"| {agent} - {baseline}, pp [paired 95 %] | {agent} fails, target clamped "
            f"into {lo:g}-{hi:g} rpm | {baseline} | {agent} - {baseline}, pp [paired 95 %] |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for band, rides in bands.items():
        cells = [band, str(len(rides))]
        for way in ways:
            cells += [str(len(failed[name, way] & rides)) for name in POLICIES]
            cells.append(_pp(_difference(doc, way, rides)))
        rows.append("| " + " | ".join(cells) + " |")
    said = [f"{len(failed[agent, way]) - len(failed[baseline, way])} rides more than "
            f"{baseline}, {_verdict(_difference(doc, way, bands['all']))}" for way in ways]  # fmt: skip
    note = (
        f"{doc['rides']} harsh rides of the stress goal (`velogym stress --task {doc['task']} "
        f"--task-version {doc['task_version']} --profile {doc['profile']} --seed {doc['seed']}`), "
        f"each failure the ride leaving the cadence band on feasible time (`{doc['stat']}`), "
        f"ridden as they are and again with the ride's target cadence clamped into the "
        f"default profile's range, the rest of the ride the same (its reset options and seed): "
        f"`python tools/stress_targets.py`, recorded in `docs/training/stress-targets-v3.json`. "
        f"As ridden, {agent} fails {said[0]}; with the targets clamped, {said[1]}."
    )
    return "\n".join([*rows, "", note])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare with the record")
    parser.add_argument("--check-rides", type=int, default=200,
                        help="rides --check re-rides (default 200)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.check:
        wrong = differences(json.loads(RECORD.read_text(encoding="utf-8")),
                            ride_all(args.check_rides))  # fmt: skip
        for line in wrong:
            print(line)
        print("differs from the record" if wrong else f"{RECORD.name}: the same")
        return 1 if wrong else 0
    doc = ride_all(RIDES)
    # One top-level key a line: the lists of rides stay on their line.
    lines = [f" {json.dumps(k)}: {json.dumps(v)}" for k, v in doc.items()]
    RECORD.write_text("{\n" + ",\n".join(lines) + "\n}\n", encoding="utf-8")
    print(f"wrote {RECORD.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
