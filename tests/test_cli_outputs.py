"""The command line's outputs and options against hostile input (issue 10):
an output that is an input is refused, pipes / devices / ``-`` are written
directly, the umask is kept, a failed plot leaves no CSV, messages name the
user's paths, numeric options are range-checked, and an internal error is
one line with exit 70."""

import csv
import hashlib
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import velogym
from velogym import bench, output

ROOT = Path(__file__).resolve().parents[1]
HILLY = ROOT / "examples/hilly_ride.toml"
SHORT = "duration_s = 20.0\n"  # 201 rows: fast


def run_cli(*args, umask=None, cwd=None, env=None, **kwargs):
    def preexec():
        os.umask(umask)

    kwargs.setdefault("stdout", subprocess.PIPE)
    return subprocess.run(
        [sys.executable, "-m", "velogym.cli", *map(str, args)], stderr=subprocess.PIPE,
        check=False, preexec_fn=None if umask is None else preexec, cwd=cwd,
        env=None if env is None else {**os.environ, **env}, timeout=120, **kwargs,
    )  # fmt: skip


def err_text(result):
    return result.stderr.decode()


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def no_temporaries(folder):
    return [p.name for p in Path(folder).iterdir() if ".tmp" in p.name or p.name.startswith(".")]


def one_line_error(result, *needles):
    text = err_text(result)
    assert result.returncode == 2, text
    assert text.count("\n") == 1 and text.startswith("velogym: error: "), text
    assert "Traceback" not in text and ".tmp" not in text
    for n in needles:
        assert n in text, text


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SHORT)
    return path


# --- outputs that are inputs ---------------------------------------------------


@pytest.mark.parametrize("spelling", ["same", "dotted", "symlink", "plot"])
def test_an_output_that_is_the_scenario_is_refused(tmp_path, scenario, spelling):
    before = digest(scenario)
    if spelling == "symlink":
        (tmp_path / "link.csv").symlink_to(scenario)
    target = {"same": scenario, "dotted": tmp_path / "." / ".." / tmp_path.name / "s.toml",
              "symlink": tmp_path / "link.csv", "plot": tmp_path / "t.csv"}[spelling]  # fmt: skip
    args = ["simulate", scenario, "--out", target]
    if spelling == "plot":
        args += ["--plot", scenario]
    result = run_cli(*args)
    one_line_error(result, "is the input scenario", "refusing to overwrite")
    assert digest(scenario) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["s.toml"] + (["link.csv"] if spelling == "symlink" else [])
    )


def test_an_output_that_is_the_gpx_file_of_the_course_is_refused(tmp_path):
    gpx = tmp_path / "course.gpx"
    gpx.write_text("<gpx></gpx>\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text(SHORT + "[course]\nkind = 'gpx'\npath = 'course.gpx'\n")
    result = run_cli("simulate", scenario, "--out", gpx)
    one_line_error(result, "course.gpx", "course.path")
    assert gpx.read_text() == "<gpx></gpx>\n"


def test_out_and_plot_on_the_same_file_are_refused(tmp_path, scenario):
    result = run_cli("simulate", scenario, "--out", tmp_path / "x", "--plot", tmp_path / "x")
    one_line_error(result, "same file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_an_output_folder_holding_an_input_or_foreign_files_is_refused(tmp_path):
    folder = tmp_path / "runs"
    folder.mkdir()
    mine = folder / "ride.json"
    mine.write_text("{}")
    result = run_cli("evaluate", "--task", "ride", "--policy", "constant", "--scenario", mine,
                     "--out", folder, "--quiet")  # fmt: skip
    one_line_error(result, "holds the input --scenario", "replaced as a whole")
    result = run_cli("reproduce", "--out", folder)
    one_line_error(result, "does not write", "ride.json")
    result = run_cli("reproduce", "--out", tmp_path, cwd=tmp_path)
    one_line_error(result, "current folder")
    assert mine.read_text() == "{}" and sorted(p.name for p in folder.iterdir()) == ["ride.json"]


# --- non-regular targets -------------------------------------------------------


@pytest.fixture(scope="module")
def reference_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ref")
    scenario = folder / "s.toml"
    scenario.write_text(SHORT)
    result = run_cli("simulate", scenario, "--out", folder / "t.csv")
    assert result.returncode == 0, err_text(result)
    return scenario, (folder / "t.csv").read_bytes()


@pytest.mark.parametrize("target", ["-", "/dev/stdout"])
def test_stdout_targets_get_the_csv_and_the_summary_goes_to_stderr(reference_csv, target):
    scenario, expected = reference_csv
    result = run_cli("simulate", scenario, "--out", target)
    assert result.returncode == 0, err_text(result)
    assert result.stdout == expected
    assert "distance" in err_text(result)
    assert os.path.islink("/dev/stdout")
    assert no_temporaries(scenario.parent) == []


def test_dev_null_stays_a_device(reference_csv):
    scenario, _ = reference_csv
    before = os.stat("/dev/null")
    result = run_cli("simulate", scenario, "--out", "/dev/null", stdout=None)
    assert result.returncode == 0, err_text(result)
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_fifo_target_is_written_directly(tmp_path, reference_csv):
    scenario, expected = reference_csv
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    result = run_cli("simulate", scenario, "--out", fifo)
    reader.join(30)
    assert result.returncode == 0, err_text(result)
    assert got == [expected]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.csv"]


def test_a_plot_to_stdout_is_a_png_and_the_table_goes_to_stderr():
    result = run_cli("power-curve", "--plot", "-")
    assert result.returncode == 0, err_text(result)
    assert result.stdout[:8] == b"\x89PNG\r\n\x1a\n"
    assert "roadster" in err_text(result)


# --- umask, all or nothing, user paths -----------------------------------------


@pytest.mark.parametrize("mask", [0o022])
def test_created_files_follow_the_umask(tmp_path, scenario, mask):
    out, plot = tmp_path / "t.csv", tmp_path / "t.png"
    result = run_cli("simulate", scenario, "--out", out, "--plot", plot, umask=mask)
    assert result.returncode == 0, err_text(result)
    for p in (out, plot):
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml", "t.csv", "t.png"]


def test_the_csv_is_byte_identical_to_the_core_writer(tmp_path):
    out = tmp_path / "t.csv"
    result = run_cli("simulate", HILLY, "--out", out)
    assert result.returncode == 0, err_text(result)
    velogym.simulate(HILLY, csv_path=tmp_path / "core.csv")  # the core's own atomic writer
    assert out.read_bytes() == (tmp_path / "core.csv").read_bytes()
    with out.open() as f:
        assert next(csv.reader(f)) == list(velogym.TRACE_COLUMNS)


@pytest.mark.parametrize("plot", ["missing/p.png", "folder", "/dev/full"])
def test_a_failing_plot_leaves_no_csv_and_names_the_users_path(tmp_path, scenario, plot):
    (tmp_path / "folder").mkdir()
    old = tmp_path / "t.csv"
    old.write_text("previous\n")
    target = plot if plot.startswith("/") else str(tmp_path / plot)
    result = run_cli("simulate", scenario, "--out", old, "--plot", target)
    one_line_error(result, f"--plot {target}")
    assert old.read_text() == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "s.toml", "t.csv"]


def test_a_missing_out_folder_names_the_users_path(tmp_path, scenario):
    result = run_cli("simulate", scenario, "--out", tmp_path / "nowhere" / "t.csv")
    one_line_error(result, f"--out {tmp_path / 'nowhere' / 't.csv'}")


# --- numeric options -----------------------------------------------------------
# The issue's examples run as subprocesses; the other cases in-process (they
# fail before any work).


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["power-curve", "--step", "0"], "--step = 0 is outside the allowed range (0, 100] m/s"),
        (["power-curve", "--step", "-0.5"], "--step = -0.5 is outside the allowed range (0, 100]"),
        (["power-curve", "--max-speed", "1e12"],
         "--max-speed = 1e+12 is outside the allowed range (0, 200] m/s"),
        (["bench", "fuzzy", "--seconds", "1e9"],
         "--seconds = 1e+09 is outside the allowed range (0, 3600] s"),
    ],
)  # fmt: skip
def test_the_issues_numeric_examples_exit_2_with_the_range(tmp_path, args, needle):
    result = run_cli(*args, cwd=tmp_path)
    one_line_error(result, needle)
    assert result.stdout == b""
    assert list(tmp_path.iterdir()) == []


def in_process(capsys, *args):
    from velogym.cli import main

    code = main([str(a) for a in args])
    return code, capsys.readouterr()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["power-curve", "--step", "nan"], "--step = nan"),
        (["power-curve", "--step", "100.5"], "--step = 100.5"),
        (["power-curve", "--max-speed", "inf"], "--max-speed = inf"),
        (["power-curve", "--max-speed", "0"], "--max-speed = 0"),
        (["power-curve", "--max-speed", "200", "--step", "0.001"],
         "200001 speeds, more than the allowed 100000"),
        (["power-curve", "--plot", "p.nosuchformat"], "--plot p.nosuchformat: matplotlib cannot"),
        (["bench", "env", "--seconds", "0"], "--seconds = 0"),
        (["bench", "fuzzy", "--seconds", "nan"], "--seconds = nan"),
        (["bench", "suite", "--runs", "0"], "--runs = 0 is outside the allowed range [1, 100]"),
        (["bench", "stress", "--rides", "0"], "--rides = 0"),
        (["bench", "stress", "--batch", "10000000"], "--batch = 10000000"),
        (["evaluate", "--task", "ride", "--policy", "constant", "--reps", "0"], "--reps = 0"),
        (["evaluate", "--task", "ride", "--policy", "constant", "--reps", "1000000000"],
         "--reps = 1000000000 is outside the allowed range [1, 100000]"),
        (["stress", "--task", "ride", "--policy", "constant", "--rides", str(10**12)],
         "--rides = 1000000000000 is outside the allowed range [1, 1000000]"),
        (["stress", "--task", "ride", "--policy", "constant", "--rides", "5", "--seed", "-1"],
         "--seed = -1"),
    ],
)  # fmt: skip
def test_numeric_options_are_range_checked(tmp_path, monkeypatch, capsys, args, needle):
    monkeypatch.chdir(tmp_path)
    code, captured = in_process(
        capsys, *args, *(["--out", "o"] if args[0] in ("evaluate", "stress") else [])
    )
    assert code == 2
    assert captured.err.startswith("velogym: error: ") and captured.err.count("\n") == 1
    assert needle in captured.err, captured.err
    assert captured.out == "" and list(tmp_path.iterdir()) == []


def test_power_curve_at_the_limits_runs(capsys):
    code, captured = in_process(capsys, "power-curve", "--max-speed", "200", "--step", "100")
    assert code == 0
    assert captured.out.splitlines()[-1].split()[0] == "200.0"


def test_bench_fuzzy_seconds_limit():
    bench.check_args("fuzzy", seconds=3600)
    with pytest.raises(ValueError, match="--seconds = 3601"):
        bench.check_args("fuzzy", seconds=3601)


# --- the last-resort handler ---------------------------------------------------

# The commands look their helpers up in velogym.cli.commands (velogym.cli re-exports them).
BOOM = ("import sys; from velogym import cli; from velogym.cli import commands\n"
        "def boom(*a, **k):\n    raise RuntimeError('boom\\nsecond line')\n"
        "commands.power_curves = boom\nsys.exit(cli.main(['power-curve']))\n")  # fmt: skip


def test_an_internal_error_is_one_line_and_exit_70():
    result = subprocess.run([sys.executable, "-c", BOOM], capture_output=True, text=True,
                            check=False, timeout=60)  # fmt: skip
    assert result.returncode == 70, result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith("velogym: internal error: RuntimeError: boom second line;")
    assert "please report it" in result.stderr


def test_velogym_debug_prints_the_traceback():
    result = subprocess.run([sys.executable, "-c", BOOM], capture_output=True, text=True,
                            check=False, timeout=60, env={**os.environ, "VELOGYM_DEBUG": "1"})  # fmt: skip
    assert result.returncode == 70
    assert "Traceback" in result.stderr and "velogym: internal error" in result.stderr


# --- the helpers in-process ----------------------------------------------------


def test_output_set_commits_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    with pytest.raises(RuntimeError), output.OutputSet() as outs:
        outs.add("--out", a).write_text("new a")
        outs.add("--plot", b)
        raise RuntimeError("the plot failed")
    assert a.read_text() == "old a" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    with output.OutputSet() as outs:
        outs.add("--out", a).write_text("new a")
        outs.add("--plot", b).write_text("new b")
        outs.commit()
    assert (a.read_text(), b.read_text()) == ("new a", "new b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_output_set_follows_a_changed_umask(tmp_path):
    previous = os.umask(0o077)
    try:
        with output.OutputSet() as outs:
            outs.add("--out", tmp_path / "a").write_text("a")
            outs.commit()
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "a").stat().st_mode) == 0o600


def test_run_in_worker_returns_and_raises():
    assert output.run_in_worker(lambda x, y=1: x + y, 2, y=3) == 5
    with pytest.raises(KeyError, match="gone"):
        output.run_in_worker(lambda: {}["gone"])
