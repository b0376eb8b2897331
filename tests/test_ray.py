"""``--ray`` for evaluate and stress, against a real local Ray runtime (the
session fixture ``ray_runtime``: loopback, two CPUs): the reports equal the
local ones bit for bit, a chunk whose worker dies is retried, Ctrl-C cancels
the outstanding tasks and keeps a valid partial report; a head node started
with token authentication refuses a driver with the wrong token and serves
one with the right token the local report."""

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest
from velogym.cli import main


def same_files(a: Path, b: Path, names) -> None:
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def stress_args(out, *extra, policy="fuzzy-both", task="ride", rides=60, batch=16):
    return ["stress", "--task", task, "--policy", policy, "--rides", str(rides), "--batch",
            str(batch), "--out", str(out), "--quiet", *extra]  # fmt: skip


@pytest.mark.parametrize(("task", "policy"), [("ride", "fuzzy-both"), ("shift", "agent-shift")])
def test_stress_on_ray_equals_the_local_run(ray_runtime, tmp_path, capsys, task, policy):
    # fuzzy-both rides in the core's rollout, agent-shift (numpy) steps a vector env.
    local, remote = tmp_path / "local", tmp_path / "ray"
    rides = 60 if policy == "fuzzy-both" else 24
    assert main(stress_args(local, task=task, policy=policy, rides=rides, batch=7)) == 0
    assert main(stress_args(remote, "--ray", task=task, policy=policy, rides=rides)) == 0
    capsys.readouterr()
    same_files(local, remote, ["report.json", "rides.csv"])
    worst = sorted(p.name for p in (local / "worst").iterdir())
    assert worst and worst == sorted(p.name for p in (remote / "worst").iterdir())
    same_files(local / "worst", remote / "worst", worst)
    assert json.loads((remote / "report.json").read_text())["rides"] == rides


SCENARIOS = """
name = "short-hills"
tasks = ["shift"]
seeds = [11, 12, 13, 14, 15]

[options]
rider_mass_kg = 75.0
target_cadence_rpm = 90.0
target_power_w = 150.0
initial_speed_mps = 6.0

[options.course]
kind = "profile"
points = [[0, 10.0], [150, 10.0], [250, 14.0], [400, 14.0]]
"""


def test_evaluate_on_ray_equals_the_local_run(ray_runtime, tmp_path, capsys):
    # Short courses (about a minute of riding), five seeds, batches of two: three Ray tasks
    # per policy, the last one smaller.
    scenario = tmp_path / "short.toml"
    scenario.write_text(SCENARIOS)
    local, remote = tmp_path / "local", tmp_path / "ray"
    args = ["evaluate", "--task", "shift", "--policy", "agent-shift", "--compare", "fuzzy-shift",
            "--scenario", str(scenario), "--reps", "200", "--quiet"]  # fmt: skip
    assert main([*args, "--out", str(local)]) == 0
    assert main([*args, "--out", str(remote), "--ray", "--batch", "2"]) == 0
    capsys.readouterr()
    same_files(local, remote, ["results.json", "episodes.csv", "cadence_error.png",
                               "example_ride.png"])  # fmt: skip


KILLER = """
import os
from pathlib import Path

from velogym import baselines

MARKER = Path({marker!r})
DRIVER = {driver}


def make(vec):
    # The first chunk to load the policy in a Ray worker kills that worker, once.
    if os.getpid() != DRIVER and not MARKER.exists():
        MARKER.write_text(str(os.getpid()))
        os._exit(1)
    return baselines.make_policy("fuzzy_shift", vec)
"""


def test_a_chunk_whose_worker_dies_is_retried(ray_runtime, tmp_path, capsys):
    marker = tmp_path / "killed"
    policy = tmp_path / "killer.py"
    policy.write_text(KILLER.format(marker=str(marker), driver=os.getpid()))
    local, remote = tmp_path / "local", tmp_path / "ray"
    spec = f"{policy}:make"
    assert main(stress_args(local, task="shift", policy=spec, rides=20, batch=5)) == 0
    assert not marker.exists()  # the driver never kills itself
    assert main(stress_args(remote, "--ray", task="shift", policy=spec, rides=20, batch=5)) == 0
    capsys.readouterr()
    assert marker.exists() and int(marker.read_text()) != os.getpid()  # a worker died
    same_files(local, remote, ["report.json", "rides.csv"])


PROGRESS = """
import os
import uuid
from pathlib import Path

from velogym import baselines

FOLDER = Path({folder!r})


def make(vec):
    # One file per call: a chunk calls this twice (a check, then the rides), so a
    # third file from one process means its first chunk has finished.
    (FOLDER / f"{{os.getpid()}}-{{uuid.uuid4().hex}}").touch()
    return baselines.make_policy("fuzzy_shift", vec)
"""


def test_ctrl_c_cancels_the_tasks_and_keeps_a_valid_partial_report(ray_runtime, tmp_path):
    address = ray_runtime.get_runtime_context().gcs_address
    folder = tmp_path / "calls"
    folder.mkdir()
    policy = tmp_path / "progress.py"
    policy.write_text(PROGRESS.format(folder=str(folder)))
    spec = f"{policy}:make"
    out = tmp_path / "ray"
    code = "import sys; from velogym.cli import main; sys.exit(main(sys.argv[1:]))"
    args = stress_args(out, "--ray", address, task="shift", policy=spec, rides=400, batch=8)
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    line = proc.stderr.readline()
    assert "Ctrl-C stops" in line, line

    def workers_past_their_first_chunk() -> int:
        pids = [p.name.split("-")[0] for p in folder.iterdir()]
        return sum(1 for pid in set(pids) if pid != str(proc.pid) and pids.count(pid) >= 3)

    deadline = time.monotonic() + 120
    while workers_past_their_first_chunk() < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    rep = json.loads((out / "report.json").read_text())
    assert rep["partial"] and rep["interrupted_by"] == "SIGINT"
    n = rep["rides"]
    assert 8 <= n < 400 and n % 8 == 0, n  # whole chunks from ride 0, the first two at least
    # The outstanding tasks were cancelled: the cluster's CPUs come free.
    deadline = time.monotonic() + 30
    while ray_runtime.available_resources().get("CPU", 0) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert ray_runtime.available_resources().get("CPU", 0) == 2
    # The partial report's rides are those of a local run of as many rides.
    local = tmp_path / "local"
    assert main(stress_args(local, task="shift", policy=spec, rides=n, batch=8)) == 0
    rows = (out / "rides.csv").read_text().splitlines()
    assert rows == (local / "rides.csv").read_text().splitlines()


def test_ray_missing_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(stress_args(tmp_path / "out", "--ray")) == 2
    assert "pip install 'velogym[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_an_unreachable_cluster_is_reported(tmp_path):
    pytest.importorskip("ray")
    script = textwrap.dedent(f"""
        import sys
        from velogym.cli import main
        sys.exit(main({stress_args(tmp_path / "out", "--ray", "127.0.0.1:9")!r}))
    """)
    env = {**os.environ, "RAY_ADDRESS": ""}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env=env)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "127.0.0.1:9" in proc.stderr and "Traceback" not in proc.stderr


def test_a_refused_connection_says_what_to_check(monkeypatch):
    ray = pytest.importorskip("ray")
    from velogym import cluster

    def refuse(**_kwargs):
        raise ConnectionError("Failed to connect to Ray cluster at 10.9.0.1:6379")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", refuse)
    monkeypatch.setattr(cluster, "_check_reachable", lambda _address: None)
    monkeypatch.delenv("RAY_AUTH_MODE", raising=False)
    with pytest.raises(cluster.ClusterError, match="needs RAY_AUTH_MODE=token here too"):
        cluster.connect("10.9.0.1:6379")
    monkeypatch.setenv("RAY_AUTH_MODE", "token")
    with pytest.raises(
        cluster.ClusterError, match="check that this machine has the cluster's token"
    ):
        cluster.connect("10.9.0.1:6379")


@pytest.fixture
def token_cluster():
    """A head node with token authentication started as README "Many
    machines" starts one (``ray start --head``), on loopback with two CPUs
    and its own temp dir; yields its address, token and temp dir. Stopped at the end by
    signalling its ``--block``ing ``ray start``, which leaves the session's
    runtime alone (``ray stop`` would stop every Ray process)."""
    pytest.importorskip("ray")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    temp_dir = tempfile.mkdtemp(prefix="rt", dir="/tmp")  # Unix socket paths must stay short
    token = secrets.token_hex(32)
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": token,
           "RAY_worker_niceness": "0", "RAY_ADDRESS": ""}  # fmt: skip
    log_path = Path(temp_dir) / "ray-start.log"
    ray_cli = Path(sys.executable).with_name("ray")
    with log_path.open("wb") as log:
        head = subprocess.Popen([str(ray_cli), "start", "--head", "--block", f"--port={port}",
                                 "--node-ip-address=127.0.0.1", "--num-cpus=2",
                                 "--include-dashboard=false", f"--temp-dir={temp_dir}"],
                                env=env, stdout=log, stderr=subprocess.STDOUT)  # fmt: skip
    try:
        for _ in range(1200):  # until `ray start` says that every process is up
            assert head.poll() is None, log_path.read_text()
            if "Ray runtime started" in log_path.read_text():
                break
            time.sleep(0.1)
        else:
            pytest.fail(f"ray start --head did not come up: {log_path.read_text()}")
        yield f"127.0.0.1:{port}", token, Path(temp_dir)
    finally:
        head.send_signal(signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()
        subprocess.run(["pkill", "-f", temp_dir], check=False)  # anything left of this node
        shutil.rmtree(temp_dir, ignore_errors=True)


def test_a_token_cluster_refuses_a_wrong_token_and_serves_the_right_one(token_cluster, tmp_path,
                                                                        capsys):  # fmt: skip
    address, token, _ = token_cluster
    wrong = on_cluster(stress_args(tmp_path / "wrong", "--ray", address), "0" * 64)
    assert wrong.returncode == 2, wrong.stderr
    assert "check that this machine has the cluster's token" in wrong.stderr
    assert "Traceback" not in wrong.stderr and not (tmp_path / "wrong").exists()
    right = on_cluster(stress_args(tmp_path / "right", "--ray", address), token)
    assert right.returncode == 0, right.stderr
    assert main(stress_args(tmp_path / "local", batch=7)) == 0
    capsys.readouterr()
    same_files(tmp_path / "local", tmp_path / "right", ["report.json", "rides.csv"])


def on_cluster(args, token):
    """``velogym ARGS`` in a driver process of its own with the cluster's token."""
    script = f"import sys; from velogym.cli import main; sys.exit(main({args!r}))"
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": token, "RAY_ADDRESS": ""}
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600, env=env)  # fmt: skip


def validation_rows(out):
    """log.csv without its wall-clock column: the validations of the trained weights."""
    rows = (out / "log.csv").read_text().splitlines()
    return [",".join(c for i, c in enumerate(row.split(",")) if i != 1) for row in rows]


def test_rllib_training_on_a_cluster_gives_the_local_runs_log(token_cluster, ray_runtime,
                                                              tmp_path, capsys):  # fmt: skip
    pytest.importorskip("ray.rllib")
    pytest.importorskip("torch")
    address, token, temp_dir = token_cluster

    def train(out, *extra):
        return ["train", "--task", "cadence", "--algo", "ppo", "--backend", "rllib", "--steps",
                "512", "--eval-every", "256", "--env-runners", "1", "--envs-per-runner", "4",
                "--set", "rollout_fragment_length=64", "--set", "num_epochs=1", "--env-kwargs",
                '{"max_episode_steps": 150}', "--out", str(out), "--quiet", *extra]  # fmt: skip

    remote = on_cluster(train(tmp_path / "cluster", "--ray", address), token)
    assert remote.returncode == 0, remote.stderr
    # The env runner was an actor of the cluster's node (the driver is not a node).
    assert any("EnvRunner" in p.read_text(errors="replace")
               for p in temp_dir.rglob("worker-*.out")), "no env runner ran on the cluster"  # fmt: skip
    assert main(train(tmp_path / "local")) == 0
    capsys.readouterr()
    local, cluster = validation_rows(tmp_path / "local"), validation_rows(tmp_path / "cluster")
    assert len(local) == 4 and cluster == local


def test_bench_measures_stress_locally_and_through_ray(ray_runtime):
    from velogym import bench

    rates = bench.bench_stress_ray(rides=8, batch=4, runs=1)
    assert set(rates) == {"local", "ray"} and all(r > 0 for r in rates.values())
