"""``velogym train --profile-from STEP=PROFILE``: a curriculum of randomization
profiles. The switch is noted once, at the first rollout from STEP on, the
training envs then draw from the new profile (the episodes going on ride on:
the core's ``tests/set_randomization.rs``), it is recorded, a resume past it
switches at once, and bad stages, a resume with other stages and the RLlib
backend are refused, writing nothing."""

import json

import pytest
from test_train import FAST, snapshot
from velogym import EnvError
from velogym.cli import main
from velogym.train.config import randomization
from velogym.train.sb3 import make_sb3_vec_env

LOUD = [a for a in FAST if a != "--quiet"]


def ride(out, steps, *extra):
    return main(["train", "--task", "ride", "--task-version", "3", "--algo", "ppo", "--steps",
                 str(steps), "--eval-every", "512", "--out", str(out), *extra, *LOUD])  # fmt: skip


def notes(capsys):
    captured = capsys.readouterr()
    return [line for line in (captured.out + captured.err).splitlines() if "--profile-from" in line]


@pytest.fixture
def switches(monkeypatch):
    """Each switch of a training run: its profile and the training envs' randomization
    right after it."""
    pytest.importorskip("stable_baselines3")
    from velogym.train.sb3_backend import SB3Trainer

    seen = []
    original = SB3Trainer.switch_profile

    def recording(self, profile):
        original(self, profile)
        seen.append((profile, json.loads(self.base.config_json)["randomization"]))

    monkeypatch.setattr(SB3Trainer, "switch_profile", recording)
    return seen


def test_profile_from_switches_the_training_envs_and_is_recorded(tmp_path, capsys, switches):
    out = tmp_path / "run"
    assert ride(out, 1024, "--profile", "wide_cadence", "--profile-from", "512=harsh") == 0
    assert notes(capsys) == ["step 512: episodes drawn from the harsh profile from here on "
                             "(--profile-from)"]  # fmt: skip
    ((profile, drawn),) = switches
    assert profile == "harsh" and drawn == randomization("harsh")
    meta = json.loads((out / "velogym.json").read_text())
    assert (meta["train_profile"], meta["train_profile_from"]) == ("wide_cadence", [[512, "harsh"]])
    ckpt = json.loads((out / "checkpoints" / "step-000000001024" / "checkpoint.json").read_text())
    assert ckpt["train_profile_from"] == [[512, "harsh"]]
    before = snapshot(out)
    assert ride(out, 2048, "--resume", "--profile-from", "768=harsh") == 2
    assert "--profile-from 768=harsh (the checkpoint: 512=harsh)" in capsys.readouterr().err
    assert snapshot(out) == before
    # a resume past the switch draws from the stage's profile from its first rollout
    assert ride(out, 1536, "--resume") == 0
    assert notes(capsys) == ["step 1,024: episodes drawn from the harsh profile from here on "
                             "(--profile-from)"]  # fmt: skip
    assert [p for p, _ in switches] == ["harsh", "harsh"]


def test_the_default_profile_goes_back_to_the_tasks_own_randomization(tmp_path, switches):
    out = tmp_path / "run"
    assert ride(out, 1024, "--profile", "harsh", "--profile-from", "512=default") == 0
    ((profile, drawn),) = switches
    from velogym import _core

    assert profile == "default" and drawn == json.loads(_core.randomization_profile("default"))


@pytest.mark.parametrize(("stages", "says"), [
    (["abc"], "--profile-from 'abc': expected STEP=PROFILE, e.g. 8000000=harsh"),
    (["512"], "--profile-from '512': expected STEP=PROFILE"),
    (["512=nope"], "--profile-from 512=nope: unknown profile 'nope'; expected one of default, "),
    (["0=harsh"], "--profile-from 0=harsh: the step must be an env-step in [1, --steps = 1024]"),
    (["2048=harsh"], "[1, --steps = 1024]"),
    (["768=harsh", "512=harsh_riders"], "--profile-from at env-steps [768, 512]: expected "
                                        "increasing steps, each once"),
])  # fmt: skip
def test_bad_stages_are_refused_naming_them(tmp_path, capsys, stages, says):
    out = tmp_path / "run"
    assert ride(out, 1024, *[a for s in stages for a in ("--profile-from", s)]) == 2
    assert says in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_the_rllib_backend_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--task", "ride", "--algo", "ppo", "--backend", "rllib", "--quiet",
                 "--out", str(out), "--profile-from", "512=harsh"]) == 2  # fmt: skip
    assert "only the sb3 and sbx backends switch the training profile" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_the_vector_env_refuses_a_bad_randomization_and_keeps_its_own():
    env = make_sb3_vec_env("velogym/Ride-v3", 2, action_mode="box")
    own = json.loads(env.config_json)
    with pytest.raises(EnvError, match=r"randomization\.rider_mass_kg"):
        env.set_randomization({**randomization("harsh"), "rider_mass_kg": [90.0, 60.0]})
    assert json.loads(env.config_json) == own
    env.set_randomization(randomization("harsh"))
    assert json.loads(env.config_json) == {**own, "randomization": randomization("harsh")}
    env.close()
