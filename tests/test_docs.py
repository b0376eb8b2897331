"""The documentation is built and tested like code: the site builds with
warnings as errors (every reference, toctree entry and internal link
resolves), the task pages' tables are the core's, the README stays short and
its links resolve, and every code block is run or checked: Python blocks run
under pytest-markdown-docs (``make test-docs``), shell blocks' ``velogym``
commands parse with the CLI's own parser, TOML and JSON blocks parse."""

import ast
import csv
import inspect
import itertools
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import velogym  # registers the tasks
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
    latest = max(velogym.TASK_VERSIONS)
    for task in ["cadence", "shift", "ride"]:
        page = (ROOT / "docs" / "tasks" / f"{task}.md").read_text(encoding="utf-8")
        assert f"`velogym/{task.capitalize()}-v{latest}` (current)" in page, task
        assert f'gym.make("velogym/{task.capitalize()}-v{latest}")' in page, task
        html = (site / "tasks" / f"{task}.html").read_text(encoding="utf-8")
        for version in velogym.TASK_VERSIONS:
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


def _g(x: float) -> str:
    """A number in its shortest form."""
    return f"{x:g}"


def _typed_figures() -> list[tuple[str, str]]:
    """(page, phrase) for every figure typed in the pages' prose that is not in
    a generated block: each phrase is built from the value in the code (the
    core's configuration, a constant, a computation, or a generated block),
    so a page that disagrees with the code fails. A dated record (a table
    marked ``DATED``, below) is the record of a run and not checked here."""
    from velogym import _core
    from velogym import suites as suite_files
    from velogym.cluster import INIT_TIMEOUT_S
    from velogym.evaluation.stress import STOP_GRACE_S
    from velogym.policies.mlp import MAX_ARRAY_BYTES
    from velogym.sim import fuzzy
    from velogym.sim.simulation import power_curves

    words = {2: "twice", 3: "three", 4: "four", 9: "nine"}
    v1 = json.loads(gym.make("velogym/Ride-v1").unwrapped._core.config_json)
    v2 = json.loads(gym.make("velogym/Ride-v2").unwrapped._core.config_json)
    v3 = json.loads(gym.make("velogym/Ride-v3").unwrapped._core.config_json)
    sim, episode, stats, rnd = v1["sim"], v1["episode"], v1["stats"], v1["randomization"]
    harsh = _core.randomization_profile("harsh")
    harsh = json.loads(harsh) if isinstance(harsh, str) else harsh
    drive = v1["drivetrain"]
    cassette, rings = drive["cassette"], drive["chainrings"]
    cog = cassette[len(cassette) - drive["gear"]]  # gear 1 is the largest cog
    r1, r2 = v1["reward"], v2["reward"]
    steps = episode["max_episode_steps"]
    suite = suite_files.load("standard-v1")
    (seeds,) = {len(s.seeds) for s in suite.scenarios}  # the same number for every scenario
    out = [
        # the core's defaults: control, episode end, randomization
        ("docs/tasks/index.md", f"`MultiDiscrete([{v1['force_levels']}, 5])`"),
        (
            "docs/tasks/index.md",
            f"(x `max_force_change`, default {_g(v1['max_force_change'])}: "
            f"a change of at most {_g(v1['max_force_change'] / sim['control_period_s'])} per second",
        ),
        ("docs/tasks/index.md", f"saturated to 1..{len(cassette)}"),
        (
            "docs/tasks/index.md",
            f"q_c = exp(-\\|target - cadence\\| / {_g(v3['reward']['cadence_scale_rpm'])} rpm)",
        ),
        ("docs/tasks/v3.md", f"q_c = exp(-e / {_g(v3['reward']['cadence_scale_rpm'])} rpm)"),
        (  # the slopes at the target: 1/scale of the exponential, 1/scale of the linear
            "docs/tasks/v3.md",
            f"the first rpm of error costs "
            f"{words[round(r2['cadence_scale_rpm'] / v3['reward']['cadence_scale_rpm'])]} "
            "what it costs in v2",
        ),
        (
            "docs/tasks/v3.md",
            f'"cadence_scale_rpm": {_g(v3["reward"]["cadence_scale_rpm"])}',
        ),
        (
            "docs/tasks/index.md",
            f"q_c = 1 - min(\\|target - cadence\\| / {_g(r1['cadence_scale_rpm'])} rpm, 1)",
        ),
        (
            "docs/tasks/index.md",
            f"(below {_g(episode['stall_speed_mps'])} m/s for more than "
            f"{_g(episode['stall_time_s'])} s",
        ),
        ("docs/tasks/index.md", f"after {steps} steps = {_g(steps * sim['control_period_s'])} s"),
        (
            "docs/tasks/index.md",
            f"(shifts within {_g(stats['chatter_window_s'])} s of the previous one)",
        ),
        (
            "docs/tasks/index.md",
            f"({_g(rnd['course']['length_m'][0] / 1000)}-"
            f"{_g(rnd['course']['length_m'][1] / 1000)} km of flats, climbs up to "
            f"{_g(100 * rnd['course']['max_abs_grade'])} %",
        ),
        (
            "docs/tasks/index.md",
            "a wind (steady {}..{} m/s".format(*map(_g, rnd["wind"]["mean_mps"])),
        ),
        (
            "docs/tasks/index.md",
            "the rider's mass ({}-{} kg), target cadence ({}-{} rpm) and power ({}-{} W)".format(
                *map(
                    _g, [*rnd["rider_mass_kg"], *rnd["target_cadence_rpm"], *rnd["target_power_w"]]
                )
            ),
        ),
        # the stress tests' distributions and failure definitions
        (
            "docs/stress.md",
            "grades to {} %, gusts sigma up to {} m/s, riders of {}-{} kg, targets of {}-{} rpm".format(
                _g(100 * harsh["course"]["max_abs_grade"]),
                _g(harsh["wind"]["gust_sigma_mps"][1]),
                *map(_g, [*harsh["rider_mass_kg"], *harsh["target_cadence_rpm"]]),
            ),
        ),
        (
            "docs/stress.md",
            f"cadence more than {_g(stats['fail_cadence_band_rpm'])} rpm off for over "
            f"{_g(stats['fail_cadence_time_s'])} s; chatter, {words[stats['fail_chatter_shifts']]} shifts "
            f"within {_g(stats['fail_chatter_window_s'])} s; force saturated for over "
            f"{_g(stats['fail_force_time_s'])} s",
        ),
        # v2's costs and look-ahead against v1's
        ("docs/tasks/v2.md", f"a shift costs at most {_g(r1['shift_cost'])} of a step"),
        (
            "docs/tasks/v2.md",
            f"a shift costs {_g(r2['shift_cost'])} (half a second of riding), plus up to "
            f"{words[int(r2['shift_recency_cost'])]} that again right after another shift, decaying over "
            f"{_g(r2['shift_recency_time_s'])} s",
        ),
        (
            "docs/tasks/v2.md",
            f"a reversal within {_g(r2['reversal_window_s'])} s costs "
            f"{_g(r2['reversal_cost'])} more",
        ),
        ("docs/tasks/v2.md", f"(`force_cost = {_g(r2['force_cost'])}`)"),
        (
            "docs/tasks/v2.md",
            "the grade {}, {}, {} and {} m ahead".format(*map(_g, v2["lookahead_m"])),
        ),
        # the model's defaults
        (
            "docs/model.md",
            f"fixed {_g(sim['physics_step_s'])} s step (configurable), inside a "
            f"{_g(sim['control_period_s'])} s control period",
        ),
        ("docs/model.md", f"`wind_step_s` ({_g(sim['wind_step_s'])} s by default"),
        (
            "docs/model.md",
            f"a default {'-'.join(map(str, rings))} triple and an {len(cassette)}-speed "
            f"Shimano {cassette[0]}-{cassette[-1]} cassette ({'-'.join(map(str, cassette))})",
        ),
        (
            "docs/model.md",
            f"The default is {drive['front_teeth']}/{cog} (G = {cog / drive['front_teeth']:.3f})",
        ),
        (
            "docs/model.md",
            f"other ratio is {rings[0]}/{cassette[-1]} (G = {cassette[-1] / rings[0]:.2f})",
        ),
        # constants named beside their figure
        ("docs/guarantees.md", f"refused above {MAX_ARRAY_BYTES // 2**20} MiB in all"),
        ("docs/guarantees.md", f"after {_g(STOP_GRACE_S)} s (`velogym.stress.STOP_GRACE_S`)"),
        (
            "docs/guarantees.md",
            f"at most {_g(INIT_TIMEOUT_S)} s (`velogym.cluster.INIT_TIMEOUT_S`)",
        ),
        # the benchmark suite
        (
            "docs/evaluating.md",
            f"`standard-v1` has {words[len(suite.scenarios)]} scenarios, "
            f"{words[seeds]} reset seeds each",
        ),
    ]
    # the suite's scenarios as the evaluation page's table describes them
    sc = {s.name: s.options for s in suite.scenarios}

    def km(name: str) -> str:
        return _g(sc[name]["course"]["points"][-1][0] / 1000)

    def steepest(name: str) -> float:
        points = sc[name]["course"]["points"]
        return max(abs(b[1] - a[1]) / (b[0] - a[0]) for a, b in itertools.pairwise(points))

    rows = [
        f"| `flat` | {km('flat')} km flat, calm",
        f"| `rolling-hills` | {km('rolling-hills')} km of rollers at 2-{100 * steepest('rolling-hills'):.0f} %",
        f"| `long-climb` | {km('long-climb')} km at 6-{100 * steepest('long-climb'):.0f} % in pieces, "
        f"{sc['long-climb']['front_teeth']}-tooth ring",
        f"| `fast-descent` | {km('fast-descent')} km at -5 to -{100 * steepest('fast-descent'):.0f} %",
        f"| `headwind` | {km('headwind')} km flat into a steady {_g(sc['headwind']['wind']['mean_mps'])} m/s headwind",
        f"| `gusty-cross-country` | {km('gusty-cross-country')} km of hills, gusts sigma "
        f"{_g(sc['gusty-cross-country']['wind']['gust_sigma_mps'])} m/s, a drifting mean",
        f"| `heavy-rider` | {_g(sc['heavy-rider']['rider_mass_kg'])} kg rider on a "
        f"{sc['heavy-rider']['preset']}, hills to {100 * steepest('heavy-rider'):.0f} %",
        f"| `light-rider` | {_g(sc['light-rider']['rider_mass_kg'])} kg rider on a "
        f"{sc['light-rider']['preset']} bike, the same hills",
    ]
    assert sc["light-rider"]["course"] == sc["heavy-rider"]["course"]  # "the same hills"
    out += [("docs/evaluating.md", row) for row in rows]
    # the Rust size limits
    for source, path in [("env-core/src/scenario.rs", "scenario::MAX_TRACE_BYTES"),
                         ("env-core/src/batch/mod.rs", "batch::MAX_BATCH_BYTES")]:  # fmt: skip
        name = path.split("::")[-1]
        gib = re.search(rf"pub const {name}: u64 = (\d+) \* crate::check::GIB;",
                        (ROOT / source).read_text(encoding="utf-8"))  # fmt: skip
        assert gib, (source, name)
        out.append(("docs/guarantees.md", f"`velogym_core::{path}` ({gib[1]} GiB)"))
    # the fuzzy engine
    fis = fuzzy.thesis_force_controller()
    out.append(
        (
            "docs/python-api.md",
            f"RPMerr, RPMrate -> force change {fis.evaluate([50.0, 0.0])[0][0]:.1f}",
        )
    )
    n_points = inspect.signature(fuzzy.load).parameters["n_points"].default
    out.append(("docs/python-api.md", f"on N output samples ({n_points} by default"))
    # the power curves (thesis 4.1)
    speeds, curves = power_curves()

    def watts(preset: str, v: float) -> str:
        return f"{float(np.interp(v, speeds, curves[preset])):.0f} W"

    out += [
        (
            "docs/model.md",
            f"the sports bike needs {watts('sports', 10)} at 10 m/s and "
            f"{watts('sports', 15)} at 15 m/s",
        ),
        ("docs/model.md", f"the racing bike {watts('racing', 10)} and {watts('racing', 15)}"),
        ("docs/model.md", f"{watts('roadster', 5)} at 5 m/s against the thesis's"),
        ("docs/model.md", f"and {watts('roadster', 10)} at 10 m/s against 450 W"),
    ]
    # the presets' rolling coefficients (the core's table), and the roadster's
    # coefficient that would meet the thesis's 100 W at 5 m/s
    bike = (ROOT / "env-core/src/bike.rs").read_text(encoding="utf-8")
    presets = {name: [float(x) for x in values.split(",")] for name, values
               in re.findall(r"Preset::(\w+) => \(([^)]*)\),", bike)}  # fmt: skip
    g0 = float(re.search(r"GRAVITY_MPS2: f64 = ([\d.]+);",
                         (ROOT / "env-core/src/lib.rs").read_text(encoding="utf-8"))[1])  # fmt: skip
    order = ["Roadster", "Sports", "Racing", "CommutingHpv", "UltimateHpv"]
    out.append(
        (
            "docs/model.md",
            "velogym uses {}, {}, {}, {}, {} for roadster, sports, racing, "
            "commuting HPV and ultimate HPV".format(*(f"{presets[p][4]:.4f}" for p in order)),
        )
    )
    _, bike_kg, rider_kg, _, c_r = presets["Roadster"]
    weight = (bike_kg + rider_kg) * g0
    at5 = float(np.interp(5, speeds, curves["roadster"]))
    c_100 = c_r + (100 - at5) / (weight * 5)
    at10 = float(np.interp(10, speeds, curves["roadster"])) + (c_100 - c_r) * weight * 10
    out.append(
        (
            "docs/model.md",
            f"(100 W at 5 m/s needs C_r ≈ {c_100:.3f}, which gives {at10:.0f} W at 10 m/s)",
        )
    )
    # what a held wind leaves out, v2's look-ahead in seconds, the random rollers
    tau = rnd["wind"]["gust_tau_s"]
    out.append(
        ("docs/model.md", f"({100 * sim['wind_step_s'] / tau:.0f} % for gusts of τ = {_g(tau)} s)")
    )
    ahead = v2["lookahead_m"]
    out.append(("docs/tasks/v2.md", f"{ahead[0] / 8:.0f}-{ahead[-1] / 8:.0f} s at a typical 8 m/s"))
    out.append(
        (
            "docs/tasks/v2.md",
            "(whose rollers are {}-{} m pieces)".format(*map(_g, rnd["course"]["roller_piece_m"])),
        )
    )
    # the scenario example's drivetrain and sim sections, said to be the defaults
    example = next(
        tomllib.loads(body) for page, _, body in blocks("toml") if page == "docs/scenarios.md"
    )
    for key in ["crank_length_m", "wheel_radius_m", "efficiency", "chainrings", "cassette"]:
        assert example["drivetrain"][key] == drive[key], key
    for key in [
        "control_period_s",
        "physics_step_s",
        "cadence_filter_tau_s",
        "wind_step_s",
        "integrator",
    ]:
        assert example["sim"][key] == sim[key], key
    # the reproduction's choices (env-core/src/reproduce.rs): its control period, the shift test
    rust = (ROOT / "env-core/src/reproduce.rs").read_text(encoding="utf-8")
    test = rust[rust.index("fn shift_test(") :]
    period = float(re.search(r"const CONTROL_PERIOD_S: f64 = ([\d.]+);", rust)[1])
    gear = int(re.search(r"s\.drivetrain\.gear = (\d+);", test)[1])
    grade, start, rate = (float(re.search(rf"{key}: ([\d.]+),", test)[1])
                          for key in ("grade", "start_s", "rate_per_s"))  # fmt: skip
    out += [
        ("docs/thesis.md", f"every {_g(period)} s (Simulink ran the fuzzy block"),
        ("docs/thesis.md", f"velogym uses {drive['front_teeth']}/{cassette[len(cassette) - gear]} "
         f"(gear {gear}) and a ramp of {_g(rate)} /s (the {_g(100 * grade)} % grade fully applied "
         f"at {_g(start + 1 / rate)} s)"),
    ]  # fmt: skip
    # the choices' figures: the closed loops at the default control period, the
    # shift test's shifts a minute with the shifter at every step and with its
    # default interval (velogym_core::reproduce::choices, run by the core)
    from velogym.policies.baselines import FuzzyShiftPolicy
    from velogym.sim.reproduce import choices

    ch = choices()
    period = _g(ch["control_period_s"])
    assert ch["control_period_s"] == sim["control_period_s"]  # "of scenarios and environments"
    shifter = FuzzyShiftPolicy(gym.make("velogym/Shift-v1")).config["min_shift_interval_s"]
    assert shifter == ch["min_shift_interval_s"]  # the baseline's default is the scenarios'
    out += [
        ("docs/thesis.md", f"The default control period of scenarios and environments is {period} s; "
         f"there the 22/32 overshoot is {ch['overshoot_22_32_pct']:.0f} % and the 42/13 "
         f"steady-state error {ch['steady_error_below_42_13_rpm']:.1f} rpm below the set point"),
        ("docs/thesis.md", f"chatters ({ch['every_step_shifts_per_min']:.0f} shifts a minute on the "
         f"shift test at a {period} s control period)"),
        ("docs/thesis.md", f"`min_shift_interval_s` (default {_g(ch['min_shift_interval_s'])} s) "
         "between shifts"),
        ("docs/thesis.md", f"shifts {ch['rate_limited_shifts_per_min']:.0f} times a minute on the "
         "same ride"),
    ]  # fmt: skip
    # the Python property tests' sizes (their settings in tests/)
    tree = ast.parse((ROOT / "tests/test_properties_api.py").read_text(encoding="utf-8"))
    top = {n.targets[0].id: n.value for n in tree.body
           if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)}  # fmt: skip
    ex = ast.literal_eval(top["EXAMPLES"])
    dtypes = len(top["REAL_DTYPES"].elts) + len(top["OTHER_DTYPES"].elts)
    hostile = (ROOT / "tests/test_hostile_evaluation.py").read_text(encoding="utf-8")
    npz = re.search(r"@settings\(max_examples=(\d+),[^@]*@given\(header_changes=", hostile)[1]
    out.append(("docs/guarantees.md", f"in Python (hypothesis): {ex['scenario']} scenario dicts, "
                f"{ex['numpy_scenario']} numpy-scalar twins, {ex['options']} reset options, and "
                f"{ex['actions']} actions of {dtypes} dtypes in {len(top['LAYOUTS'].elts)} memory "
                f"layouts"))  # fmt: skip
    out.append(("docs/guarantees.md", f"adapter, each checked against the contiguous float64 result; {npz} "
                "`.npz` policy files with random header fields"))  # fmt: skip
    # the figures velogym reproduce draws
    from velogym.sim.reproduce import compute

    out.append(("docs/getting-started.md", f"drawing the {len(compute()['figures'])} figures"))
    # agent-shift against the fuzzy shifter: the generated suite table's rows
    rows, ride = {}, {}
    for line in README.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 8 and cells[0] == "Shift-v1":
            rows[cells[1]] = cells
        if len(cells) == 8 and cells[0] == "Ride-v1":
            ride[cells[1]] = float(cells[4].split()[0])
    ratio = ride["fuzzy-force"] / ride["fuzzy-both"]
    out.append(("docs/evaluating.md", f"the fuzzy force controller alone is more than "
                f"{words[int(ratio)]} times larger"))  # fmt: skip
    agent, ref = rows["agent-shift"], rows["fuzzy-shift"]
    err = [r[4].split()[0] for r in (agent, ref)]
    shifts = [float(r[6]) for r in (agent, ref)]
    ret = [float(r[2].split()[0]) for r in (agent, ref)]
    out += [
        ("docs/agents.md", f"fuzzy shifter: {err[0]} against {err[1]} rpm"),
        (
            "docs/agents.md",
            f"It shifts {shifts[0]:.1f} times a minute instead of {shifts[1]:.1f} "
            f"({100 * (1 - shifts[0] / shifts[1]):.0f} % fewer)",
        ),
        ("docs/agents.md", f"Its return is {100 * (1 - ret[0] / ret[1]):.1f} % lower"),
    ]

    # the shipped agents' runs, from their shipped validation logs
    def log(name: str) -> list[dict[str, float]]:
        path = ROOT / "python/velogym/agents" / f"{name}-ppo-log.csv"
        with path.open(encoding="utf-8") as f:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]

    ride_log, shift_log = log("ride"), log("shift")
    # the selection rule as the page states it, applied to the log, picks the page's checkpoint
    agents = " ".join((DOCS / "agents.md").read_text(encoding="utf-8").split())
    ratio = float(re.search(r"shift at most (\d+) % as often as fuzzy-both", agents)[1]) / 100
    fuzzy_val_shifts = float(
        re.search(r"fuzzy-both: [\d.]+ rpm, ([\d.]+) shifts a minute", agents)[1]
    )
    chosen = min((r for r in ride_log if r["val_stall_rate"] == 0
                  and r["val_shifts_per_min"] <= ratio * fuzzy_val_shifts),
                 key=lambda r: r["val_mean_abs_cadence_error_rpm"])  # fmt: skip
    best = max(shift_log, key=lambda r: r["val_score"])
    out += [
        ("docs/agents.md", f"The run took {ride_log[-1]['wall_s']:.0f} s for "
         f"{ride_log[-1]['steps'] / 1e6:.0f} M env-steps"),
        ("docs/agents.md", f"shipped checkpoint is the one at {chosen['steps'] / 1e6:.1f} M steps"),
        ("docs/agents.md", f"on 16 envs, seed 0) in {shift_log[-1]['wall_s']:.0f} s"),
        ("docs/agents.md", f"checkpoint is the one at {best['steps'] / 1e6:.2f} M env-steps, the best "
         "validation score"),
        ("docs/agents.md", f"The last checkpoint of the shipped run chatters "
         f"({shift_log[-1]['val_shifts_per_min']:.0f} shifts a minute"),
        ("docs/training.md", f"after {ride_log[-1]['steps'] / 1e6:.0f} M classic env-steps, "
         f"{ride_log[-1]['wall_s'] / 60:.0f} minutes"),
    ]  # fmt: skip
    # fuzzy-both on agent-ride's validation split, which the rule above compares with
    from velogym.policies.mlp import MlpPolicy
    from velogym.train.validation import Validation

    policy = MlpPolicy.load(ROOT / "python/velogym/agents/ride-ppo.npz")
    validation = Validation.build("ride", policy.env_kwargs, policy.task_version or 1)
    validation.run_references()
    ref = validation.reference["fuzzy-both"]
    out.append(("docs/agents.md", f"fuzzy-both: {ref['val_mean_abs_cadence_error_rpm']:.2f} rpm, "
                f"{ref['val_shifts_per_min']:.2f} shifts a minute"))  # fmt: skip
    # the fuzzy engine's reference cases
    cases = json.loads((ROOT / "tests/data/fuzzy_cases.json").read_text(encoding="utf-8"))
    out += [
        (
            "docs/python-api.md",
            f"checked to {cases['tolerance']:.0e}".replace("e-0", "e-")
            + " against an independent numpy",
        ),
        ("docs/python-api.md", f"(`tests/fuzzy_reference.py`, {len(cases['cases'])} cases)"),
    ]
    # the README and the development page count the Python blocks make test-docs runs
    n = len(blocks("python"))
    out += [(page, f"the {n} code blocks of the README and the docs")
            for page in ("README.md", "docs/development.md")]  # fmt: skip
    return out


#: The pages' typography, read as the phrases above spell it (ASCII).
PLAIN = str.maketrans({"\u2013": "-", "\u2212": "-", "\u00d7": "x", "\u03c3": "sigma"})


def test_the_typed_figures_of_the_pages_are_the_codes():
    for page, phrase in _typed_figures():
        text = " ".join((ROOT / page).read_text(encoding="utf-8").translate(PLAIN).split())
        assert " ".join(phrase.split()) in text, (page, phrase)


#: The blocks written from the code: tools/readme_figures.py's (checked by
#: tests/test_readme.py) and the core's integration_table example's (checked
#: by env-core/tests/integration_accuracy.rs).
GENERATED = re.compile(r"<!-- ([\w-]+):begin \(tools/readme_figures\.py\) -->.*?<!-- \1:end -->"
                       r"|<!-- (integration-[\w-]+) begin -->.*?<!-- \2 end -->", re.S)  # fmt: skip
#: What makes a table one of measured figures: a rate, a time a step, a
#: speed-up or a wall time (a column headed "wall").
MEASURED = re.compile(r"(?:rides|env-steps|steps)/s|shifts/min|\d\s?(?:µs|ms)\b|\d\s?\u00d7"
                      r"|\|\s*wall\s*\|")  # fmt: skip
#: The marker of a dated record: a table of figures measured once (timings
#: of the machine of the day, runs whose logs are not shipped), kept as the
#: record and not checked against the code. It stands alone on the line just
#: before the table; the paragraph before it says when (a YYYY-MM-DD date)
#: and on which machine (the CPU model and its instruction set, or "machine
#: not recorded").
DATED = "<!-- dated-record (tests/test_docs.py) -->"
MACHINE = re.compile(r"(?:AMD EPYC|Xeon)[^.]*?(?:AVX2|AVX-512)|machine not\s+recorded")


def _tables(page: Path) -> list[tuple[int, str, str]]:
    """(line, the table, the text before it) of every Markdown table of
    ``page`` outside code blocks and generated blocks."""
    text = page.read_text(encoding="utf-8")
    blank = lambda m: "\n" * m.group(0).count("\n")  # noqa: E731  (keeps line numbers)
    lines = [line.strip() for line in GENERATED.sub(blank, FENCE.sub(blank, text)).splitlines()]
    out, i = [], 0
    while i < len(lines) - 1:
        if lines[i].startswith("|") and re.fullmatch(r"\|[\s:|-]+\|", lines[i + 1]):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            out.append((i + 1, "\n".join(lines[i:j]), "\n".join(lines[:i])))
            i = j
        else:
            i += 1
    return out


def test_every_table_of_measured_figures_is_generated_or_a_dated_record():
    dated = 0
    for page in PAGES:
        for line, table, before in _tables(page):
            where = f"{page.relative_to(ROOT)}:{line}"
            paragraphs = [p.strip() for p in re.split(r"\n\s*\n", before) if p.strip()]
            marked = bool(paragraphs) and paragraphs[-1] == DATED
            if not marked:
                assert not MEASURED.search(table), (
                    f"{where}: a table of measured figures is neither generated (a block of "
                    f"tools/readme_figures.py) nor marked {DATED} after a dated caption"
                )
                continue
            dated += 1
            caption = " ".join(paragraphs[-2].split()) if len(paragraphs) > 1 else ""
            assert re.search(r"\b20\d\d-\d\d-\d\d\b", caption), (where, "no date", caption)
            assert MACHINE.search(caption), (where, "no machine", caption)
    assert dated >= 6
