"""Sphinx extension: the task pages' tables, generated from the core's own
metadata at build time, never typed.

``{velogym-task} ride`` (a MyST directive) writes, for v1 and v2 of the task:

* the observation layout, ``_core.Env.observation_layout()`` (names, units,
  low, high), with the normalization's center and scale;
* the action components of every ``action_mode``, ``_core.Env.action_layout()``;
* the reward's defaults, ``json.loads(env.config_json)["reward"]``, and the
  episode's (``"episode"``);

and ``{velogym-version-history}`` the version history from
``velogym.envs.tasks``' docstring.
"""

from __future__ import annotations

import inspect
import json
import warnings
from typing import Any

import gymnasium as gym
import velogym  # registers the tasks
from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from velogym.envs import tasks

VERSIONS = velogym.TASK_VERSIONS
ACTION_MODES = ("native", "box", "multi_discrete")


def _fmt(x: Any) -> str:
    if x is None:
        return "`null` (the task's own)"
    if isinstance(x, bool):
        return f"`{str(x).lower()}`"
    if isinstance(x, float):
        return f"{x:g}"
    if isinstance(x, str):
        return f"`{x}`" if x else '""'
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in x) + "]" if x else "[]"
    return f"`{json.dumps(x)}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("*", "\\*")


def _table(header: list[str], rows: list[list[str]], title: str) -> list[str]:
    """A Markdown table (the directive's content is parsed by MyST) under ``title``."""
    out = [f"**{title}**", "", "| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(cell or " " for cell in row) + " |" for row in rows]
    return [*out, ""]


def _core(task: str, version: int, **kwargs: Any) -> Any:
    with warnings.catch_warnings():  # Gymnasium's notice that -v1 is out of date
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make(f"velogym/{task.capitalize()}-v{version}", **kwargs)
    return env.unwrapped._core


def observation_rows(task: str, version: int) -> list[list[str]]:
    """One row per entry; center and scale of ``normalize=True`` recovered from
    the core's normalized bounds (``(x - center) / scale`` maps low and high
    onto them)."""
    names, units, low, high = _core(task, version).observation_layout()
    _, _, nlow, nhigh = _core(task, version, normalize=True).observation_layout()
    rows = []
    for i, (name, unit) in enumerate(zip(names, units, strict=True)):
        scale = (float(high[i]) - float(low[i])) / (float(nhigh[i]) - float(nlow[i]))
        center = float(low[i]) - scale * float(nlow[i])
        rows.append([str(i), f"`{name}`", _cell(unit), f"{low[i]:g}", f"{high[i]:g}",
                     f"{center:.4g}", f"{scale:.4g}"])  # fmt: skip
    return rows


def action_rows(task: str, version: int) -> list[list[str]]:
    rows = []
    for mode in ACTION_MODES:
        for kind, name, low, high, n in _core(task, version, action_mode=mode).action_layout():
            bounds = [f"{low:g}", f"{high:g}", "—"] if kind == "continuous" else ["—", "—", str(n)]
            rows.append([f"`{mode}`", kind, f"`{name}`", *bounds])
    return rows


def config_rows(task: str, section: str) -> list[list[str]]:
    configs = {v: json.loads(_core(task, v).config_json).get(section, {}) for v in VERSIONS}
    keys = sorted(set().union(*configs.values()))
    return [[f"`{k}`", *(_fmt(configs[v].get(k, "—")) for v in VERSIONS)] for k in keys]


def task_rst(task: str) -> list[str]:
    label = task.capitalize()
    out: list[str] = []
    for version in VERSIONS:
        rows = observation_rows(task, version)
        header = ["index", "name", "unit", "low", "high", "center", "scale"]
        out += _table(header, rows, f"{label}-v{version}: observation (float32)")
    for version in VERSIONS:
        out += _table(["action_mode", "kind", "component", "low", "high", "n"],
                      action_rows(task, version), f"{label}-v{version}: action components")  # fmt: skip
    for section in ("reward", "episode"):
        rows = config_rows(task, section)
        if rows:
            out += _table(["key", *(f"v{v}" for v in VERSIONS)], rows,
                          f"{label}: {section} defaults (`config_json[{section!r}]`)")  # fmt: skip
    return out


def version_history() -> list[str]:
    doc = inspect.getdoc(tasks.RideEnv) or ""
    for candidate in (tasks.__doc__ or "", doc):
        text = inspect.cleandoc(candidate)
        if "## Version History" in text:
            section = text.split("## Version History", 1)[1]
            return [line for line in section.strip().splitlines() if not line.startswith("## ")]
    raise ValueError("velogym.envs.tasks has no '## Version History' section")


class _Generated(SphinxDirective):
    def lines(self) -> list[str]:
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        container = nodes.container()
        self.state.nested_parse(StringList(self.lines(), "<velogym_tables>"), 0, container)
        return list(container.children)


class TaskTables(_Generated):
    required_arguments = 1

    def lines(self) -> list[str]:
        return task_rst(self.arguments[0])


class VersionHistory(_Generated):
    def lines(self) -> list[str]:
        return version_history()


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("velogym-task", TaskTables)
    app.add_directive("velogym-version-history", VersionHistory)
    return {"parallel_read_safe": True, "version": "1"}
