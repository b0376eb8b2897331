"""Named, versioned benchmark suites: fixed evaluation scenarios for the tasks.

A suite is a folder shipped inside this package (``velogym/suites/<name>/``)
with a ``suite.toml`` (name, version, description, the ordered list of
scenario files) and one readable TOML file per scenario. A scenario is a set
of Gymnasium reset options (course, wind, rider, targets, bike, chainring,
start speed) plus the reset seeds to ride it with, one episode per seed, and
the tasks it is meant for::

    from velogym import suites

    suite = suites.load("standard-v1")
    for scenario in suite.for_task("ride"):
        for seed in scenario.seeds:
            obs, info = env.reset(seed=seed, options=scenario.options)
            ...

Scenario file schema (TOML; JSON with the same keys is read too)::

    name = "rolling-hills"
    description = "..."
    tasks = ["cadence", "shift", "ride"]    # optional, default all three
    seeds = [9223372036854775808, ...]       # reset seeds, one episode each
    source = "..."                           # optional: where the data came from
    licence = "..."                          # optional: the data's licence
    [options]                                # Gymnasium reset options (README)
    ...
    [expected]                               # optional: stats of a recorded episode

The options themselves are checked by the Rust core at reset, with typed
errors (``velogym.EnvError``); this module only checks the file's structure.
A relative GPX path in ``options.course`` is resolved against the scenario
file's folder and made absolute.

The suite ``standard-v1``
-------------------------
Nine scenarios, four seeds each; every course is at most 8 km so that a
600 s episode (6000 control steps, the tasks' limit) covers most of it.

======================= ==================================================== ===================
scenario                what it tests                                        tasks
======================= ==================================================== ===================
flat                    5 km flat, calm: holding the target cadence          cadence, shift, ride
rolling-hills           5 km of rollers at 2-5 %: frequent grade changes     cadence, shift, ride
long-climb              8 km at 6-8 % in pieces, 22-tooth ring: climbing     cadence, shift, ride
fast-descent            3.5 km at -5 to -8 %: shifting up, spinning out      shift, ride
headwind                4 km flat into a steady 6 m/s headwind               cadence, shift, ride
gusty-cross-country     6 km of hills, gusts sigma 2.5 m/s, drifting mean    cadence, shift, ride
heavy-rider             110 kg rider, roadster, 5 km of hills to 7 %         cadence, shift, ride
light-rider             52 kg rider, racing bike, the same hills             cadence, shift, ride
hohenzollern            real GPS track, 3.6 km climb to 18 % (SOURCES.md)    cadence, shift, ride
======================= ==================================================== ===================

Keeping training apart from the suite
-------------------------------------
* Every part of a suite episode is fixed by its reset options (course, wind
  parameters, rider mass, targets, preset, chainring, start speed), so no
  draw of the training randomization enters it; the reset seed only seeds
  the wind's gusts and drift (and the start gear rule is deterministic).
* The courses are hand-drawn elevation profiles and a real GPS track, not
  draws of the training course generator (``env-core/src/env/randomize.rs``).
* The reset seeds are in the evaluation range [2**63, 2**64). An env reset
  without a seed draws its seed from [0, 2**63), and training code seeds
  from small integers (sub-env i of a vector env gets seed + i): do not
  train with seeds of 2**63 or more. (Integers above 2**63 - 1 are outside
  the TOML specification's 64-bit range; Python's ``tomllib`` reads them
  exactly, and JSON has no such limit.)

A suite's name carries its version: a change to any scenario makes a new
suite (``standard-v2``); published results always name the suite.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the tomli backport (a dependency there)
    import tomli as tomllib

__all__ = [
    "SCENARIO_KEYS",
    "SEED_RANGE",
    "TASKS",
    "Scenario",
    "Suite",
    "SuiteError",
    "load",
    "load_scenario",
    "load_suite_file",
    "names",
    "parse_scenario",
    "write_scenario",
]

#: Task names, in the order of the Gymnasium ids (Cadence, Shift, Ride).
TASKS: tuple[str, ...] = ("cadence", "shift", "ride")
#: Keys allowed at the top level of a scenario file.
SCENARIO_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "tasks",
    "seeds",
    "options",
    "expected",
    "source",
    "licence",
)
#: Keys of a suite's ``suite.toml``.
SUITE_KEYS: tuple[str, ...] = ("name", "version", "description", "scenarios")
#: Allowed reset seeds: [0, 2**64).
SEED_RANGE: tuple[int, int] = (0, 2**64)
#: Seeds at or above this are reserved for evaluation (training never uses them).
EVALUATION_SEED_START: int = 2**63

_SUITES_DIR = Path(__file__).resolve().parent


class SuiteError(ValueError):
    """A suite or scenario file that cannot be used; the message names the
    file, the field, the value and what is allowed."""


@dataclass(frozen=True)
class Scenario:
    """One evaluation scenario: reset options and the seeds to ride them with.

    ``options`` is a dict of Gymnasium reset options (GPX paths absolute);
    ``seeds`` one reset seed per episode; ``expected`` the recorded stats of
    an episode (for replay checks) or None; ``source`` the file the scenario
    was read from, or None. ``data_source`` and ``licence`` say where the
    scenario's data (a GPS track) came from, when it did not come from here.
    """

    name: str
    description: str
    tasks: tuple[str, ...]
    options: dict[str, Any]
    seeds: tuple[int, ...]
    expected: dict[str, Any] | None = None
    source: str | None = None
    data_source: str | None = None
    licence: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The scenario in the file schema (without ``source``, the file's own path)."""
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "tasks": list(self.tasks),
            "seeds": list(self.seeds),
            "options": _copy(self.options),
        }
        if self.expected is not None:
            out["expected"] = _copy(self.expected)
        if self.data_source is not None:
            out["source"] = self.data_source
        if self.licence is not None:
            out["licence"] = self.licence
        return out


@dataclass(frozen=True)
class Suite:
    """A named, versioned list of scenarios."""

    name: str
    version: int
    description: str
    scenarios: list[Scenario]
    source: str | None = None

    def for_task(self, task: str) -> list[Scenario]:
        """The scenarios that list ``task`` (one of :data:`TASKS`), in suite order."""
        if task not in TASKS:
            raise SuiteError(f"task = {task!r} is not one of {list(TASKS)}")
        return [s for s in self.scenarios if task in s.tasks]

    def scenario(self, name: str) -> Scenario:
        """The scenario called ``name``."""
        for s in self.scenarios:
            if s.name == name:
                return s
        raise SuiteError(
            f"suite {self.name!r} has no scenario {name!r}; it has "
            f"{[s.name for s in self.scenarios]}"
        )


def names() -> list[str]:
    """The suites shipped with the package (folders with a ``suite.toml``), sorted."""
    return sorted(p.parent.name for p in _SUITES_DIR.glob("*/suite.toml"))


def load(name: str) -> Suite:
    """The shipped suite ``name`` (see :func:`names`)."""
    known = names()
    if not isinstance(name, str) or name not in known:
        raise SuiteError(f"suite name = {name!r} is unknown; the known suites are {known}")
    return load_suite_file(_SUITES_DIR / name / "suite.toml")


def load_suite_file(path: str | os.PathLike[str]) -> Suite:
    """A suite from its ``suite.toml``; scenario files are relative to its folder."""
    path = Path(path)
    where = str(path)
    data = _read_table(path)
    _check_keys(data, SUITE_KEYS, where, required=SUITE_KEYS)
    name = _check_str(data["name"], where, "name", nonempty=True)
    version = data["version"]
    if type(version) is not int or version < 1:
        raise SuiteError(f"{where}: version = {version!r} must be an integer >= 1")
    description = _check_str(data["description"], where, "description")
    files = data["scenarios"]
    if not isinstance(files, list) or not files:
        raise SuiteError(f"{where}: scenarios = {files!r} must be a non-empty list of file names")
    scenarios: list[Scenario] = []
    seen: dict[str, int] = {}
    for i, f in enumerate(files):
        _check_str(f, where, f"scenarios[{i}]", nonempty=True)
        s = load_scenario(path.parent / f)
        if s.name in seen:
            raise SuiteError(
                f"{where}: scenarios[{i}] = {f!r}: scenario name {s.name!r} is already used "
                f"by scenarios[{seen[s.name]}]; scenario names must be unique"
            )
        seen[s.name] = i
        scenarios.append(s)
    return Suite(name, version, description, scenarios, str(path.resolve()))


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """A scenario from a ``.toml`` or ``.json`` file (same schema)."""
    path = Path(path)
    data = _read_table(path)
    return parse_scenario(data, where=str(path), base_dir=path.resolve().parent, source=path)


def parse_scenario(
    data: Any,
    *,
    where: str = "<scenario>",
    base_dir: str | os.PathLike[str] | None = None,
    source: str | os.PathLike[str] | None = None,
) -> Scenario:
    """A scenario from an already parsed table (a dict in the file schema).

    ``where`` names the data in error messages; a relative GPX path is
    resolved against ``base_dir`` (default: the current directory).
    """
    if not isinstance(data, Mapping):
        raise SuiteError(f"{where}: the scenario must be a table, not {type(data).__name__}")
    _check_keys(data, SCENARIO_KEYS, where, required=("name", "seeds", "options"))
    name = _check_str(data["name"], where, "name", nonempty=True)
    description = _check_str(data.get("description", ""), where, "description")
    tasks = _check_tasks(data.get("tasks", list(TASKS)), where)
    seeds = _check_seeds(data["seeds"], where)
    options = _check_table(data["options"], where, "options")
    options = _resolve_gpx(options, Path(base_dir) if base_dir is not None else Path.cwd())
    # A key that is present must have its type (JSON null is not "absent").
    expected = _check_expected(data["expected"], where) if "expected" in data else None
    data_source = _check_str(data["source"], where, "source") if "source" in data else None
    licence = _check_str(data["licence"], where, "licence") if "licence" in data else None
    return Scenario(
        name=name,
        description=description,
        tasks=tasks,
        options=options,
        seeds=seeds,
        expected=expected,
        source=None if source is None else str(Path(source).resolve()),
        data_source=data_source,
        licence=licence,
    )


def write_scenario(path: str | os.PathLike[str], scenario: Scenario) -> None:
    """Writes ``scenario`` as JSON (the file schema), atomically.

    Floats are written with ``repr`` (shortest exact form), so
    :func:`load_scenario` gives back equal values; non-finite floats (NaN
    in recorded stats) are written as JSON's ``NaN``/``Infinity`` extension.
    The file is written to a temporary file in the same folder and renamed
    over ``path``.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, not {type(scenario).__name__}")
    path = Path(path)
    text = json.dumps(scenario.to_dict(), indent=2, allow_nan=True) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


# --- internals -------------------------------------------------------------


def _read_table(path: Path) -> dict[str, Any]:
    where = str(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise SuiteError(f"{where}: the file name must end in .toml or .json")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SuiteError(f"{where}: no such file") from None
    except OSError as e:
        raise SuiteError(f"{where}: cannot be read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SuiteError(f"{where}: is not UTF-8 text ({e})") from None
    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SuiteError(f"{where}: invalid TOML: {e}") from None
    except json.JSONDecodeError as e:
        raise SuiteError(f"{where}: invalid JSON: {e}") from None
    except RecursionError:
        raise SuiteError(f"{where}: nested too deeply") from None
    if not isinstance(data, dict):
        raise SuiteError(f"{where}: the top level must be a table, not {type(data).__name__}")
    return data


def _check_keys(
    data: Mapping[Any, Any], allowed: tuple[str, ...], where: str, required: tuple[str, ...]
) -> None:
    for key in data:
        if key not in allowed:
            raise SuiteError(f"{where}: unknown key {key!r}; the allowed keys are {list(allowed)}")
    for key in required:
        if key not in data:
            raise SuiteError(f"{where}: missing key {key!r} (required: {list(required)})")


def _check_str(value: Any, where: str, field: str, *, nonempty: bool = False) -> str:
    if not isinstance(value, str):
        raise SuiteError(f"{where}: {field} = {value!r} must be a string")
    if nonempty and not value.strip():
        raise SuiteError(f"{where}: {field} = {value!r} must not be empty")
    return value


def _check_tasks(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise SuiteError(f"{where}: tasks = {value!r} must be a non-empty list of {list(TASKS)}")
    for i, t in enumerate(value):
        if not isinstance(t, str) or t not in TASKS:
            raise SuiteError(f"{where}: tasks[{i}] = {t!r} is not one of {list(TASKS)}")
    if len(set(value)) != len(value):
        raise SuiteError(f"{where}: tasks = {value!r} has duplicates")
    return tuple(value)


def _check_seeds(value: Any, where: str) -> tuple[int, ...]:
    lo, hi = SEED_RANGE
    if not isinstance(value, list):
        raise SuiteError(f"{where}: seeds = {value!r} must be a list of integers in [0, 2**64)")
    if not value:
        raise SuiteError(f"{where}: seeds = [] is empty; give at least one reset seed")
    for i, s in enumerate(value):
        if type(s) is not int or not lo <= s < hi:
            raise SuiteError(f"{where}: seeds[{i}] = {s!r} must be an integer in [0, 2**64)")
    if len(set(value)) != len(value):
        raise SuiteError(f"{where}: seeds = {value!r} has duplicates; each seed is one episode")
    return tuple(value)


def _check_table(value: Any, where: str, field: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise SuiteError(f"{where}: {field} = {value!r} must be a table")
    for key in value:
        if not isinstance(key, str):
            raise SuiteError(f"{where}: {field} has a key {key!r} that is not a string")
    return _copy(dict(value))


def _check_expected(value: Any, where: str) -> dict[str, Any]:
    """``expected``: episode stats (``velogym.EPISODE_STAT_KEYS``: a number,
    NaN and infinities included, or null) and ``end_reason`` (a string)."""
    from velogym import EPISODE_STAT_KEYS

    table = _check_table(value, where, "expected")
    for key, v in table.items():
        if key == "end_reason":
            if not isinstance(v, str):
                raise SuiteError(f"{where}: expected.end_reason = {v!r} must be a string")
        elif key not in EPISODE_STAT_KEYS:
            raise SuiteError(f"{where}: expected.{key} is not an episode stat (expected one of "
                             f"{', '.join(EPISODE_STAT_KEYS)} or end_reason)")  # fmt: skip
        elif v is not None and not _is_float(v):
            raise SuiteError(f"{where}: expected.{key} = {str(v)[:40]} must be a number (a "
                             "float; NaN and infinities allowed) or null")  # fmt: skip
    return table


def _is_float(value: Any) -> bool:
    """A float, or an int a float can hold (not a bool)."""
    if isinstance(value, float):
        return True
    return type(value) is int and abs(value) <= sys.float_info.max


def _copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_copy(v) for v in value]
    return value


def _resolve_gpx(options: dict[str, Any], base_dir: Path) -> dict[str, Any]:
    course = options.get("course")
    if isinstance(course, dict) and course.get("kind") == "gpx":
        path = course.get("path")
        if isinstance(path, str) and path and not os.path.isabs(path):
            course["path"] = str((base_dir / path).resolve())
    return options
