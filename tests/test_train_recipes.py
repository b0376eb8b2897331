"""``velogym train --recipe``: the shipped agents' training commands by name."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from velogym.cli import main
from velogym.cli.commands import train_config
from velogym.cli.parser import build_parser
from velogym.train.recipes import RECIPES

AGENTS_MD = Path(__file__).resolve().parents[1] / "python" / "velogym" / "agents" / "AGENTS.md"


def config_of(command: str, out: Path):
    """The run a ``velogym train ...`` command line asks for, with ``--out out``."""
    args = build_parser().parse_args([*shlex.split(command)[1:], "--out", str(out)])
    return train_config(args)


def selection_of(command: str, out: Path) -> tuple:
    """How the sweep a command line asks for chooses each seed's checkpoint."""
    args = build_parser().parse_args([*shlex.split(command)[1:], "--out", str(out)])
    train_config(args)
    return args.select_shift_ratio, args.select_stall_rate, args.select_stress


def trained_with(agent: str) -> tuple[str, str]:
    """The recipe's command and the command written out, from the agent's "Trained with"
    line of AGENTS.md."""
    text = AGENTS_MD.read_text(encoding="utf-8")
    section = text[text.index(f"## `{agent}`") :]
    item = section[section.index("- **Trained with**") :]
    item = item[: item.index("\n- **")]
    commands = [" ".join(c.split()) for c in re.findall(r"`(velogym train [^`]+)`", item)]
    assert len(commands) == 2, item
    return commands[0], commands[1]


@pytest.mark.parametrize("agent", sorted(RECIPES))
def test_each_recipe_is_the_command_its_agent_says_it_was_trained_with(agent, tmp_path):
    short, written = trained_with(agent)
    assert short == f"velogym train --recipe {agent} --seeds 3"
    assert config_of(short, tmp_path / "run") == config_of(written, tmp_path / "run")
    assert selection_of(short, tmp_path / "run") == selection_of(written, tmp_path / "run")


def test_a_recipes_checkpoint_choice_applies_to_its_sweeps_only(tmp_path):
    sweep = selection_of("velogym train --recipe agent-ride-v3 --seeds 3", tmp_path / "run")
    assert sweep[2] == RECIPES["agent-ride-v3"].select_stress == 2000
    assert selection_of("velogym train --recipe agent-ride-v3", tmp_path / "run")[2] is None
    given = "velogym train --recipe agent-ride-v3 --seeds 3 --select-stress 50"
    assert selection_of(given, tmp_path / "run")[2] == 50
    shift = selection_of("velogym train --recipe agent-shift-v3 --seeds 3", tmp_path / "run")
    assert shift[2] is None


def test_options_given_win_over_the_recipes_key_by_key(tmp_path):
    cfg, seeds, _ = config_of(
        "velogym train --recipe agent-ride-v3 --steps 1000 --set n_epochs=1 "
        "--set learning_rate=3e-4 --env-kwargs '{\"max_episode_steps\": 150}' "
        '--reward \'{"force_ceiling_cost": 0, "shift_cost": 1}\' --warm-start fuzzy-both',
        tmp_path / "run",
    )
    recipe = RECIPES["agent-ride-v3"]
    assert (cfg.task, cfg.task_version, cfg.algo, cfg.steps, seeds) == (
        "ride",
        3,
        "ppo",
        1000,
        None,
    )
    assert cfg.overrides == {**recipe.overrides, "n_epochs": 1, "learning_rate": 3e-4}
    assert cfg.env_kwargs == {**recipe.env_kwargs, "max_episode_steps": 150}
    assert cfg.reward == {"force_ceiling_cost": 0, "shift_cost": 1}
    assert cfg.warm_start == "fuzzy-both"
    assert cfg.profile == recipe.profile == "wide_cadence"
    given, _, _ = config_of(
        "velogym train --recipe agent-ride-v3 --profile harsh", tmp_path / "run"
    )
    assert given.profile == "harsh"
    assert given.profile_from == recipe.profile_from  # the recipe's curriculum, if any
    staged, _, _ = config_of(
        "velogym train --recipe agent-ride-v3 --profile-from 512=harsh", tmp_path / "run"
    )
    assert staged.profile_from == ((512, "harsh"),)
    shift, _, _ = config_of("velogym train --recipe agent-shift-v3", tmp_path / "run")
    assert shift.profile is None
    assert (shift.reward_until, shift.steps) == (8_000_000, 24_000_000)


def test_a_recipes_default_folder_is_named_after_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = build_parser().parse_args(["train", "--recipe", "agent-ride-v3"])
    cfg, _, _ = train_config(args)
    assert cfg.out == Path("out/train/agent-ride-v3")


def test_a_recipe_against_its_task_version_or_algorithm_exits_2_and_writes_nothing(
    tmp_path, capsys
):
    out = tmp_path / "run"
    cases = [
        (["--task", "shift"], "--task shift with --recipe agent-ride-v3, which trains --task ride"),
        (["--task-version", "2"], "--task-version 2 with --recipe agent-ride-v3, which trains "
                                  "--task-version 3"),
        (["--algo", "sac"], "--algo sac with --recipe agent-ride-v3, which trains --algo ppo"),
        (["--env-kwargs", "[1]"], "--env-kwargs '[1]': expected a JSON object"),
    ]  # fmt: skip
    for extra, message in cases:
        assert main(["train", "--recipe", "agent-ride-v3", *extra, "--out", str(out)]) == 2, extra
        assert message in capsys.readouterr().err, extra
        assert not out.exists()
    assert main(["train", "--algo", "ppo", "--out", str(out)]) == 2
    assert "--task is required without --recipe (recipes: agent-ride-v3" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["train", "--recipe", "agent-nobody", "--out", str(out)])
    assert exc.value.code == 2 and not out.exists()


def test_a_recipe_trains_as_a_user_runs_it(tmp_path):
    """``velogym train --recipe agent-ride-v3`` with the task's own episodes and a relative
    ``--out``, shortened in steps only (its curriculum's too): the run records the recipe's
    options, and the warm start from pid-both rides the first validation far above a
    uniform policy."""
    pytest.importorskip("stable_baselines3")
    done = subprocess.run([sys.executable, "-m", "velogym.cli", "train", "--recipe",
                           "agent-ride-v3", "--steps", "300000", "--eval-every", "300000",
                           "--profile-from", "100000=harsh_riders", "--profile-from",
                           "200000=harsh",
                           "--warm-start-steps", "65536", "--out", "run", "--quiet"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)  # fmt: skip
    assert done.returncode == 0, done.stderr
    meta = json.loads((tmp_path / "run" / "velogym.json").read_text(encoding="utf-8"))
    recipe = RECIPES["agent-ride-v3"]
    assert meta["task_version"] == 3 and meta["hyperparameters"]["net_arch"] == [128, 128]
    assert meta["hyperparameters"]["gae_lambda"] == recipe.overrides["gae_lambda"]
    assert {k: meta["env_kwargs"][k] for k in recipe.env_kwargs} == recipe.env_kwargs
    assert (
        meta["train_reward"] == recipe.reward and meta["warm_start"]["teacher"] == recipe.warm_start
    )
    assert meta["train_profile"] == recipe.profile
    assert [name for _, name in meta["train_profile_from"]] == [n for _, n in recipe.profile_from]
    first = (tmp_path / "run" / "log.csv").read_text(encoding="utf-8").splitlines()[1]
    header = (tmp_path / "run" / "log.csv").read_text(encoding="utf-8").splitlines()[0]
    row = dict(zip(header.split(","), map(float, first.split(",")), strict=True))
    assert row["steps"] == 0 and row["val_score"] > 50, row


def test_a_recipes_curriculum_of_profiles_is_given_unless_the_command_line_has_one(
    tmp_path, monkeypatch
):
    import dataclasses

    from velogym.train import recipes

    staged = dataclasses.replace(recipes.RECIPES["agent-ride-v3"],
                                 profile_from=((600, "harsh_riders"), (900, "harsh")))  # fmt: skip
    monkeypatch.setitem(recipes.RECIPES, "agent-ride-v3", staged)
    cfg, _, _ = config_of("velogym train --recipe agent-ride-v3", tmp_path / "run")
    assert cfg.profile_from == ((600, "harsh_riders"), (900, "harsh"))
    cfg, _, _ = config_of(
        "velogym train --recipe agent-ride-v3 --profile-from 700=harsh", tmp_path / "run"
    )
    assert cfg.profile_from == ((700, "harsh"),)
