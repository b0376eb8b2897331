"""The documentation is built and tested like code: the site builds with
warnings as errors (every reference, toctree entry and internal link
resolves), the task pages' tables are the core's, the README stays short and
its links resolve, and every code block is run or checked: Python blocks run
under pytest-markdown-docs (``make test-docs``), shell blocks' ``velogym``
commands parse with the CLI's own parser, TOML and JSON blocks parse."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import velogym  # noqa: F401  (registers the tasks)
from velogym.cli.parser import build_parser

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = [README, *sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)]
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```\s*$", re.S | re.M)
#: The languages of the code blocks, and what checks them.
CHECKED = {"python": "run by pytest-markdown-docs", "sh": "velogym commands parsed",
           "toml": "parsed", "json": "parsed"}  # fmt: skip


def blocks(lang: str | None = None) -> list[tuple[str, str, str]]:
    """(page, language, body) of every fenced block (directives excluded)."""
    out = []
    for page in PAGES:
        for info, body in FENCE.findall(page.read_text(encoding="utf-8")):
            language = info.split()[0] if info.split() else ""
            if language.startswith("{"):
                continue  # a MyST directive (toctree, the generated tables)
            if lang is None or language == lang:
                out.append((str(page.relative_to(ROOT)), language, body))
    return out


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs") / "html"
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html",
           str(DOCS), str(out)]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-4000:]
    return out


def test_the_docs_build_with_warnings_as_errors(site):
    for page in ["index", "getting-started", "tasks/ride", "api/envs", "changelog"]:
        assert (site / f"{page}.html").is_file(), page


def test_task_pages_show_the_cores_layouts_and_defaults(site):
    for task in ["cadence", "shift", "ride"]:
        html = (site / "tasks" / f"{task}.html").read_text(encoding="utf-8")
        for version in (1, 2):
            core = gym.make(f"velogym/{task.capitalize()}-v{version}").unwrapped._core
            names = core.observation_layout()[0]
            for name in names:
                assert f'<span class="pre">{name}</span>' in html, (task, version, name)
            for _, name, *_ in core.action_layout():
                assert name in html, (task, version, name)
            for key in json.loads(core.config_json)["reward"]:
                assert key in html, (task, version, key)
        assert "Version history" in html and "v0: initial release" in html


def test_the_api_reference_documents_each_group(site):
    for group, name in [("envs", "RideEnv"), ("policies", "FuzzyBothPolicy"),
                        ("evaluation", "evaluate"), ("sim", "simulate")]:  # fmt: skip
        assert name in (site / "api" / f"{group}.html").read_text(encoding="utf-8"), group


def test_the_readme_is_short():
    assert README.stat().st_size <= 12 * 1024


def test_relative_links_of_the_readme_and_the_pages_resolve(site):
    # after the build (site), which draws the figures in docs/_generated/
    link = re.compile(r"\]\(([^)\s]+)\)")
    for page in PAGES:
        text = FENCE.sub("", page.read_text(encoding="utf-8"))
        for target in link.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            assert path.exists(), (str(page.relative_to(ROOT)), target)


def test_every_code_block_has_a_checked_language():
    found = blocks()
    assert len([b for b in found if b[1] == "python"]) >= 10
    for page, language, body in found:
        assert language in CHECKED, (page, language, body[:80])


def _commands(body: str) -> list[list[str]]:
    text = re.sub(r"\\\n\s*", " ", body)
    out = []
    for line in text.splitlines():
        tokens = shlex.split(line, comments=True)
        if tokens and tokens[0] == "velogym":
            out.append(tokens[1:])
    return out


def test_every_velogym_command_in_the_docs_parses():
    parser = build_parser()
    subcommands = set(parser._subparsers._group_actions[0].choices)
    checked = 0
    for page, _, body in blocks("sh"):
        for args in _commands(body):
            assert args[0] in subcommands, (page, args)
            # a synopsis line ([--option VALUE], {a,b}, a|b) names its subcommand only
            if any(t.startswith(("[", "{")) or "|" in t or t == "..." for t in args):
                continue
            try:
                parser.parse_args(args)
            except SystemExit as exc:  # argparse's error exit
                pytest.fail(f"{page}: velogym {' '.join(args)} does not parse ({exc})")
            checked += 1
    assert checked >= 15


def test_toml_and_json_blocks_parse():
    for _, language, body in blocks():
        if language == "toml":
            tomllib.loads(body)
        elif language == "json":
            json.loads(body)


#: How the README's quickstart commands are shortened to run in the tests:
#: fewer stress rides, a tiny training run (4 envs, 32-step rollouts, one
#: epoch, 150-step episodes) and fewer bootstrap resamples; every other
#: argument is the README's.
SHORTEN = {
    "evaluate": ["--reps", "200"],
    "stress": [],
    "train": ["--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1", "--eval-every", "256",
              "--env-kwargs", '{"max_episode_steps": 150}', "--quiet"],
}  # fmt: skip
SHORT_VALUES = {"--rides": "20", "--steps": "512"}


def test_the_readme_quickstart_commands_run_shortened(tmp_path, monkeypatch, capsys):
    from velogym.cli import main

    text = README.read_text(encoding="utf-8")
    quickstart = text[text.index("## Quickstart") : text.index("## Tasks")]
    sh = [body for info, body in FENCE.findall(quickstart) if info.strip() == "sh"]
    assert len(sh) == 1
    commands = _commands(sh[0])
    assert [c[0] for c in commands] == ["evaluate", "stress", "train", "evaluate"]
    monkeypatch.chdir(tmp_path)  # the README's out/ paths, in a fresh folder
    for args in commands:
        args = [SHORT_VALUES.get(prev, a) for prev, a in zip(["", *args], args, strict=False)]
        assert main([*args, *SHORTEN[args[0]]]) == 0, args
    capsys.readouterr()
    assert (tmp_path / "out" / "train" / "ride-ppo" / "policy.npz").is_file()
    assert (tmp_path / "out" / "stress" / "report.json").is_file()
