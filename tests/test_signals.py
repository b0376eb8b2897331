"""SIGINT and SIGTERM sent to a running ``velogym simulate``, ``reproduce``
and ``evaluate`` (issue 10): exit 130 / 143 within 2 s, one line on stderr,
no temporary file left, the previous output intact, nothing half-written."""

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: About 7 s of core work (a 0.1 ms RK4 step for 6000 s) and a 7 MB CSV.
SLOW = "duration_s = 6000.0\n[sim]\nphysics_step_s = 0.0001\nwind_step_s = 0.1\n"
SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]


def start(*args, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "velogym.cli", *map(str, args)], cwd=cwd,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=lambda: os.umask(0o022),
    )  # fmt: skip


def wait_for(condition, proc, timeout=60.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the command never got going"
        time.sleep(0.02)


def interrupt(proc, signum):
    """Send ``signum``; return (seconds until the exit, stdout, stderr)."""
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"still running 10 s after {signum!r}: {err.decode()}")
    return time.monotonic() - sent, out.decode(), err.decode()


def check_stopped(proc, signum, elapsed, err):
    assert proc.returncode == 128 + signum, err
    assert elapsed < 2.0, f"{elapsed:.2f} s"
    assert err == f"velogym: interrupted by {signal.Signals(signum).name}\n"


def digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in Path(folder).iterdir()}


def hidden(folder):
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("signum", SIGNALS)
def test_a_running_simulate_stops_and_keeps_the_previous_csv(tmp_path, signum):
    (tmp_path / "slow.toml").write_text(SLOW)
    (tmp_path / "trace.csv").write_text("previous run\n")
    proc = start("simulate", "slow.toml", "--out", "trace.csv", "--plot", "trace.png",
                 cwd=tmp_path)  # fmt: skip
    wait_for(lambda: hidden(tmp_path), proc)  # its temporary folders exist: it is running
    time.sleep(0.5)
    elapsed, out, err = interrupt(proc, signum)
    check_stopped(proc, signum, elapsed, err)
    assert out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slow.toml", "trace.csv"]
    assert (tmp_path / "trace.csv").read_text() == "previous run\n"


def test_a_simulate_stopped_while_writing_its_csv_leaves_nothing(tmp_path):
    # 8000 s at a 10 ms control period: the core writes a ~180 MB CSV for
    # seconds; the signal comes once the CSV is being written.
    (tmp_path / "long.toml").write_text("duration_s = 8000.0\n[sim]\ncontrol_period_s = 0.01\n")
    proc = start("simulate", "long.toml", "--out", "trace.csv", cwd=tmp_path)

    def writing():
        return any(f.stat().st_size > 1 << 20 for d in tmp_path.glob(".*") for f in d.iterdir())

    wait_for(writing, proc)
    elapsed, _, err = interrupt(proc, signal.SIGTERM)
    check_stopped(proc, signal.SIGTERM, elapsed, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


@pytest.fixture(scope="module")
def previous_reproduction(tmp_path_factory):
    base = tmp_path_factory.mktemp("rep")
    proc = start("reproduce", "--out", "out", cwd=base)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err.decode()
    folder = base / "out"
    assert stat_modes(folder) == {0o644}
    assert oct(folder.stat().st_mode & 0o777) == oct(0o755)
    return base, digests(folder)


def stat_modes(folder):
    return {p.stat().st_mode & 0o777 for p in Path(folder).iterdir()}


@pytest.mark.parametrize("signum", SIGNALS)
def test_a_running_reproduce_stops_and_keeps_the_previous_folder(previous_reproduction, signum):
    base, before = previous_reproduction
    proc = start("reproduce", "--out", "out", cwd=base)

    def drawing():  # some figures are in the temporary folder, not all
        return any(len(list(d.glob("*.png"))) >= 2 for d in base.glob(".out.tmp-*"))

    wait_for(drawing, proc)
    elapsed, _, err = interrupt(proc, signum)
    check_stopped(proc, signum, elapsed, err)
    assert sorted(p.name for p in base.iterdir()) == ["out"]
    assert digests(base / "out") == before


def test_a_reproduce_stopped_before_its_first_run_leaves_no_folder(tmp_path):
    proc = start("reproduce", "--out", "fresh", cwd=tmp_path)
    wait_for(lambda: list(tmp_path.glob(".fresh.tmp-*")), proc)
    elapsed, _, err = interrupt(proc, signal.SIGINT)
    check_stopped(proc, signal.SIGINT, elapsed, err)
    assert list(tmp_path.iterdir()) == []


def test_a_running_evaluate_stops_without_a_results_folder(tmp_path):
    proc = start("evaluate", "--task", "ride", "--policy", "fuzzy-both", "--quiet", "--reps",
                 "100000", "--out", "ev", cwd=tmp_path)  # fmt: skip
    time.sleep(2.5)  # imports done, rolling out or bootstrapping (about 6 s in all)
    assert proc.poll() is None
    elapsed, _, err = interrupt(proc, signal.SIGINT)
    check_stopped(proc, signal.SIGINT, elapsed, err)
    assert list(tmp_path.iterdir()) == []
