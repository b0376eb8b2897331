"""Several training seeds as one run (``velogym train --seeds N``): each seed
trains into ``seed-<s>/`` under ``--out``, its checkpoint is chosen by a
:class:`SelectionRule` fixed before training (recorded in ``sweep.json``),
the chosen policy is evaluated on the suite's test seeds, and the sweep is
summarized over seeds (``summary.json``, ``summary.md``, ``learning_curves.png``).

| file | holds |
| --- | --- |
| ``sweep.json`` | written before the first seed trains: the task, algorithm, backend, seeds, steps, options and the selection rule; ``--resume`` refuses a sweep folder whose ``sweep.json`` differs |
| ``seed-<s>/`` | a ``velogym train`` folder (log, checkpoints, each with ``policy.npz``, the final files) and ``selected/``: ``policy.npz`` of the chosen checkpoint and ``evaluate/`` (``velogym evaluate`` of it against the task's fuzzy baseline and ``constant`` on the suite's test seeds) |
| ``summary.json`` | per seed: the chosen step, its validation row, whether it met the rule, the wall-clock time at which validation first reached the fuzzy baseline's cadence error, and the test-seed metrics with their 95 % bootstrap intervals; over seeds: the median, the minimum and the maximum of each |
| ``summary.md`` | the same as a table |
| ``learning_curves.png`` | every seed's validation score and cadence error against env-steps and against wall-clock time, the fuzzy baseline dashed |

Seeds train one after another in this process; with ``ray`` (``--ray
[ADDRESS]``, the SB3 backend) each seed is one Ray task that trains in a
folder of its node and sends it back whole, so the sweep folder is the one
the local run writes. ``--resume`` continues the seeds that did not finish
(from their latest checkpoint) and skips those that did.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import shutil
import tarfile
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velogym.evaluation.stress_report import StressResult
from velogym.train.checkpoints import checkpoint_dirs, checkpoint_name
from velogym.train.config import (
    DEFAULT_TASK_VERSION,
    LOG_COLUMNS,
    SUITE,
    TrainConfig,
    TrainingError,
    check_task_version,
    env_id,
)
from velogym.train.files import atomic_file, copy_atomic, write_json
from velogym.train.stress_selection import StressRule, candidates_of, choose, stress_baseline

__all__ = ["MAX_SEEDS", "SelectionRule", "SweepResult", "train_seeds"]

SWEEP_FORMAT = "velogym-train-sweep"
MAX_SEEDS = 64
#: The metrics of a seed's test-seed evaluation in ``summary.json`` (key in ``results.json``).
TEST_METRICS = ("mean_abs_cadence_error_rpm", "shifts_per_min", "stalled", "return",
                "shifts_per_km", "reversals", "chatter_per_hour", "force_variation_per_s")  # fmt: skip
#: Baselines evaluated beside the task's fuzzy one on the test seeds (the strongest
#: classical controllers of each task besides the thesis's; on Ride the PID tuned on
#: Ride-v2 and the one tuned on Ride-v3).
COMPARED = {
    "cadence": ("pid",),
    "shift": ("threshold-shift",),
    "ride": ("pid-both", "pid-both-v3"),
}


@dataclass(frozen=True)
class SelectionRule:
    """How a seed's checkpoint is chosen from its validation log, fixed before
    training: the lowest validation cadence error among the checkpoints that
    shift at most ``max_shift_ratio`` times as often as the task's reference
    baseline (:func:`~velogym.policies.loading.reference`: the fuzzy one but on
    Shift-v2 and later) on the same validation episodes (on a task that shifts) and
    stall in at most ``max_stall_rate`` of them. When no checkpoint qualifies,
    the one with the highest validation score is taken and reported as such.
    The untrained policy (step 0) is never chosen when a trained checkpoint exists."""

    max_shift_ratio: float = 1.0
    max_stall_rate: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_shift_ratio) and 0 < self.max_shift_ratio <= 100):
            raise TrainingError(f"--select-shift-ratio {self.max_shift_ratio}: expected a number "
                                "in (0, 100]")  # fmt: skip
        if not (math.isfinite(self.max_stall_rate) and 0 <= self.max_stall_rate <= 1):
            raise TrainingError(f"--select-stall-rate {self.max_stall_rate}: expected a number "
                                "in [0, 1]")  # fmt: skip

    def describe(self) -> str:
        return (f"lowest validation cadence error among trained checkpoints shifting at most "
                f"{self.max_shift_ratio:g} x the reference baseline's validation shifts/min and "
                f"stalling in at most {100 * self.max_stall_rate:g} % of validation episodes; "
                "else the highest validation score")  # fmt: skip

    def to_json(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "text": self.describe()}

    def select(self, rows: Sequence[Mapping[str, float]],
               reference_shifts_per_min: float) -> tuple[Mapping[str, float], bool]:  # fmt: skip
        """The chosen row and whether it met the rule (rather than the fallback)."""
        if not rows:
            raise TrainingError("no validation row to select a checkpoint from")
        limit = self.max_shift_ratio * reference_shifts_per_min
        shifts_apply = math.isfinite(limit) and reference_shifts_per_min > 0

        def qualifies(row: Mapping[str, float]) -> bool:
            err = row["val_mean_abs_cadence_error_rpm"]
            ok = math.isfinite(err) and row["val_stall_rate"] <= self.max_stall_rate
            return ok and (not shifts_apply or row["val_shifts_per_min"] <= limit)

        trained = [r for r in rows if r["steps"] > 0] or list(rows)  # not the untrained policy
        good = [r for r in trained if qualifies(r)]
        if good:
            return min(good, key=lambda r: (r["val_mean_abs_cadence_error_rpm"], r["steps"])), True
        scored = [r for r in trained if math.isfinite(r["val_score"])] or trained
        return max(scored, key=lambda r: (r["val_score"], -r["steps"])), False


@dataclass
class SweepResult:
    out: Path
    seeds: list[int]
    summary: dict[str, Any] = field(default_factory=dict)
    table: str = ""
    stopped_by: int | None = None
    stopped_seed: int | None = None


def seed_folder(out: Path, seed: int) -> Path:
    return out / f"seed-{seed}"


def sweep_document(cfg: TrainConfig, seeds: Sequence[int], rule: SelectionRule,
                   ray: bool, stress: StressRule | None = None) -> dict[str, Any]:  # fmt: skip
    """``sweep.json``; the stress rule and the warm start only when there is one, so that
    the sweeps written before they were recorded resume."""
    extra: dict[str, Any] = {} if stress is None else {"stress_selection": stress.to_json()}
    if cfg.warm_start is not None:
        extra["warm_start"] = {"teacher": cfg.warm_start, "steps": cfg.warm_start_steps}
    return {**extra, "format": SWEEP_FORMAT, "version": 1, "task": cfg.task,
            "task_version": cfg.task_version, "algorithm": cfg.algo.upper(),
            "backend": cfg.backend, "seeds": list(seeds), "steps": cfg.steps,
            "envs": cfg.envs, "eval_every": cfg.eval_every, "overrides": cfg.overrides or {},
            "env_kwargs": cfg.env_kwargs, "reward": cfg.reward,
            "reward_until": cfg.reward_until, "profile": cfg.profile,
            **({"profile_from": [list(st) for st in cfg.profile_from]} if cfg.profile_from else {}),
            "selection": rule.to_json(), "ray": ray}  # fmt: skip


def _check_sweep_dir(cfg: TrainConfig, doc: Mapping[str, Any]) -> None:
    """``--out`` of a new sweep must be empty or absent; on ``--resume`` its
    ``sweep.json`` must be the same sweep (nothing is written here)."""
    out = cfg.out
    if out.exists() and not out.is_dir():
        raise TrainingError(f"--out {out} exists and is not a folder")
    if not cfg.resume:
        if out.is_dir() and any(out.iterdir()):
            raise TrainingError(f"--out {out} already holds files: pass --resume to continue the "
                                "sweep in it, or give another --out")  # fmt: skip
        return
    path = out / "sweep.json"
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TrainingError(f"--resume: {path} does not exist; {out} is not a sweep folder "
                            "(run without --seeds to resume one training)") from None  # fmt: skip
    except (OSError, ValueError) as err:
        raise TrainingError(f"--resume: {path} is not valid JSON ({err})") from None

    mine = _without_rule_text({k: v for k, v in doc.items() if k != "ray"})
    theirs = (_without_rule_text({k: v for k, v in old.items() if k != "ray"})
              if isinstance(old, dict) else {})  # fmt: skip
    theirs.setdefault("task_version", DEFAULT_TASK_VERSION)  # a sweep from before task versions
    if "warm_start" not in theirs:  # a sweep from before sweep.json recorded the warm start
        mine.pop("warm_start", None)
    changed = sorted(k for k in mine.keys() | theirs.keys() if mine.get(k) != theirs.get(k))
    if changed:
        shown = "; ".join(f"{k}: {json.dumps(theirs.get(k))} in the folder, "
                          f"{json.dumps(mine.get(k))} now" for k in changed)  # fmt: skip
        raise TrainingError(f"--resume: {out} holds another sweep ({shown}); give the same "
                            "options, or another --out")  # fmt: skip


def _without_rule_text(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` without its selection rule's text, which is written from the rule's
    numbers (and has been reworded since sweeps were first recorded)."""
    rule = doc.get("selection")
    if not isinstance(rule, dict):
        return doc
    return {**doc, "selection": {k: v for k, v in rule.items() if k != "text"}}


def _finished(folder: Path) -> bool:
    return (folder / "velogym.json").is_file() and (folder / "policy.npz").is_file()


def _seed_config(cfg: TrainConfig, out: Path, seed: int) -> TrainConfig:
    folder = seed_folder(out, seed)
    resume = bool(checkpoint_dirs(folder))
    return dataclasses.replace(cfg, out=folder, seed=seed, resume=resume, final_evaluation=False)


def read_log(folder: Path) -> list[dict[str, float]]:
    """The rows of a run's ``log.csv`` as floats."""
    import csv

    with (folder / "log.csv").open(encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        if tuple(header) != LOG_COLUMNS:
            raise TrainingError(f"{folder / 'log.csv'}: unexpected header {header}")
        return [{k: float(v) for k, v in zip(header, row, strict=True)} for row in reader]


def _time_to(rows: Sequence[Mapping[str, float]], key: str, target: float) -> float | None:
    """Wall-clock seconds at the first validation whose ``key`` is at most ``target``."""
    for row in rows:
        if math.isfinite(row[key]) and row[key] <= target:
            return float(row["wall_s"])
    return None


def _interval(block: Mapping[str, Any]) -> dict[str, Any]:
    return {"point": block["point"], "lo": block["lo"], "hi": block["hi"]}


def _evaluate_selected(cfg: TrainConfig, folder: Path, step: int) -> dict[str, Any]:
    """Copy the chosen checkpoint's ``policy.npz`` to ``selected/`` and evaluate
    it there on the suite's test seeds (:func:`test_results`)."""
    source = folder / "checkpoints" / checkpoint_name(step) / "policy.npz"
    if not source.is_file():
        raise TrainingError(f"{source} is missing: the checkpoint chosen by the selection rule "
                            "has no policy (written by a velogym without sweeps?)")  # fmt: skip
    selected = folder / "selected"
    copy_atomic(source, selected / "policy.npz")
    return test_results(cfg.task, cfg.task_version, selected / "policy.npz", selected / "evaluate")


def test_results(task: str, version: int, policy: Path, out: Path | None = None
                 ) -> dict[str, Any]:  # fmt: skip
    """The ``policy.npz`` ``policy`` on the suite's test seeds beside the task's fuzzy
    baseline, the version's reference and the classical ones (:data:`COMPARED`): its
    normalized score and :data:`TEST_METRICS` with their 95 % intervals, and the
    baselines' (a seed's ``test`` in ``summary.json``); ``velogym evaluate``'s outputs
    written into ``out`` if given."""
    from velogym import evaluation
    from velogym.policies.loading import REFERENCES, reference

    # The fuzzy baseline, the version's reference and the classical ones, each once.
    baselines = list(dict.fromkeys([REFERENCES[task], reference(task, version),
                                    *COMPARED[task]]))  # fmt: skip
    ev = evaluation.evaluate(task, [str(policy), *baselines, "constant"], quiet=True,
                             version=version)  # fmt: skip
    if out is not None:
        evaluation.write_outputs(ev, out)
    mine = ev.results["policies"][str(policy)]
    results: dict[str, Any] = {"normalized_score": mine["suite"]["normalized_score"]}
    for name in baselines:
        ref = ev.results["policies"][name]["suite"]
        results[name] = {"normalized_score": ref["normalized_score"],
                         **{k: _interval(ref["metrics"][k]["mean"]) for k in TEST_METRICS}}  # fmt: skip
    for k in TEST_METRICS:
        results[k] = _interval(mine["suite"]["metrics"][k]["mean"])
    return results


def summarize_seed(cfg: TrainConfig, folder: Path, rule: SelectionRule,
                   reference: Mapping[str, float], stress: StressRule | None = None,
                   baseline: StressResult | None = None) -> dict[str, Any]:  # fmt: skip
    """A seed's line of ``summary.json`` (its checkpoint chosen and evaluated); with
    ``stress``, chosen by it against the baseline's stress-validation run ``baseline`` where
    a checkpoint is eligible, the candidates recorded."""
    rows = read_log(folder)
    row, met = rule.select(rows, reference["val_shifts_per_min"])
    meta = json.loads((folder / "velogym.json").read_text(encoding="utf-8"))
    extra: dict[str, Any] = {}
    if stress is not None and baseline is not None:
        candidates = candidates_of(folder, rows, int(meta["steps"]), cfg.task,
                                   int(cfg.task_version or 1), stress, baseline)  # fmt: skip
        chosen = choose(candidates)
        if chosen is not None:
            (row,) = (r for r in rows if int(r["steps"]) == chosen["step"])
        met = chosen is not None
        extra["stress_validation"] = {"candidates": candidates,
                                      "chosen_step": chosen and chosen["step"]}  # fmt: skip
    step = int(row["steps"])
    return {
        "seed": int(meta["seed"]),
        "folder": folder.name,
        "steps_trained": int(meta["steps"]),
        "wall_s": float(meta["wall_s"]),
        "steps_per_s": int(meta["steps"]) / float(meta["wall_s"]) if meta["wall_s"] else None,
        "selected_step": step,
        "selected_met_rule": met,
        "selected_validation": {k: row[k] for k in LOG_COLUMNS if k.startswith("val_")},
        "final_validation": {k: rows[-1][k] for k in LOG_COLUMNS if k.startswith("val_")},
        "wall_s_to_reference_error": _time_to(
            rows, "val_mean_abs_cadence_error_rpm", reference["val_mean_abs_cadence_error_rpm"]
        ),
        "test": _evaluate_selected(cfg, folder, step),
        **extra,
    }


def _spread(values: Sequence[float | None]) -> dict[str, float | None]:
    finite = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    if finite.size == 0:
        return {"median": None, "min": None, "max": None, "n": 0}
    return {"median": float(np.median(finite)), "min": float(finite.min()),
            "max": float(finite.max()), "n": int(finite.size)}  # fmt: skip


def over_seeds(per_seed: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The median, minimum and maximum over seeds of each summarized figure."""
    figures: dict[str, Callable[[Mapping[str, Any]], float | None]] = {
        "steps_per_s": lambda s: s["steps_per_s"],
        "wall_s_to_reference_error": lambda s: s["wall_s_to_reference_error"],
        "selected_val_score": lambda s: s["selected_validation"]["val_score"],
        "final_val_score": lambda s: s["final_validation"]["val_score"],
        "test_normalized_score": lambda s: s["test"]["normalized_score"],
        **{f"test_{k}": (lambda s, k=k: s["test"][k]["point"]) for k in TEST_METRICS},
    }
    return {name: _spread([get(s) for s in per_seed]) for name, get in figures.items()}


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "n/a" if x is None else format(x, spec)


#: The test-seed columns of ``summary.md`` after the cadence error: (title, metric, format).
TABLE_METRICS = (("shifts/min", "shifts_per_min", ".2f"), ("shifts/km", "shifts_per_km", ".2f"),
                 ("reversals", "reversals", ".1f"), ("chatter/h", "chatter_per_hour", ".1f"),
                 ("force var/s", "force_variation_per_s", ".3f"), ("stall", "stalled", ".2f"))  # fmt: skip


def summary_table(summary: Mapping[str, Any]) -> str:
    """``summary.md``: a line per seed, then the median [min, max] over seeds,
    then the baselines on the same test episodes."""
    ref = summary["reference"]
    titles = " | ".join(f"test {t}" for t, _, _ in TABLE_METRICS)
    lines = [f"Sweep of {summary.get('env_id', summary['task'])} {summary['algorithm']} "
             f"({summary['backend']}), "
             f"{len(summary['per_seed'])} seeds; selection: {summary['selection']['text']}.", "",
             f"| seed | env-steps/s | s to {ref['name']}'s val. error | chosen step | met rule | val. "
             f"score | test |error| rpm [95% CI] | {titles} | test score |",
             "| --- " * (8 + len(TABLE_METRICS)) + "|"]  # fmt: skip
    for s in summary["per_seed"]:
        err, t = s["test"]["mean_abs_cadence_error_rpm"], s["test"]
        cells = " | ".join(_fmt(t[k]["point"], f) if k in t else "n/a" for _, k, f in TABLE_METRICS)
        lines.append(f"| {s['seed']} | {_fmt(s['steps_per_s'], ',.0f')} | "
                     f"{_fmt(s['wall_s_to_reference_error'], '.0f')} | {s['selected_step']:,} | "
                     f"{'yes' if s['selected_met_rule'] else 'no'} | "
                     f"{_fmt(s['selected_validation']['val_score'], '.1f')} | "
                     f"{_fmt(err['point'])} [{_fmt(err['lo'])}, {_fmt(err['hi'])}] | "
                     f"{cells} | {_fmt(t['normalized_score'], '.1f')} |")  # fmt: skip
    o = summary["over_seeds"]

    def spread(key: str, spec: str = ".2f") -> str:
        v = o.get(key, {"median": None, "min": None, "max": None})
        return f"{_fmt(v['median'], spec)} [{_fmt(v['min'], spec)}, {_fmt(v['max'], spec)}]"

    cells = " | ".join(spread(f"test_{k}", f) for _, k, f in TABLE_METRICS)
    lines.append(f"| median [min, max] | {spread('steps_per_s', ',.0f')} | "
                 f"{spread('wall_s_to_reference_error', '.0f')} | | | "
                 f"{spread('selected_val_score', '.1f')} | "
                 f"{spread('test_mean_abs_cadence_error_rpm')} | {cells} | "
                 f"{spread('test_normalized_score', '.1f')} |")  # fmt: skip
    first = summary["per_seed"][0]["test"] if summary["per_seed"] else {}
    for name in (n for n, v in first.items() if isinstance(v, Mapping) and "return" in v):
        b = first[name]
        err = b["mean_abs_cadence_error_rpm"]
        cells = " | ".join(_fmt(b[k]["point"], f) if k in b else "n/a" for _, k, f in TABLE_METRICS)
        score = b.get("normalized_score")
        lines.append(f"| {name} (baseline) | | | | | | {_fmt(err['point'])} [{_fmt(err['lo'])}, "
                     f"{_fmt(err['hi'])}] | {cells} | {_fmt(score, '.1f')} |")  # fmt: skip
    lines += ["", f"Reference baseline ({ref['name']}) on the validation split: |error| "
              f"{ref['val_mean_abs_cadence_error_rpm']:.2f} rpm, "
              f"{ref['val_shifts_per_min']:.2f} shifts/min."]  # fmt: skip
    return "\n".join(lines) + "\n"


def sweep_curves(per_seed_rows: Mapping[int, Sequence[Mapping[str, float]]], path: Path, *,
                 title: str, reference: Mapping[str, float]) -> None:  # fmt: skip
    """``learning_curves.png``: every seed's validation score and cadence error
    against env-steps and against wall-clock seconds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for k, (seed, rows) in enumerate(sorted(per_seed_rows.items())):
        steps = np.array([r["steps"] for r in rows])
        wall = np.array([r["wall_s"] for r in rows])
        for col, x in enumerate((steps, wall)):
            axes[0, col].plot(x, [r["val_score"] for r in rows], color=f"C{k}", marker=".",
                              label=f"seed {seed}")  # fmt: skip
            axes[1, col].plot(x, [r["val_mean_abs_cadence_error_rpm"] for r in rows],
                              color=f"C{k}", marker=".")  # fmt: skip
    for col, xlabel in enumerate(("env-steps", "wall-clock s")):
        axes[0, col].axhline(100, linestyle="--", color="k", linewidth=1, label="fuzzy baseline")
        axes[1, col].axhline(reference["val_mean_abs_cadence_error_rpm"], linestyle="--",
                             color="k", linewidth=1)  # fmt: skip
        axes[1, col].set_yscale("symlog", linthresh=1.0)
        axes[1, col].set_xlabel(xlabel)
        axes[0, col].set_ylabel("validation score (100 = fuzzy)")
        axes[1, col].set_ylabel("validation |cadence error| rpm")
        for row in axes[:, col]:
            row.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_file(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def _reference(task: str, version: int) -> dict[str, Any]:
    """The reference baseline's validation metrics (as every seed's log compares with)."""
    from velogym.policies.loading import reference
    from velogym.train.validation import Validation

    validation = Validation.build(task, {}, version)
    validation.run_references()
    name = reference(task, version)
    return {"name": name, **validation.reference[name]}


# ---------------------------------------------------------------------------
# running the seeds


def _pack(folder: Path) -> bytes | None:
    if not folder.is_dir():
        return None
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        tar.add(folder, arcname=".")
    return buf.getvalue()


def _unpack(data: bytes, folder: Path) -> None:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def train_seed_remote(cfg_doc: dict[str, Any], packed: bytes | None) -> tuple[bytes, int | None]:
    """A Ray task: train one seed in a temporary folder of this node (from the
    packed folder on resume) and return the folder packed, and the signal
    that stopped it (None: it finished)."""
    from velogym.train.run import train

    with tempfile.TemporaryDirectory(prefix="velogym-seed-") as tmp:
        folder = Path(tmp) / "run"
        if packed is not None:
            folder.mkdir()
            _unpack(packed, folder)
        cfg = TrainConfig(**{**cfg_doc, "out": folder, "quiet": True})
        result = train(cfg, say=lambda _text: None)
        return _pack(folder) or b"", result.stopped_by


def _run_on_ray(cfgs: Sequence[TrainConfig], ray_address: str | None,
                say: Callable[[str], None]) -> int | None:  # fmt: skip
    """Every seed as one Ray task; their folders unpacked under ``--out`` as
    they finish. Ctrl-C / SIGTERM cancels the seeds still training (their
    folders stay as they were before) and returns the signal; None when all finished."""
    from velogym import cluster
    from velogym.train.trainer import Stop, route_signals

    ray = cluster.connect(ray_address)
    remote = ray.remote(num_cpus=1, max_retries=cluster.MAX_RETRIES)(train_seed_remote)
    pending = {}
    for c in cfgs:
        doc = {f.name: getattr(c, f.name) for f in dataclasses.fields(c) if f.name != "out"}
        pending[remote.remote(doc, _pack(c.out))] = c
    stop = Stop()
    try:
        with route_signals(stop):
            while pending and not stop():
                done, _ = ray.wait(list(pending), num_returns=1, timeout=cluster.POLL_S)
                for ref in done:
                    c = pending.pop(ref)
                    data, _stopped = ray.get(ref)
                    _replace_folder(c.out, data)
                    say(f"seed {c.seed}: trained in {c.out}")
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    return stop.signum


def _replace_folder(folder: Path, data: bytes) -> None:
    """Unpack ``data`` beside ``folder`` and swap it in."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.tmp-"))
    try:
        _unpack(data, tmp)
        if folder.exists():
            old = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.old-"))
            old.rmdir()
            folder.rename(old)
            shutil.rmtree(old, ignore_errors=True)
        tmp.rename(folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def train_seeds(cfg: TrainConfig, seeds: Sequence[int], *,
                rule: SelectionRule | None = None, stress: StressRule | None = None,
                ray: bool = False,
                ray_address: str | None = None,
                say: Callable[[str], None] = print) -> SweepResult:  # fmt: skip
    """Train every seed of ``seeds`` into ``cfg.out / seed-<s>`` (see the
    module docs) and summarize them. Bad input raises :class:`~velogym.train.config.TrainingError`
    before anything is written."""
    from velogym.train.run import train, trainer_class

    rule = rule or SelectionRule()
    seeds = [int(s) for s in seeds]
    if not 1 <= len(seeds) <= MAX_SEEDS or len(set(seeds)) != len(seeds):
        raise TrainingError(f"--seeds {','.join(map(str, seeds)) or '0'}: expected 1 to "
                            f"{MAX_SEEDS} distinct seeds")  # fmt: skip
    if ray and cfg.backend == "rllib":
        raise TrainingError("--seeds with --ray runs each seed as a Ray task with --backend sb3 "
                            "or sbx; "
                            "with --backend rllib, --ray names the cluster of the env runners and "
                            "the seeds train one after another")  # fmt: skip
    trainer_class(
        cfg
    )  # the task, algorithm, backend and extras, checked before anything is written
    version = DEFAULT_TASK_VERSION if cfg.task_version is None else cfg.task_version
    cfg = dataclasses.replace(cfg, task_version=check_task_version(version))
    doc = sweep_document(cfg, seeds, rule, ray, stress)
    _check_sweep_dir(cfg, doc)
    cfg.out.mkdir(parents=True, exist_ok=True)
    if not (cfg.out / "sweep.json").exists():
        write_json(cfg.out / "sweep.json", doc)
    result = SweepResult(cfg.out, seeds)
    todo = [_seed_config(cfg, cfg.out, s) for s in seeds
            if not _finished(seed_folder(cfg.out, s))]  # fmt: skip
    for c in todo:  # every seed's options checked before the first trains
        if c.resume:
            from velogym.train.checkpoints import check_dir

            check_dir(c, trainer_class(c).default_env_kwargs(c))
    start = time.perf_counter()
    if ray:
        signum = _run_on_ray(todo, ray_address, say)
        if signum is not None:
            result.stopped_by = signum
            return result
    else:
        for c in todo:
            say(f"seed {c.seed} ({seeds.index(c.seed) + 1} of {len(seeds)}): {c.out}"
                + (" (resumed)" if c.resume else ""))  # fmt: skip
            run = train(c, say=say)
            if run.stopped_by is not None:
                result.stopped_by, result.stopped_seed = run.stopped_by, c.seed
                return result
    reference = _reference(cfg.task, cfg.task_version)
    baseline, baseline_run = (None, None) if stress is None else stress_baseline(
        cfg.task, cfg.task_version, stress)  # fmt: skip
    per_seed = [summarize_seed(cfg, seed_folder(cfg.out, s), rule, reference, stress, baseline_run)
                for s in seeds]  # fmt: skip
    selection = rule.to_json()
    if stress is not None:  # the stress rule first, the sweep's where no checkpoint is eligible
        selection = {**selection, "stress": stress.to_json(), "stress_baseline": baseline,
                     "text": f"{stress.describe()}; else {selection['text']}"}  # fmt: skip
    summary = {"format": SWEEP_FORMAT, "task": cfg.task, "task_version": cfg.task_version,
               "env_id": env_id(cfg.task, cfg.task_version), "algorithm": cfg.algo.upper(),
               "backend": cfg.backend, "suite": SUITE, "selection": selection,
               "reference": reference, "per_seed": per_seed, "over_seeds": over_seeds(per_seed),
               "sweep_wall_s": time.perf_counter() - start}  # fmt: skip
    write_json(cfg.out / "summary.json", summary)
    result.summary = summary
    result.table = summary_table(summary)
    with atomic_file(cfg.out / "summary.md") as tmp:
        tmp.write_text(result.table, encoding="utf-8")
    sweep_curves({s: read_log(seed_folder(cfg.out, s)) for s in seeds},
                 cfg.out / "learning_curves.png", reference=reference,
                 title=f"{env_id(cfg.task, cfg.task_version)} {cfg.algo.upper()} ({cfg.backend}): validation, "
                       f"{len(seeds)} seeds")  # fmt: skip
    return result
