"""Hostile input, round two (issue 18): evaluation that cannot be cheated,
outputs that never eat a user's files, stops that always stop. Every
example of the issue; the CLI ones through subprocesses, the signals sent
for real."""

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import velogym
from velogym import evaluation, mlp_policy, output, suites
from velogym.mlp_policy import MlpPolicy, MlpPolicyError
from velogym.policies import POLICY_ENV_KWARGS, PolicyLoadError, load_policy

# About 40 s of riding: a few hundred steps an episode.
SCENARIO = """
name = "short"
tasks = ["cadence", "shift", "ride"]
seeds = [11, 12]

[options]
target_cadence_rpm = 90.0
initial_speed_mps = 6.0

[options.course]
kind = "profile"
points = [[0, 0.0], [200, 0.0]]
"""

POLICIES = '''
import os, sys, time
import numpy as np

class Zero:
    """Box(1) zeros for the Cadence task; ``env_kwargs`` set by the tests."""
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 1), np.float32), state

class Exits(Zero):
    def __init__(self):
        self.calls = 0
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls == 3:
            sys.exit(0)
        return super().predict(obs, state, episode_start, deterministic)

class BlocksOnTheSecondBatch(Zero):
    """Rides its first batch, then hangs in predict (a new batch starts
    with every episode_start set)."""
    def __init__(self):
        self.calls = 0
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls > 1 and np.all(episode_start):
            print("blocked", file=sys.stderr, flush=True)
            while True:
                time.sleep(1)
        return super().predict(obs, state, episode_start, deterministic)

blocks = BlocksOnTheSecondBatch()

class Slow(Zero):
    """Never finishes a batch in the tests' time."""
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        time.sleep(0.05)
        return super().predict(obs, state, episode_start, deterministic)

class WritesIntoOut(Zero):
    """Saves a file of the user's into the output folder while it runs."""
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if not os.path.exists(os.environ["NOTES"]):
            with open(os.environ["NOTES"], "w") as f:
                f.write("mine")
        return super().predict(obs, state, episode_start, deterministic)

class Reward(Zero):
    env_kwargs = {"max_force_change": 1.0, "reward": {"w_power": 0.0}}

class OneAtATime:
    """Stateful, one observation at a time: counts its calls per observation."""
    def __init__(self):
        self.seen = []
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if obs.ndim != 1:
            raise ValueError("one observation at a time")
        self.seen.append(obs.tobytes())
        return np.zeros(1, np.float32), state
'''


@pytest.fixture
def files(tmp_path):
    (tmp_path / "short.toml").write_text(SCENARIO)
    (tmp_path / "hostile.py").write_text(textwrap.dedent(POLICIES))
    return tmp_path


def cli(*args, cwd, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "velogym.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})  # fmt: skip


def start(*args, cwd, env=None):
    return subprocess.Popen([sys.executable, "-m", "velogym.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})  # fmt: skip


def stop(proc, signum, timeout=10):
    """Send ``signum``; (seconds until the exit, stdout, stderr)."""
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"still running {timeout} s after {signum!r}: {err}")
    return time.monotonic() - sent, out, err


def refused(result, *needles):
    """Exit 2, a last line ``velogym: error: ...`` holding every needle (after
    ``stress``'s start line), no traceback."""
    assert result.returncode == 2, result.stderr
    last = result.stderr.splitlines()[-1]
    assert last.startswith("velogym: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for needle in needles:
        assert needle in last


# ---------------------------------------------------------------------------
# policy files


def policy_file(path, *, env_kwargs=None, var=None, mean=None, header=None, **arrays):
    """A Cadence-v1 policy (Box(1) actions) of one linear layer, its header
    updated with ``header`` and its arrays with ``arrays``."""
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=1, max_force_change=1.0)
    obs = vec.single_observation_space
    dim = obs.shape[0]
    stats = None
    if var is not None or mean is not None:
        stats = (np.zeros(dim) if mean is None else mean, np.ones(dim) if var is None else var,
                 10.0, 1e-8)  # fmt: skip
    layer = (np.zeros((1, dim), np.float32), np.zeros(1, np.float32))
    head, data = mlp_policy.contents(algorithm="PPO", layers=[layer], activation="tanh",
                                     output="gaussian_mean_clip", observation_space=obs,
                                     action_space=vec.single_action_space, obs_stats=stats,
                                     task="cadence",
                                     env_kwargs={"max_force_change": 1.0, **(env_kwargs or {})})  # fmt: skip
    vec.close()
    head.update(header or {})
    text = json.dumps(head).encode()
    np.savez(path, header=np.frombuffer(text, np.uint8), **{**data, **arrays})
    return path


def test_a_policy_cannot_choose_the_reward_it_is_scored_on(files):
    """Item 1: the same weights with reward: {w_power: 0} in the header
    scored 139.5 instead of 107.6."""
    cheat = policy_file(files / "cheat.npz", env_kwargs={"reward": {"w_power": 0.0},
                                                         "max_episode_steps": 50})  # fmt: skip
    plain = policy_file(files / "plain.npz")
    result = cli("evaluate", "--task", "cadence", "--policy", cheat, "--compare", plain,
                 "--scenario", "short.toml", "--out", "ev", "--reps", "10", "--quiet",
                 cwd=files)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert (f"policy {cheat}: the env kwargs in its header set max_episode_steps, reward, which "
            "the task fixes: set aside") in result.stdout  # fmt: skip
    doc = json.loads((files / "ev" / "results.json").read_text())
    described = {p["name"]: p for p in doc["config"]["policies"]}
    assert described[str(cheat)]["env_kwargs"] == {"max_force_change": 1.0}
    assert described[str(cheat)]["env_kwargs_set_aside"] == {"reward": {"w_power": 0.0},
                                                             "max_episode_steps": 50}  # fmt: skip
    assert "env_kwargs_set_aside" not in described[str(plain)]
    scores = {name: p["suite"]["metrics"]["return"]["mean"]["point"]
              for name, p in doc["policies"].items()}  # fmt: skip
    assert scores[str(cheat)] == scores[str(plain)]
    # A user's env_kwargs and a model's velogym.json: the same contract.
    source = load_policy(f"{files / 'hostile.py'}:Reward", "cadence")
    assert source.env_kwargs == {"max_force_change": 1.0}
    assert source.set_aside == {"reward": {"w_power": 0.0}}
    model = files / "run" / "model.zip"
    model.parent.mkdir()
    model.write_bytes(b"never unpickled")
    (model.parent / "velogym.json").write_text(json.dumps({"env_kwargs": [1]}))
    with pytest.raises(PolicyLoadError, match=r"velogym.json must be a dict, got list"):
        load_policy(str(model), "cadence")


def test_env_kwargs_the_env_refuses_name_the_policy(files):
    npz = policy_file(files / "p.npz", env_kwargs={"force_levels": 10**9})
    for command, extra in (
        ("evaluate", ["--scenario", "short.toml"]),
        ("stress", ["--rides", "1"]),
    ):
        result = cli(command, "--task", "cadence", "--policy", npz, *extra, "--out", "o",
                     cwd=files)  # fmt: skip
        refused(result, f"policy '{npz}'", "force_levels = 1000000000 is outside")


def test_what_each_policy_chose_is_in_the_results(files):
    npz = policy_file(files / "p.npz", env_kwargs={"lookahead_m": [50.0]})
    ev = evaluation.prepare("cadence", [str(npz)], scenario_file=str(files / "short.toml"))[0]
    chosen = {p["name"]: p["env_kwargs"] for p in ev.config["policies"]}
    assert chosen[str(npz)] == {"max_force_change": 1.0, "lookahead_m": [50.0]}
    assert set(chosen[str(npz)]) <= set(POLICY_ENV_KWARGS)


def test_a_dwell_a_policy_chooses_only_takes_shifts_away():
    """``min_shift_interval_s`` is a policy's choice (POLICY_ENV_KWARGS) because
    it gives nothing a policy could not do itself: a ride with the dwell is the
    ride without it whose blocked shifts were holds, step for step and bit for bit
    (blocked shifts cost nothing), and the time since the last shift it reads is
    in the observation."""
    assert "min_shift_interval_s" in POLICY_ENV_KWARGS
    kwargs = {"action_mode": "multi_discrete", "max_episode_steps": 1500}
    dwell = gym.make("velogym/Ride-v3", min_shift_interval_s=1.1, **kwargs)
    free = gym.make("velogym/Ride-v3", **kwargs)
    rng = np.random.default_rng(7)
    (obs_d, _), (obs_f, _) = dwell.reset(seed=3), free.reset(seed=3)
    blocked = shifted = 0
    for _ in range(1500):
        action = np.array([rng.integers(21), rng.choice(5, p=[0.1, 0.1, 0.6, 0.1, 0.1])])
        obs_d, r_d, term_d, trunc_d, info_d = dwell.step(action)
        held = action.copy()
        if info_d["shift_blocked"]:
            held[1] = 2
            blocked += 1
        obs_f, r_f, term_f, trunc_f, info_f = free.step(held)
        shifted += info_f["shifted_gears"] != 0
        assert np.array_equal(obs_d, obs_f) and r_d == r_f
        assert (term_d, trunc_d) == (term_f, trunc_f)
        if term_d or trunc_d:
            break
    assert blocked > 50 and shifted > 50, (blocked, shifted)


def test_the_error_integral_a_policy_chooses_is_what_it_saw():
    """``observe_error_integral`` is a policy's choice too: the last entry is the
    sum of the cadence errors it saw within ±10 rpm times 0.1 s (clipped at ±300
    rpm·s), in the env and the vector env."""
    assert "observe_error_integral" in POLICY_ENV_KWARGS
    env = gym.make("velogym/Ride-v3", observe_error_integral=True, action_mode="multi_discrete")
    vec = gym.make_vec("velogym/Ride-v3", num_envs=2, observe_error_integral=True,
                       action_mode="multi_discrete")  # fmt: skip
    assert env.unwrapped.observation_names[-1] == "cadence_error_integral_rpm_s"
    assert env.observation_space.shape == vec.single_observation_space.shape == (16,)
    (obs, _), (vobs, _) = env.reset(seed=4), vec.reset(seed=[4, 5])
    total = 0.0
    for _ in range(200):
        obs, *_, info = env.step(np.array([15, 2]))
        vobs, *_ = vec.step(np.array([[15, 2], [15, 2]]))
        if abs(info["cadence_error_rpm"]) <= 10.0:  # the band it sums over, then clipped
            total = min(max(total + info["cadence_error_rpm"] * 0.1, -300.0), 300.0)
        assert obs[-1] == pytest.approx(total, rel=1e-5, abs=1e-4)
        assert vobs[0, -1] == obs[-1]


def _ride_v3_with(**options):
    """Ride-v3 with the observation ``options`` (multi_discrete actions), as an env and as a
    vector env of two, reset with seeds 4 and 5; the env's observation names."""
    kwargs = {**options, "action_mode": "multi_discrete"}
    env = gym.make("velogym/Ride-v3", **kwargs)
    vec = gym.make_vec("velogym/Ride-v3", num_envs=2, **kwargs)
    env.reset(seed=4)
    vec.reset(seed=[4, 5])
    return env, vec, env.unwrapped.observation_names


def test_the_fine_error_a_policy_chooses_is_the_error_it_sees():
    """``observe_fine_error`` is a policy's choice: the last entry is
    ``tanh(cadence_error_rpm / 2)``, after the error integral when both are on,
    in the env and the vector env."""
    assert "observe_fine_error" in POLICY_ENV_KWARGS
    env, vec, names = _ride_v3_with(observe_error_integral=True, observe_fine_error=True)
    assert names[-2:] == ["cadence_error_integral_rpm_s", "cadence_error_fine"]
    assert env.observation_space.shape == vec.single_observation_space.shape == (17,)
    for k in range(200):
        obs, *_ = env.step(np.array([15 if k < 50 else 10, 2]))
        vobs, *_ = vec.step(np.array([[15 if k < 50 else 10, 2]] * 2))
        assert obs[-1] == pytest.approx(np.tanh(obs[names.index("cadence_error_rpm")] / 2.0),
                                        rel=1e-6, abs=1e-7)  # fmt: skip
        assert vobs[0, -1] == obs[-1]


def test_the_power_error_a_policy_chooses_is_the_power_meter_it_sees():
    """``observe_power_error`` is a policy's choice: the last entry is the info's
    rider power against the target power entry, clipped into [-1, 3], after the
    fine error when both are on, in the env and the vector env; it reaches both
    bounds when the rider pedals hard and then not at all."""
    assert "observe_power_error" in POLICY_ENV_KWARGS
    env, vec, names = _ride_v3_with(observe_fine_error=True, observe_power_error=True)
    assert names[-2:] == ["cadence_error_fine", "power_error"]
    assert (env.observation_space.low[-1], env.observation_space.high[-1]) == (-1.0, 3.0)
    seen = []
    for k in range(300):
        action = [20 if k < 150 else 0, 2]  # the most force, then none, in the same gear
        obs, *_, info = env.step(np.array(action))
        vobs, *_ = vec.step(np.array([action] * 2))
        target = obs[names.index("target_power_w")]
        expected = np.clip((info["rider_power_w"] - target) / target, -1.0, 3.0)
        assert obs[-1] == pytest.approx(expected, rel=1e-5, abs=1e-6)
        assert vobs[0, -1] == obs[-1]
        seen.append(obs[-1])
    assert max(seen) == 3.0 and min(seen) == -1.0


def huge_member_npz(path, shape):
    """A valid policy plus a member whose .npy header declares ``shape``
    float64 (and holds no data: nothing may read it)."""
    policy_file(path)
    with zipfile.ZipFile(path, "a") as archive, archive.open("unused.npy", "w") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f8", "fortran_order": False, "shape": shape}
        )
    return path


def test_array_sizes_are_checked_before_anything_is_read(tmp_path):
    """Item 2: a 3 GiB array, declared in a few bytes."""
    path = huge_member_npz(tmp_path / "bomb.npz", (3 * 2**27,))
    t0 = time.perf_counter()
    with pytest.raises(MlpPolicyError, match=r"declare 3221\d+ bytes .*unused.*MAX_ARRAY_BYTES"):
        MlpPolicy.load(path)
    assert time.perf_counter() - t0 < 1.0
    small = huge_member_npz(tmp_path / "extra.npz", (4,))  # declared 32 bytes, holds none
    assert MlpPolicy.load(small).obs_dim > 0  # an unknown array is not read
    many = tmp_path / "many.npz"
    np.savez(many, **{f"a{i}": np.zeros(0) for i in range(mlp_policy.MAX_ARRAYS + 1)})
    with pytest.raises(MlpPolicyError, match=r"holds 1025 arrays; a policy file may hold at most"):
        MlpPolicy.load(many)


@pytest.mark.parametrize(
    ("stats", "needle"),
    [
        ({"var": np.full(9, np.nan)}, "array obs_var holds a NaN"),
        ({"var": -np.ones(9)}, "obs_var holds a negative variance"),
        ({"mean": np.full(9, np.inf)}, "array obs_mean holds a NaN or an infinity"),
    ],
)
def test_bad_normalization_statistics_are_refused(files, stats, needle):
    """Item 3: NaN or negative statistics made the network output NaN."""
    dim = gym.make_vec("velogym/Cadence-v1", num_envs=1).single_observation_space.shape[0]
    stats = {k: np.resize(v, dim) for k, v in stats.items()}
    npz = policy_file(files / "p.npz", **stats)
    result = cli("evaluate", "--task", "cadence", "--policy", npz, "--scenario", "short.toml",
                 "--out", "ev", "--quiet", cwd=files)  # fmt: skip
    refused(result, "p.npz", needle)


@pytest.mark.parametrize(
    ("header", "needle"),
    [
        ({"version": "1"}, "version = '1' must be an integer"),
        ({"layers": [["9", 1]]}, "layers[0][0] = '9' must be an integer"),
        ({"layers": [[9, 10**9]]}, "layers[0][1] = 1000000000 must be an integer in [1, 65536]"),
        ({"obs_normalization": {"clip": 0, "epsilon": 1e-8}}, "obs_normalization.clip = 0"),
        (
            {"action_space": {"kind": "box", "shape": [1], "low": [1.0], "high": [-1.0]}},
            "action_space.low is above",
        ),
        ({"env_kwargs": [1]}, "env_kwargs = [1] must be a JSON object"),
        ({"task": 3}, "task = 3 must be one of"),
    ],
)
def test_malformed_headers_are_refused_by_field(tmp_path, header, needle):
    with pytest.raises(MlpPolicyError) as err:
        MlpPolicy.load(policy_file(tmp_path / "p.npz", header=header))
    assert needle in str(err.value) and "p.npz" in str(err.value)


DEEP = '{"format": "velogym-mlp-policy", "x": ' + "[" * 100_000 + "]" * 100_000 + "}"


def test_deeply_nested_json_is_refused_by_file(tmp_path):
    path = tmp_path / "deep.npz"
    np.savez(path, header=np.frombuffer(DEEP.encode(), np.uint8))
    with pytest.raises(MlpPolicyError, match=r"deep\.npz: the header is nested too deeply"):
        MlpPolicy.load(path)
    model = tmp_path / "run" / "model.zip"
    model.parent.mkdir()
    model.write_bytes(b"never read")
    (model.parent / "velogym.json").write_text(DEEP)
    with pytest.raises(PolicyLoadError, match=r"velogym\.json: nested too deeply"):
        load_policy(str(model), "ride")
    (tmp_path / "deep.json").write_text(DEEP)
    result = cli("evaluate", "--task", "ride", "--policy", "pid", "--scenario", "deep.json",
                 "--out", "ev", cwd=tmp_path)  # fmt: skip
    refused(result, "deep.json", "nested too deeply")


# ---------------------------------------------------------------------------
# users' code


def test_sys_exit_in_a_policy_is_its_failure(files):
    """Item 8: evaluate and stress exited 0 with no output."""
    spec = f"{files / 'hostile.py'}:Exits"
    env = {"PYTHONPATH": str(files)}
    result = cli("evaluate", "--task", "cadence", "--policy", spec, "--scenario", "short.toml",
                 "--out", "ev", "--quiet", cwd=files, env=env)  # fmt: skip
    refused(result, "Exits' at step 3", "raised SystemExit")
    result = cli("stress", "--task", "cadence", "--policy", spec, "--rides", "2", "--out", "st",
                 "--quiet", cwd=files)  # fmt: skip
    refused(result, "Exits' at step 3", "raised SystemExit")
    assert not (files / "ev").exists() and not (files / "st").exists()


def test_a_one_at_a_time_policy_sees_each_observation_once(files, monkeypatch):
    """The batch probe called it twice on its first observation."""
    monkeypatch.syspath_prepend(str(files))
    import hostile

    policy = hostile.OneAtATime()
    monkeypatch.setattr(hostile, "one", policy, raising=False)
    ev = evaluation.evaluate("cadence", ["hostile:one"], scenario_file=str(files / "short.toml"),
                             reps=10)  # fmt: skip
    assert len(policy.seen) == 2 * ev.runs[0].steps  # two sub-envs, one call each a step
    assert policy.seen[0] != policy.seen[1]  # sub-env 0, then sub-env 1


# ---------------------------------------------------------------------------
# outputs


def previous_stress(folder):
    result = cli("stress", "--task", "ride", "--policy", "fuzzy-both", "--rides", "2",
                 "--worst", "1", "--out", folder, "--quiet", cwd=folder.parent)  # fmt: skip
    assert result.returncode == 0, result.stderr
    return (folder / "report.json").read_text()


def test_files_inside_an_outputs_subfolder_are_never_deleted(tmp_path):
    """Item 7: the check looked at the top level of --out only."""
    out = tmp_path / "st"
    previous_stress(out)
    mine = out / "worst" / "my-notes.txt"
    mine.write_text("mine")
    result = cli("stress", "--task", "ride", "--policy", "fuzzy-both", "--rides", "2",
                 "--out", out, "--quiet", cwd=tmp_path)  # fmt: skip
    refused(result, "worst/my-notes.txt", "does not write")
    assert mine.read_text() == "mine"


@pytest.mark.parametrize("command", ["evaluate", "stress"])
def test_a_file_saved_into_out_while_the_command_runs_is_kept(files, command):
    """Item 7: the check ran before the run, the swap after it."""
    out = files / "out"
    out.mkdir()
    notes = out / "notes.txt"
    spec = f"{files / 'hostile.py'}:WritesIntoOut"
    args = ["--scenario", "short.toml"] if command == "evaluate" else ["--rides", "2"]
    result = cli(command, "--task", "cadence", "--policy", spec, *args, "--out", out, "--quiet",
                 cwd=files, env={"NOTES": str(notes)})  # fmt: skip
    refused(result, "--out", "notes.txt", "appeared in it")
    assert notes.read_text() == "mine"
    assert sorted(p.name for p in files.iterdir()) == ["hostile.py", "out", "short.toml"]


def test_an_out_that_is_a_link_to_a_folder_is_written_through(tmp_path):
    target = tmp_path / "real"
    before = previous_stress(target)
    link = tmp_path / "link"
    link.symlink_to(target)
    result = cli("stress", "--task", "ride", "--policy", "fuzzy-both", "--rides", "3",
                 "--out", "link", "--quiet", cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert (target / "report.json").read_text() != before
    assert json.loads((target / "report.json").read_text())["rides"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


@pytest.mark.parametrize(
    ("out", "needle"),
    [("a-file/ev", "a-file is a file, not a folder"), ("/proc/velogym-ev", "outside /proc")],
)
def test_out_messages_name_the_option_and_the_path(tmp_path, out, needle):
    (tmp_path / "a-file").write_text("x")
    result = cli("evaluate", "--task", "ride", "--policy", "pid", "--out", out, cwd=tmp_path)
    refused(result, "--out", needle)
    assert ".tmp-" not in result.stderr


def test_scenario_expectations_of_the_wrong_type_are_refused(tmp_path):
    path = tmp_path / "s.toml"
    for bad, needle in [('return = "high"', "expected.return = high must be a number"),
                        ("return = 1e400000", None),  # TOML: inf, allowed
                        ("end_reason = 3", "expected.end_reason = 3 must be a string"),
                        ("speed = 1.0", "expected.speed is not an episode stat")]:  # fmt: skip
        path.write_text(SCENARIO + "\n[expected]\n" + bad + "\n")
        if needle is None:
            suites.load_scenario(path)
            continue
        with pytest.raises(suites.SuiteError) as err:
            suites.load_scenario(path)
        assert needle in str(err.value) and "s.toml" in str(err.value)
    path.write_text(SCENARIO + "\n[expected]\nreturn = [1, 2]\n")
    refused(cli("evaluate", "--task", "ride", "--policy", "pid", "--scenario", path,
                "--out", "ev", cwd=tmp_path), "expected.return")  # fmt: skip


# ---------------------------------------------------------------------------
# stops


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_before_the_first_batch_keeps_the_previous_report(files, signum):
    """Item 4: an empty folder (rides: 0) was swapped in."""
    out = files / "st"
    out.mkdir()
    before = previous_stress(out)
    proc = start("stress", "--task", "cadence", "--policy", f"{files / 'hostile.py'}:Slow",
                 "--rides", "4", "--out", out, "--quiet", cwd=files)  # fmt: skip
    assert "rides of" in proc.stderr.readline()
    time.sleep(0.3)
    elapsed, _, err = stop(proc, signum)
    assert proc.returncode == 128 + signum, err
    assert elapsed < 2.0
    assert (out / "report.json").read_text() == before
    assert sorted(p.name for p in files.iterdir()) == ["hostile.py", "short.toml", "st"]


def test_a_policy_blocked_in_predict_is_stopped_with_a_partial_report(files):
    """Item 5: the flag was only checked between steps."""
    out = files / "st"
    proc = start("stress", "--task", "cadence", "--policy", f"{files / 'hostile.py'}:blocks",
                 "--rides", "6", "--batch", "2", "--out", out, "--quiet", cwd=files)  # fmt: skip
    assert "rides of" in proc.stderr.readline()
    assert proc.stderr.readline() == "blocked\n"
    elapsed, stdout, err = stop(proc, signal.SIGINT)
    assert proc.returncode == 130, err
    assert elapsed < 2.0
    report = json.loads((out / "report.json").read_text())
    assert report["partial"] is True and report["rides"] == 2
    assert report["interrupted_by"] == "SIGINT"
    assert "PARTIAL" in stdout
    assert sorted(p.name for p in files.iterdir()) == ["hostile.py", "short.toml", "st"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_evaluate_with_a_blocked_policy_stops(files, signum):
    proc = start("evaluate", "--task", "cadence", "--policy", f"{files / 'hostile.py'}:blocks",
                 "--scenario", "short.toml", "--batch", "1", "--out", "ev", "--quiet",
                 cwd=files)  # fmt: skip
    assert proc.stderr.readline() == "blocked\n"
    elapsed, _, err = stop(proc, signum)
    assert proc.returncode == 128 + signum, err
    assert elapsed < 2.0
    assert sorted(p.name for p in files.iterdir()) == ["hostile.py", "short.toml"]


@pytest.fixture
def silent_port():
    """A TCP port that accepts connections and never answers."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(64)
    yield server.getsockname()[1]
    server.close()


def test_ray_at_an_address_that_never_answers_stops_on_sigterm(tmp_path, silent_port):
    """Item 6: ray.init retried without end, and SIGTERM did not stop it."""
    proc = start("evaluate", "--task", "ride", "--policy", "pid", "--ray",
                 f"127.0.0.1:{silent_port}", "--out", "ev", cwd=tmp_path)  # fmt: skip
    time.sleep(4.0)  # importing Ray and starting its connection
    assert proc.poll() is None
    elapsed, _, err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 143, err
    assert elapsed < 2.0


def test_ray_at_an_address_that_never_answers_times_out(tmp_path, silent_port):
    script = textwrap.dedent(f"""
        import sys
        from velogym import cluster
        from velogym.cli import main
        cluster.INIT_TIMEOUT_S = 2.0
        sys.exit(main(["evaluate", "--task", "ride", "--policy", "pid", "--ray",
                       "127.0.0.1:{silent_port}", "--out", "ev"]))
    """)
    t0 = time.monotonic()
    result = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                            text=True, timeout=60)  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert f"127.0.0.1:{silent_port} did not answer within 2 s" in result.stderr
    assert time.monotonic() - t0 < 30
    assert list(tmp_path.iterdir()) == []


def test_run_with_timeout_returns_raises_and_gives_up():
    assert output.run_with_timeout(5, lambda x: x + 1, 1) == 2
    with pytest.raises(ZeroDivisionError):
        output.run_with_timeout(5, lambda: 1 / 0)
    t0 = time.monotonic()
    with pytest.raises(TimeoutError):
        output.run_with_timeout(0.2, time.sleep, 5)
    assert time.monotonic() - t0 < 1.0


# ---------------------------------------------------------------------------
# the vector env's evaluation API


def test_the_vector_envs_evaluation_api_refuses_bad_calls():
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=2).unwrapped
    with pytest.raises(gym.error.ResetNeeded, match=r"episode_stats\(\) needs a reset"):
        vec.episode_stats()  # returned zeros
    with pytest.raises(gym.error.ResetNeeded, match=r"replay_options\(0\) needs a reset"):
        vec.replay_options(0)
    with pytest.raises(velogym.EnvError, match=r"seeds\[0\] = None continues .* never reset"):
        vec.reset_each([None, 3], [None, None])  # was taken silently
    for bad in (None, "ab", 7):
        with pytest.raises(velogym.EnvError, match=r"seeds = .* must be a list of 2 entries"):
            vec.reset_each(bad, [None, None])  # TypeError
    with pytest.raises(velogym.EnvError, match=r"options has 1 entries; expected 2"):
        vec.reset_each([1, 2], [None])
    vec.reset_each(np.array([1, 2]), (None, None))
    for bad in (-1, 2, 1.0, "0", True, None):  # -1: OverflowError; 1.0, "0", True were taken
        with pytest.raises(velogym.EnvError, match=r"index = .* must be an integer in \[0, 2\)"):
            vec.replay_options(bad)
    assert vec.replay_options(np.int64(1)) == vec.replay_options(1)
    assert set(vec.episode_stats()) >= {"return", "end_reason"}
    vec.reset_each([None, None], [None, None])  # after a reset, None continues the stream


# ---------------------------------------------------------------------------
# properties of the .npz loader (hypothesis)

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4)
    ),
    max_leaves=12,
)
HEADER_KEYS = ["version", "task", "algorithm", "env_kwargs", "activation", "layers", "output",
               "action_space", "observation_space", "obs_normalization"]  # fmt: skip
DTYPES = st.sampled_from([np.float32, np.float64, np.float16, np.int8, np.uint8, np.bool_,
                          np.complex64, np.str_])  # fmt: skip
ARRAY_NAMES = st.sampled_from(["W0", "b0", "W1", "b1", "obs_mean", "obs_var", "extra"])


def arrays_of(dtype):
    values = st.floats(width=16) if np.dtype(dtype).kind in "fc" else st.integers(0, 1)
    shapes = st.lists(st.integers(0, 12), min_size=0, max_size=3).map(tuple)
    return shapes.flatmap(
        lambda shape: st.lists(
            values, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))
        ).map(lambda v: np.array(v).astype(dtype).reshape(shape))
    )


@pytest.fixture(scope="module")
def valid_npz(tmp_path_factory):
    """The header and arrays of a valid, normalized policy file."""
    path = tmp_path_factory.mktemp("npz") / "p.npz"
    dim = gym.make_vec("velogym/Cadence-v1", num_envs=1).single_observation_space.shape[0]
    policy_file(path, mean=np.zeros(dim), var=np.ones(dim))
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(arrays.pop("header").tobytes()), arrays


@settings(max_examples=200, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])  # fmt: skip
@given(header_changes=st.dictionaries(st.sampled_from(HEADER_KEYS), JSON, max_size=3),
       array_changes=st.dictionaries(ARRAY_NAMES, DTYPES.flatmap(arrays_of), max_size=3),
       dropped=st.lists(ARRAY_NAMES, max_size=2))  # fmt: skip
def test_any_npz_loads_into_a_finite_policy_or_is_refused(
    tmp_path, valid_npz, header_changes, array_changes, dropped
):
    header, arrays = valid_npz
    header = {**header, **header_changes}
    arrays = {k: v for k, v in {**arrays, **array_changes}.items() if k not in dropped}
    path = tmp_path / "p.npz"
    text = json.dumps(header).encode()
    np.savez(path, header=np.frombuffer(text, np.uint8), **arrays)
    try:
        policy = MlpPolicy.load(path)
    except MlpPolicyError as err:
        assert str(err).startswith(str(path)), err
        return
    obs = np.zeros((3, policy.obs_dim), np.float32)
    actions, _ = policy.predict(obs)
    assert np.all(np.isfinite(actions))
    if policy.action_kind == "box":
        assert np.all((actions >= policy.low) & (actions <= policy.high))
