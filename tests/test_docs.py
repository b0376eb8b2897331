"""The documentation is built and tested like code: the site builds with
warnings as errors (every reference, toctree entry and internal link
resolves), the task pages' tables are the core's, the README stays short and
its links resolve, and every code block is run or checked: Python blocks run
under pytest-markdown-docs (``make test-docs``), shell blocks' ``velogym``
commands parse with the CLI's own parser, TOML and JSON blocks parse; and
every number of the pages' prose is a figure rebuilt from the code (the
phrases below and ``tests/doc_figures/``), a dated record, or no figure."""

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
from doc_figures import FENCE, PLAIN, RECORDS, benchmarks, interfaces, physics, training, unchecked
from velogym import agents
from velogym.cli.parser import build_parser
from velogym.policies.loading import load_policy

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = [README, *sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)]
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


#: A TOML line of a scenario example whose comment states the field's allowed range:
#: ``field = value  # [lo, hi] unit`` (an upper bound that is a number).
RANGE_COMMENT = re.compile(r"^(\w+)\s*=\s*[^#\n]+#\s*([\[(][\w.]+, [-\d.]+[\])](?: [\w/]+)?)",
                           re.MULTILINE)  # fmt: skip


def test_the_ranges_the_scenario_example_states_are_the_ones_the_core_reports():
    """Each range comment of the scenario page's example (``duration_s = 300.0 #
    [control_period_s, 86400] s``) is the range that the error for a value beyond it
    names, on both sides where the lower bound is a number."""
    body = next(b for page, lang, b in blocks("toml") if page == "docs/scenarios.md")
    example = tomllib.loads(body)
    stated = RANGE_COMMENT.findall(body)
    assert {field for field, _ in stated} >= {"duration_s", "initial_speed_mps"}, stated
    for field, text in stated:
        low, high = (part.strip("[](), ") for part in text.split(" ")[0:2])
        beyond = [float(high) * 10 + 1]
        if re.fullmatch(r"-?[\d.]+", low):
            beyond.append(float(low) - 1)
        for value in beyond:
            with pytest.raises(velogym.ScenarioError) as err:
                velogym.simulate({**example, field: value})
            assert f"{field} = " in str(err.value) and text in str(err.value), (field, value, err)


#: How the README's quickstart commands are shortened to run in the tests:
#: fewer stress rides, a tiny training run (512 steps of 4 envs, 32-step rollouts, one
#: epoch, 150-step episodes, a short warm start) and fewer bootstrap resamples; every
#: other argument is the README's (a recipe's options but those).
SHORTEN = {
    "evaluate": ["--reps", "200"],
    "stress": [],
    "train": ["--steps", "512", "--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1",
              "--eval-every", "256", "--warm-start-steps", "256",
              # the recipe's curriculum, shortened as its steps are
              "--profile-from", "256=harsh_riders", "--profile-from", "384=harsh",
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
    assert (tmp_path / "out" / "train" / "ride-v3" / "policy.npz").is_file()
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

    def gentlest(name: str) -> float:  # of the graded pieces between the lead-in and the run-out
        points = sc[name]["course"]["points"]
        grades = [abs(b[1] - a[1]) / (b[0] - a[0]) for a, b in itertools.pairwise(points)]
        return min(g for g in grades[1:-1] if g > 0)

    rows = [
        f"| `flat` | {km('flat')} km flat, calm",
        f"| `rolling-hills` | {km('rolling-hills')} km of rollers at "
        f"{100 * gentlest('rolling-hills'):.0f}-{100 * steepest('rolling-hills'):.0f} %",
        f"| `long-climb` | {km('long-climb')} km at {100 * gentlest('long-climb'):.0f}-"
        f"{100 * steepest('long-climb'):.0f} % in pieces, "
        f"{sc['long-climb']['front_teeth']}-tooth ring",
        f"| `fast-descent` | {km('fast-descent')} km at -{100 * gentlest('fast-descent'):.0f} to "
        f"-{100 * steepest('fast-descent'):.0f} %",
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
    # agent-shift against the fuzzy shifter: the generated suite table's rows (evaluating page)
    rows, ride = {}, {}
    for line in (ROOT / "docs/evaluating.md").read_text(encoding="utf-8").splitlines():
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
    out += _typed_parameters(v1, r1, sim, steps)
    return out


def _typed_parameters(v1: dict, r1: dict, sim: dict, steps: int) -> list[tuple[str, str]]:
    """(page, phrase) of the pages' parameter values and settings beyond the
    core's defaults above: the versions pyproject.toml requires, the physics
    steps and the integration note's bound and candidates, the numpy
    comparator's defaults, agent-ride's training settings, the confidence
    levels, the suite's courses and the goals' factors."""
    from velogym.cluster import MAX_RETRIES
    from velogym.evaluation import CONFIDENCE
    from velogym.evaluation.stress_report import CONFIDENCE as STRESS_CONFIDENCE
    from velogym.policies.loading import BASELINE_ENV_KWARGS
    from velogym.policies.mlp import MlpPolicy
    from velogym.sim.numpy_ride import VERSIONS, NumpyRideBatch

    words = {2: "twice", 3: "three", 5: "five", 10: "ten", 16: "sixteen", 20: "twenty",
             40: "forty"}  # fmt: skip
    versions = sorted(velogym.TASK_VERSIONS)
    config = {v: json.loads(gym.make(f"velogym/Ride-v{v}").unwrapped._core.config_json)
              for v in versions}  # fmt: skip
    out = [
        # the task versions, the latest the current one
        ("docs/tasks/index.md", f"each in {words[len(versions)]} versions ("
         + ", ".join(f"`-v{v}`" for v in versions[:-1]) + f" and `-v{versions[-1]}`, the current;"),
    ]  # fmt: skip
    # the versions pyproject.toml requires
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    lowest = re.fullmatch(r">=(\d+)\.(\d+)", project["requires-python"])
    dependency = {re.match(r"[\w-]+", d)[0]: d for d in project["dependencies"]}
    tomli_below = re.search(r"python_version < '(\d+)\.(\d+)'", dependency["tomli"])
    assert (tomli_below[1], int(tomli_below[2])) == (lowest[1], int(lowest[2]) + 1)  # "only"
    gymnasium = re.search(r">=([\d.]+)", dependency["gymnasium"])[1]
    (ray,) = (d for d in project["optional-dependencies"]["ray"] if d.startswith("ray["))
    ray_minor = re.search(r">=(\d+\.\d+)\.\d+,<", ray)[1]
    # the page's token set-up applies: the pinned Ray is one that turns token authentication on
    ray_page = " ".join((DOCS / "ray.md").read_text(encoding="utf-8").split())
    token_ray = re.search(r"Ray ≥ (\d+)\.(\d+) turns on token authentication", ray_page)
    assert tuple(map(int, ray_minor.split("."))) >= (int(token_ray[1]), int(token_ray[2]))
    out += [(page, f"Python ≥ {lowest[1]}.{lowest[2]} and `make`")
            for page in ("README.md", "docs/getting-started.md")]  # fmt: skip
    out += [
        ("docs/dependencies.md", f"`tomli` (Python {lowest[1]}.{lowest[2]} only)"),
        ("docs/dependencies.md", f"Ray {ray_minor} pins gymnasium {gymnasium}, the lowest "
         "gymnasium velogym supports"),
        ("docs/ray.md", f"adds Ray {ray_minor} with RLlib and Tune"),
        ("docs/ray.md", f"up to {words[MAX_RETRIES]} times (Ray's `max_retries`)"),
    ]  # fmt: skip
    wind = (ROOT / "env-core/src/wind.rs").read_text(encoding="utf-8")
    assert "Xoshiro256PlusPlus::seed_from_u64" in wind
    out.append(("docs/dependencies.md", f"(xoshiro256++): {256 // 8} bytes of state"))
    # the physics steps of the versions, and the integration note's bound and candidates
    sim2 = config[2]["sim"]
    cp, dt1, dt2 = sim["control_period_s"], sim["physics_step_s"], sim2["physics_step_s"]
    fitted_versions = [v for v in versions if config[v]["sim"]["integrator"] == "fitted_rk4"]
    assert sim["integrator"] == "rk4" and fitted_versions == versions[1:]
    assert round(dt2 / dt1) == 2 and dt2 == config[versions[-1]]["sim"]["physics_step_s"]

    def stages(dt: float) -> int:  # RK4 stages per control period
        return round(4 * cp / dt)

    accuracy = (ROOT / "env-core/tests/integration_accuracy.rs").read_text(encoding="utf-8")
    bound = float(re.search(r"candidate <= ([\d.]+) \* v1", accuracy)[1])
    note = (DOCS / "integration.md").read_text(encoding="utf-8")
    table = note[note.index("<!-- integration-candidates begin -->") :
                 note.index("<!-- integration-candidates end -->")]  # fmt: skip
    worst = {}  # (integrator, step): the largest ratio to v1 over the groups
    for kind, step, cells in re.findall(r"^\| (\w+) ([\d.]+) s(?: \(v1\))? \|(.*)\|$", table, re.M):
        worst[kind, float(step)] = max(float(c) for c in cells.split("|")[2::2])
    within = max(s for (k, s), r in worst.items() if k == "fitted_rk4" and r <= bound)
    fails = min(s for (k, s), r in worst.items() if k == "fitted_rk4" and s > within)
    assert worst["fitted_rk4", fails] > bound and worst["fitted_rk4", dt2] <= bound
    orders = {1: "one", 2: "two", 3: "three"}[round(np.log10(worst["rk4", dt2] / bound))]
    callgrind = re.search(r"\| `Ride::advance_many`, 64 rides \(SIMD groups of 8\) \| (\d+) \| "
                          r"(\d+) \| ([\d.]+) \|", note)  # fmt: skip
    assert f"{int(callgrind[2]) / int(callgrind[1]):.2f}" == callgrind[3]
    bench = (ROOT / "env-core/benches/ride.rs").read_text(encoding="utf-8")
    assert f'("advance_many fitted_rk4 {_g(dt2)} s", true, fitted)' in bench
    assert f"physics_step_s: {_g(dt2)}," in bench
    out += [
        ("docs/integration.md", f"within each control period ({_g(cp)} s)"),
        ("docs/integration.md", f"takes classical RK4 at {_g(dt1)} s: {words[round(cp / dt1)]} "
         f"steps, {words[stages(dt1)]} evaluations of the forces, per control period"),
        ("docs/integration.md", f'`integrator = "fitted_rk4"` at {_g(dt2)} s'),
        ("docs/integration.md", f"At a cadence of 90 rpm that is {2 * 2 * np.pi * 90 / 60 * dt1:.2f} "
         f"rad per {_g(dt1)} s step"),
        ("docs/integration.md", f"instead of {callgrind[3]} (callgrind, the dated record below)"),
        ("docs/integration.md", f"`rk4 {_g(dt2)} s` row"),
        ("docs/tasks/v2.md", f"share of one {_g(cp)} s step's quality"),
        ("docs/integration.md", f"Classical RK4 at twice v1's step fails the bound by {orders} "
         "orders of magnitude"),
        ("docs/integration.md", f"Fitted RK4 stays within it up to {_g(within)} s and fails at "
         f"{_g(fails)} s"),
        ("docs/integration.md", f"The step chosen for the v2 tasks is {_g(dt2)} s "
         f"({words[stages(dt2)]} stages per control period, half of v1's): at {_g(within)} s"),
        ("docs/integration.md", f"while at {_g(dt2)} s every physics scenario stays close"),
        ("docs/integration.md", f"Per case, fitted RK4 at {_g(dt2)} s against"),
        ("docs/integration.md", f"Two kinds of case have a ratio above {_g(bound)}"),
        ("docs/integration.md", f'sim={{"physics_step_s": {_g(dt2)}, "integrator": "fitted_rk4"}}'),
        ("docs/integration.md", " and ".join(f"v{v}" for v in fitted_versions)
         + " tasks (#17) register it"),
        ("docs/integration.md", f"and the v1 tasks keep `{sim['integrator']}` at {_g(dt1)} s"),
        ("docs/integration.md", f"`advance_many fitted_rk4 {_g(dt2)} s`"),
        ("docs/benchmarks.md", f"a cheaper integration than {words[stages(dt2)]} RK4 stages per "
         f"{_g(cp)} s, and the fitted step at {_g(within)} s ({words[stages(within)]})"),
        ("docs/tasks/v2.md", f"fitted integrator** at a {_g(dt2)} s step"),
        ("docs/changelog.md", f"the fitted integrator at a {_g(dt2)} s step"),
        ("docs/model.md", f"`s / (τ s + 1)`, τ = {_g(sim['cadence_filter_tau_s'])} s"),
    ]  # fmt: skip
    # the numpy comparator: v2's steps and look-ahead, its defaults the v1 env's
    default = {k: p.default for k, p in inspect.signature(NumpyRideBatch).parameters.items()}
    assert default["max_force_change"] == v1["max_force_change"]
    assert default["max_episode_steps"] == steps
    for key in ("control_period_s", "wind_step_s", "cadence_filter_tau_s"):
        assert default[key] == sim[key], key
    assert (VERSIONS[1].physics_step_s, VERSIONS[2].physics_step_s) == (dt1, dt2)
    out += [
        ("docs/benchmarks.md", f"{words[round(cp / dt2)]} fitted RK4 steps of {_g(dt2)} s"),
        ("docs/benchmarks.md", "the grade {}, {}, {} and {} m ahead".format(
            *map(_g, config[2]["lookahead_m"]))),
        ("docs/benchmarks.md", f"(force change x `max_force_change` {_g(v1['max_force_change'])},"),
        ("docs/benchmarks.md", f"{words[round(cp / dt1)]} RK4 steps of {_g(dt1)} s with the grade "
         "at every stage"),
        ("docs/benchmarks.md", f"the wind held for {_g(sim['wind_step_s'])} s and then exact OU"),
        ("docs/benchmarks.md", f"the {steps}-step limit"),
        ("docs/benchmarks.md", f"`wind_step_s` ({_g(sim['wind_step_s'])} s) between exact OU"),
    ]  # fmt: skip
    # the observation's normalization: its scales of the cadence error and the grade
    raw = gym.make(f"velogym/Ride-v{versions[-1]}")
    normalized = gym.make(f"velogym/Ride-v{versions[-1]}", normalize=True)
    names = raw.unwrapped._core.observation_layout()[0]

    def scale(name: str) -> float:
        i = names.index(name)
        a, b = raw.observation_space, normalized.observation_space
        return float(a.high[i] - a.low[i]) / float(b.high[i] - b.low[i])

    out.append(("docs/tasks/index.md", f"so a 5 rpm cadence error is "
                f"{_g(round(5 / scale('cadence_error_rpm'), 6))} and a 5 % grade "
                f"{_g(round(0.05 / scale('grade'), 6))}"))  # fmt: skip
    # the baselines' force scale, the reachable gear's force share
    thesis_scale = BASELINE_ENV_KWARGS["max_force_change"]
    reachable = (ROOT / "env-core/src/env/reachable.rs").read_text(encoding="utf-8")
    climb = float(re.search(r"pub const CLIMB_FORCE_SHARE: f64 = ([\d.]+);", reachable)[1])
    out += [
        ("docs/tasks/index.md", f"are run with `max_force_change={float(thesis_scale)}`"),
        ("docs/evaluating.md", f"run at the thesis's `max_force_change = {_g(thesis_scale)}`"),
        ("docs/tasks/index.md", f"(at most {100 * climb:.0f} % of full force on the climbs"),
    ]  # fmt: skip
    # v2's degenerate policies, as tests/test_tasks_v2.py rides them
    degenerate = (ROOT / "tests/test_tasks_v2.py").read_text(encoding="utf-8")
    small = re.search(r"for x in \(([\d.]+), ([\d.]+)\):  # small dithers", degenerate)
    large = re.search(r'dither ([\d.]+)"\] = _mean_return\(env_id, best, _dither\(\1\)\)',
                      degenerate)[1]  # fmt: skip
    every, period = re.search(r'shift every ([\d.]+) s"\] = _mean_return\(env_id, best, '
                              r"_shifts\((\d+)\)\)", degenerate).groups()  # fmt: skip
    assert float(every) == int(period) * cp
    out.append(("docs/tasks/v2.md", f"a ±{small[1]} or ±{small[2]} dither to the best baseline "
                f"lowers its return; dithering by ±{large}, shifting up and down alternately and "
                f"shifting every {every} s score below every baseline"))  # fmt: skip
    # agent-ride's five changes: the page's command, which made the shipped policy
    (train,) = (c for page, _, body in blocks("sh") if page == "docs/agents.md"
                for c in _commands(body) if c[:3] == ["train", "--task", "ride"])  # fmt: skip
    kwargs, reward = (json.loads(train[train.index(o) + 1]) for o in ("--env-kwargs", "--reward"))
    shipped = MlpPolicy.load(ROOT / "python/velogym/agents/ride-ppo.npz").env_kwargs
    assert {k: shipped[k] for k in kwargs} == kwargs
    power = training.ride_power_weight()
    assert r1["w_power"] is None  # the task's default, RIDE_POWER_WEIGHT
    change, levels = kwargs["max_force_change"], kwargs["force_levels"]
    step = 2 * change / (levels - 1)
    default_step = 2 * v1["max_force_change"] / (v1["force_levels"] - 1)
    ahead = kwargs["lookahead_m"]
    out += [
        ("docs/agents.md", f"The grade {ahead[0]}-{ahead[-1]} m ahead is in the observation"),
        ("docs/agents.md", f"charges {_g(reward['shift_cost'])} of a step's quality per shift "
         f"instead of {_g(r1['shift_cost'])}. At {_g(r1['shift_cost'])} a shift was almost free"),
        ("docs/agents.md", f"The power weight is {_g(reward['w_power'])} instead of {_g(power)}. "
         f"At {_g(power)} the agent traded"),
        ("docs/agents.md", f"The force may change by up to {_g(change)} a step instead of "
         f"{_g(v1['max_force_change'])}, in {levels} levels (steps of {step:.2f}, "
         f"{words[round(step / default_step)]} the {default_step:.2f} of the default "
         f"{v1['force_levels']} levels over ±{_g(v1['max_force_change'])}). Fuzzy-both may change "
         f"it by {thesis_scale:.1f} a step; at {_g(v1['max_force_change'])} the agent lost"),
    ]  # fmt: skip
    # agent-ride's goal: the selection rule's share of fuzzy-both's shifts, met on the test seeds
    agents = " ".join((DOCS / "agents.md").read_text(encoding="utf-8").split())
    share = int(re.search(r"shift at most (\d+) % as often as fuzzy-both", agents)[1])
    shifts = re.search(r"\| shifts per minute \[CI\] \| ([\d.]+) \[[^|]*\| ([\d.]+) \[", agents)
    assert float(shifts[1]) <= share / 100 * float(shifts[2])
    out.append(("docs/agents.md", f"at least {100 - share} % fewer shifts, no stalls"))
    # the confidence levels of the intervals
    level, stress_level = _g(100 * CONFIDENCE), _g(100 * STRESS_CONFIDENCE)
    out += [
        ("docs/evaluating.md", f"interquartile mean with {level} % stratified-bootstrap"),
        ("docs/evaluating.md", f"on the same episodes, with its {level} % interval"),
        ("docs/training.md", f"a row per seed with the {level} % intervals"),
        ("docs/agents.md", f"with overlapping {level} % intervals"),
        ("docs/stress.md", f"failure rates with {stress_level} % Wilson intervals"),
    ]  # fmt: skip
    # issue 20's goal for the cadence error (tools/readme_figures.py's SUITE_GOALS)
    tool = ast.parse((ROOT / "tools/readme_figures.py").read_text(encoding="utf-8"))
    (goals,) = (ast.literal_eval(n.value) for n in tool.body if isinstance(n, ast.Assign)
                and getattr(n.targets[0], "id", "") == "SUITE_GOALS")  # fmt: skip
    factor = next(g[2] for g in goals if g[1] == "mean_abs_cadence_error_rpm")
    out.append(("docs/training.md", f"the goal of issue 20 ({_g(factor)} times the better "
                "baseline's error)"))  # fmt: skip
    # the GPS climb of the suite, as the core rides it (the GPX track smoothed)
    from velogym import suites

    (hill,) = (s.options for s in suites.load("standard-v1").scenarios
               if s.name == "hohenzollern")  # fmt: skip
    ride = gym.make("velogym/Ride-v1").unwrapped
    ride.reset(seed=0, options=hill)
    length = json.loads(ride._core.scenario_json())["course_length_m"]
    road = ride._core.road_around(0.0, length, 4001)
    steepest = float(np.max(np.abs(np.diff(road[:, 1]) / np.diff(road[:, 0]))))
    out.append(("docs/evaluating.md", f"Hohenzollern Castle, {length / 1000:.1f} km, up to "
                f"{100 * steepest:.0f} % (smoothed over {_g(hill['course']['smoothing_m'])} m;"))  # fmt: skip
    # the numpy comparator's tests: their random courses and their limit
    checks = (ROOT / "tests" / "test_numpy_ride.py").read_text(encoding="utf-8")
    (courses,) = re.findall(r"^def random_courses\(version: int, n: int = (\d+)\)", checks, re.M)
    (limit,) = set(re.findall(r"assert max\(worst.values\(\)\) <= ([\d.e-]+), worst", checks))
    out += [("docs/benchmarks.md", f"and {courses} random courses of the env's own"),
            ("docs/benchmarks.md", f"within the tests' limit of {limit} relative")]  # fmt: skip
    # the thesis's uncontrolled 22/32 run of the integration note, 60 s: its peak cadence
    spin = json.loads((ROOT / "examples" / "thesis_uncontrolled.json").read_text(encoding="utf-8"))
    peak = float(np.max(velogym.simulate({**spin, "duration_s": 60.0})["cadence_rpm"]))
    advance = 2 * peak * 2 * np.pi / 60 * sim["physics_step_s"]  # 2 omega dt at v1's step, rad
    out += [("docs/integration.md", f"spins up to about {round(peak, -2):.0f} rpm, where `2θ` "
             f"advances about {advance:.0f} rad per v1 step"),
            ("docs/integration.md", f"22/32 spin-up to about {round(peak, -2):.0f} rpm")]  # fmt: skip
    # the error integral's band (v3's cadence scale, by its definition) and bound
    bound = gym.make("velogym/Ride-v3", observe_error_integral=True).observation_space.high[-1]
    out.append(("docs/tasks/index.md", f"within ±{_g(config[3]['reward']['cadence_scale_rpm'])} "
                f"rpm and clipped at ±{_g(float(bound))} rpm·s"))  # fmt: skip
    return out + _fine_error_figures() + _ride_v3_sweep_figures()


def _ride_v3_sweep_figures() -> list[tuple[str, str]]:
    """The training page's words on the tenth Ride-v3 sweep (agent-ride-v3 before pid-both-v3's
    start) and the one before it (their record, ``docs/training/sweeps-v3.json``) and the
    recipe's training reward, as the agents page gives it."""
    from velogym.train.recipes import RECIPES

    words = {1: "One", 2: "Two", 3: "Three"}
    sweeps = json.loads(_read("docs/training/sweeps-v3.json"))["sweeps"]
    (tenth,) = (k for k, s in enumerate(sweeps)
                if s["name"].endswith("(agent-ride-v3 before pid-both-v3's start)"))  # fmt: skip
    eighth, before, last = sweeps[tenth - 2], sweeps[tenth - 1], sweeps[tenth]
    costs = [s["sweep"]["reward"]["force_ceiling_cost"] for s in (eighth, before, last)]
    recipe = RECIPES["agent-ride-v3"]
    assert costs[1] == 1.0  # "a whole step's reward"
    assert costs[0] < costs[1] < costs[2] == recipe.reward["force_ceiling_cost"]
    times = [[seed["wall_s_to_reference_error"] for seed in s["summary"]["per_seed"]]
             for s in (before, last)]  # fmt: skip
    fast = sum(t is not None and t <= 180 for t in times[1])  # "within three minutes"
    assert fast == len(times[1]) - 1 and times[1].count(None) == 1  # "the third never did"
    assert times[0].count(None) == 1  # "nor did one seed of the sweep before it"
    return [
        (
            "docs/training.md",
            f"The ninth raises the force-ceiling cost of training from "
            f"{_g(costs[0])} to a whole step's reward",
        ),
        (
            "docs/training.md",
            f"{words[fast]} of the {words[len(times[1])].lower()} seeds of "
            "the tenth sweep below reached fuzzy-both's validation cadence error within "
            "three minutes",
        ),
        ("docs/agents.md", f"'{json.dumps(dict(recipe.reward))}'"),
    ]  # the recipe's reward


def _fine_error_figures() -> list[tuple[str, str]]:
    """The fine error's scale (read back from an observation) and what it does to the
    shipped agent's inputs (its ``VecNormalize`` spreads, in its ``.npz``)."""
    env = gym.make("velogym/Ride-v3", observe_fine_error=True)
    obs, _ = env.reset(seed=3)
    while not 0.05 < abs(obs[-1]) < 0.9:  # where tanh is neither flat nor rounded to 0
        obs, *_ = env.step({"force_change": np.array([0.1], np.float32), "shift": 2})
    error = float(obs[env.unwrapped.observation_names.index("cadence_error_rpm")])
    scale = error / float(np.arctanh(obs[-1]))
    agent = np.load(agents.path("agent-ride-v3"))
    seen = gym.make("velogym/Ride-v3", **load_policy("agent-ride-v3", "ride").env_kwargs)
    index = seen.unwrapped.observation_names.index  # the agent's own layout
    spread = float(np.sqrt(agent["obs_var"][index("cadence_error_rpm")]))
    fine = float(np.tanh(1 / scale) / np.sqrt(agent["obs_var"][index("cadence_error_fine")]))
    assert round(spread / 5) == 5 and 0.7 < fine < 0.82, (
        spread,
        fine,
    )  # "a twenty-fifth", "three quarters"
    lens = f"tanh(error / {_g(round(scale, 6))} rpm)"
    return [("docs/tasks/index.md", f"`cadence_error_fine = {lens}`"),
            ("docs/tasks/index.md", f"about {spread:.0f} rpm for the cadence error"),
            ("docs/training.md", f"fine cadence error instead (`observe_fine_error`, `{lens}`)"),
            ("docs/agents.md", f"the fine cadence error `{lens}`"),
            ("docs/changelog.md", f"`cadence_error_fine = {lens}`")]  # fmt: skip


def _read(path: str) -> str:
    return (ROOT / path).read_text(encoding="utf-8")


def _typed_prose_figures() -> list[tuple[str, str]]:
    """(page, phrase) of the figures of the remaining pages' prose (the
    integration note, the benchmarks, the model and thesis pages, stress,
    evaluating, scenarios, getting started, Ray, dependencies, development)
    that the two lists above leave out: each rebuilt from the code, the
    core's generated tables or a short run; where a page cites a dated
    record, the figures it derives from the record are checked against it."""
    words = {2: "two", 3: "three", 4: "four", 5: "five", 8: "eight", 16: "sixteen",
             100: "a hundred"}  # fmt: skip
    superscript = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
    out: list[tuple[str, str]] = []
    v1 = json.loads(gym.make("velogym/Ride-v1").unwrapped._core.config_json)
    v2 = json.loads(gym.make("velogym/Ride-v2").unwrapped._core.config_json)
    sim, sim2 = v1["sim"], v2["sim"]
    cp, dt1, dt2 = sim["control_period_s"], sim["physics_step_s"], sim2["physics_step_s"]

    # --- docs/integration.md: the reference, the cases, the three sources of error
    error_rs = _read("env-core/src/integration_error.rs")
    ref_dt = float(re.search(r"pub const REFERENCE_STEP_S: f64 = ([\d.e-]+);", error_rs)[1])
    assert "physics_step_s: REFERENCE_STEP_S,\n        ..SimConfig::default()" in error_rs  # rk4
    ten = f"10{str(round(np.log10(ref_dt))).translate(superscript)}"
    out.append(("docs/integration.md", f"**Reference:** classical RK4 at {ten} s, "
                f"{words[round(dt1 / ref_dt)]} times v1's stages"))  # fmt: skip
    runs = re.findall(r'\("thesis uncontrolled (\d+/\d+), (\d+) s", thesis_uncontrolled', error_rs)
    ((ratio_a, secs), (ratio_b, secs_b)) = runs
    assert secs == secs_b
    groups = re.findall(r"episode_cases\((\d+), (\d+)\.\.(\d+)\)\)", error_rs)
    ((va, a0, a1), (vb, b0, b1)) = groups
    steps = int(re.search(r"steps: (\d+),\n\s+action_seed", error_rs)[1])
    out += [
        ("docs/integration.md", f"the thesis's uncontrolled runs in {ratio_a} and {ratio_b} for "
         f"{secs} s"),
        ("docs/integration.md", f"{words[int(a1) - int(a0)]} random Ride-v{va} episodes (seeds "
         f"{a0}-{int(a1) - 1}) and {words[int(b1) - int(b0)]} random Ride-v{vb} episodes (seeds "
         f"{b0}-{int(b1) - 1}; the two versions draw the same ride from the same seed) of up to "
         f"{_g(steps * cp)} s"),
    ]  # fmt: skip
    # the thesis's uncontrolled runs against the reference, as the note measures them
    spin = json.loads(_read("examples/thesis_uncontrolled.json"))

    def error(scenario: dict, dt: float, integrator: str = "rk4") -> float:
        run = velogym.simulate(
            {**scenario, "sim": {"physics_step_s": dt, "integrator": integrator}}
        )
        ref = velogym.simulate({**scenario, "sim": {"physics_step_s": ref_dt}})
        return max(float(np.max(np.abs(run[k] - ref[k])) / np.max(np.abs(ref[k])))
                   for k in ("speed_mps", "cadence_rpm"))  # fmt: skip

    drive = v1["drivetrain"]
    front, rear = (int(x) for x in ratio_a.split("/"))
    cassette = drive["cassette"]
    high = {
        **spin,
        "duration_s": float(secs),
        "drivetrain": {"front_teeth": front, "gear": len(cassette) - cassette.index(rear)},
    }
    low = {**spin, "duration_s": float(secs)}
    assert (
        "{}/{}".format(low["drivetrain"]["front_teeth"], cassette[-low["drivetrain"]["gear"]])
        == ratio_b
    )
    doubling = error(high, 2 * dt1) / error(high, dt1)
    assert round(doubling) == 2, doubling  # first order
    out.append(("docs/integration.md", f"in the thesis's {ratio_a} run the error doubles with the "
                "step"))  # fmt: skip
    # (3): a fourth-order error, times 2**4 at twice the step
    out.append(("docs/integration.md", f"multiplies (3) by up to {words[round((dt2 / dt1) ** 4)]}"))
    # the fitted step at the largest step within the bound, on the 22/32 spin-up: several times v1's
    note = _read("docs/integration.md")
    bound = float(re.search(r"candidate <= ([\d.]+) \* v1",
                            _read("env-core/tests/integration_accuracy.rs"))[1])  # fmt: skip
    candidates = note[note.index("<!-- integration-candidates begin -->") :
                      note.index("<!-- integration-candidates end -->")]  # fmt: skip
    within = max(float(s) for s, cells in re.findall(r"^\| fitted_rk4 ([\d.]+) s \|(.*)\|$",
                                                      candidates, re.M)
                 if max(float(c) for c in cells.split("|")[2::2]) <= bound)  # fmt: skip
    several = error(low, within, "fitted_rk4") / error(low, dt1)
    assert 3 <= several < 10, several
    out.append(("docs/integration.md", f"at {_g(within)} s the fitted error on the {ratio_b} "
                "spin-up is several times v1's on that case"))  # fmt: skip
    # the 22/32 spin-up's half step (v1's step) turns 2θ by almost half a ripple period (π)
    peak = float(np.max(velogym.simulate({**low})["cadence_rpm"]))
    turn = 2 * peak * 2 * np.pi / 60 * (dt2 / 2)
    assert 0.9 * np.pi < turn < np.pi, turn
    out.append(
        ("docs/integration.md", "where `2θ` turns almost half a ripple period per half step")
    )
    # the crank rate over a control period, within the periods without a shift
    hilly = velogym.simulate(str(ROOT / "examples/hilly_ride.toml"))
    c, gear = hilly["cadence_rpm"], hilly["gear"]
    keep = (gear[1:] == gear[:-1]) & (c[:-1] > 0)
    change = float(np.median(np.abs(np.diff(c))[keep] / c[:-1][keep]))
    assert change < 0.01
    out.append(("docs/integration.md", f"the crank rate changes by under a percent over {_g(cp)} s "
                f"(by {100 * change:.1f} % in the median control period of "
                "`examples/hilly_ride.toml`, those with a shift left out)"))  # fmt: skip
    # the cap of the fitted phase and the weights there: (x - sin x) / (2x (1 - cos x)) at π
    lanes = _read("env-core/src/dynamics/lanes.rs")
    assert "const FITTED_PHASE_LIMIT: f64 = std::f64::consts::PI;" in lanes
    x = np.pi
    weight = {0.25: "¼"}[round((x - np.sin(x)) / (2 * x * (1 - np.cos(x))), 12)]
    out.append(("docs/integration.md", "`x` is capped at `π` (a whole ripple period per step, "
                f"weights `{weight}` each)"))  # fmt: skip
    # the per-case table: the cases above the bound, and how small v1's own error is there
    table = note[note.index("<!-- integration-table begin -->") :
                 note.index("<!-- integration-table end -->")]  # fmt: skip
    rows = [(name, max(float(a), float(b)), float(r)) for name, a, b, r in
            re.findall(r"^\| ([^|]+?) \| ([\d.e-]+) \| ([\d.e-]+) \| [^|]+ \| [^|]+ \| ([\d.]+) \|$",
                       table, re.M)]  # fmt: skip
    above = [(name, v1_error) for name, v1_error, r in rows if r > bound]
    assert {n for n, _ in above if not n.startswith("random")} == {
        f"thesis uncontrolled {ratio_b}, {secs} s"
    }  # the spin-up, and random episodes only
    largest = {
        v: max(e for n, e, _ in rows if n.startswith(f"random Ride-v{v} ")) for v in (va, vb)
    }
    small = [(e, e / largest[re.search(r"Ride-v(\d+)", n)[1]]) for n, e in above
             if n.startswith("random")]  # fmt: skip
    # "no start from rest, and at most one profile point crossed, with a grade step under a
    # percent": the_cases_above_the_bound_are_the_spin_up_and_rides_without_a_grade_jump
    # (env-core/tests/integration_accuracy.rs) replays those episodes' actions
    exponent = int(np.ceil(np.log10(max(e for e, _ in small))))
    part = max(n for n in (10, 20, 50, 100) if max(s for _, s in small) <= 1 / n)
    fraction = {10: "a tenth", 20: "a twentieth", 50: "a fiftieth", 100: "a hundredth"}[part]
    out.append(("docs/integration.md", "doubling a fourth-order step multiplies an error below "
                f"10{str(exponent).translate(superscript)}, at most {fraction} of its group's "
                "largest"))  # fmt: skip
    # the dated callgrind record and the figures the note derives from it
    record = re.search(r"\| `Ride::advance_many`, 64 rides \(SIMD groups of 8\) \| (\d+) \| \d+ \|",
                       note)  # fmt: skip
    per_env_step = re.search(r"\| `Batch::step`, 1024 Ride-v1 envs, one thread \| (\d+) \|", note)
    plain = int(re.search(rf"classical RK4 at {_g(dt2)} s costs (\d+) on the first path", note)[1])
    v1_cost = int(record[1])
    n1, n2 = round(cp / dt1), round(cp / dt2)
    per_step = (v1_cost - plain) / (n1 - n2)
    fixed = v1_cost - n1 * per_step
    rest = int(per_env_step[1]) - v1_cost
    assert 0.5 < plain / v1_cost < 0.6  # "even plain RK4 at twice the step is not quite half"
    out.append(("docs/integration.md", f"the per-case rows below for {_g(dt2)} s)"))
    out += [
        ("docs/integration.md", f"classical RK4 at {_g(dt2)} s costs {plain} on the first path: a "
         f"step costs about {round(per_step, -1):.0f} instructions per ride, and about "
         f"{round(fixed, -2):.0f} per control period do not depend on the step"),
        ("docs/integration.md", f"infos: about {round(rest, -2):.0f} instructions per env-step in "
         "`Batch::step`)"),
    ]  # fmt: skip
    out += _prose_benchmarks(v2)
    out += _prose_pages(v1)
    return out


def _prose_benchmarks(v2: dict) -> list[tuple[str, str]]:
    """The benchmarks page's prose: what the harnesses run, the sizes the
    page names (info dicts, lane states), and the dated instruction counts'
    derived figures against the counts."""
    from velogym import bench as bench_module
    from velogym.bench import RANDOM_ACTION_STEPS, bench_env

    page = "docs/benchmarks.md"
    words = {1: "one", 2: "two", 4: "four", 8: "eight"}
    text = " ".join(_read(page).split())
    sizes = inspect.signature(bench_env).parameters["sizes"].default
    out = [(page, "at N = {} and {}, one `gym.make` env".format(*sizes))]
    # the info dicts: one env's numbers, the vector env's arrays (each with its mask)
    env = gym.make("velogym/Ride-v1", action_mode="box")
    env.reset(seed=0)
    info = env.step(np.zeros(2, np.float32))[4]
    numbers = [k for k, v in info.items() if isinstance(v, (int, float))]
    assert set(info) - set(numbers) == {"end_reason"}
    vec = gym.make_vec("velogym/Ride-v1", num_envs=2, action_mode="box")
    vec.reset(seed=0)
    infos = vec.step(np.zeros((2, 2), np.float32))[4]
    arrays = [k for k, v in infos.items() if k.lstrip("_") != "end_reason"]
    assert infos["end_reason"].dtype == object and len(arrays) == 2 * len(numbers)
    vec.close()
    out.append((page, f"for one env a dict of {len(numbers)} numbers, for a vector env "
                f"{len(arrays)} arrays (each key and its `_key` mask) and an object array of "
                "end reasons"))  # fmt: skip
    # the callgrind harness, and the dated counts' derived figures
    harness = _read("env-core/examples/step_instructions.rs")
    envs = int(re.search(r"const ENVS: usize = (\d+);", harness)[1])
    threads = int(re.search(r"Batch::new\(config, ENVS, (\d+),", harness)[1])
    lo, hi = map(int, re.search(r"for k in (\d+) (\d+); do valgrind", harness).groups())
    out += [
        (page, f"steps {envs} Ride envs on {words[threads]} thread with uniform random Box actions"),
        (page, f"the difference between {hi} and {lo} steps, over the "
         + f"{(hi - lo) * envs:,}".replace(",", " ") + " env-steps between them"),
    ]  # fmt: skip
    counts = re.search(r"took (\d+) instructions in Ride-v1 and (\d+) in Ride-v2 \(([\d.]+)\): "
                       r"the integration (\d+) and (\d+) \(([\d.]+);", text)  # fmt: skip
    a, b, ratio, ia, ib, ratio_i = counts.groups()
    assert (f"{int(b) / int(a):.2f}", f"{int(ib) / int(ia):.2f}") == (ratio, ratio_i)
    out.append((page, f"shift history and costs, {int(a) - int(ia)} and {int(b) - int(ib)}. So"))
    out.append((page, f"instead of {words[len(v2['lookahead_m'])]} binary searches"))
    # a lane group's state (LaneStates of LANES lanes, f64 fields) and its work integrals
    lanes = _read("env-core/src/dynamics/lanes.rs")
    state = re.search(r"pub\(crate\) struct LaneStates<const L: usize> \{(.*?)\}", lanes, re.S)[1]
    fields = re.findall(r"(\w+): \[f64; L\],", state)
    n_lanes = int(re.search(r"pub const LANES: usize = (\d+);", _read("env-core/src/sim.rs"))[1])
    work = [f for f in fields if f.endswith("_j")]
    out += [
        (page, f"one copy of its {len(fields) * n_lanes * 8}-byte state a step, not four"),
        (page, f"the {words[len(work)]} work integrals"),
        (page, f"The rides go {words[n_lanes]} at a time through one structure-of-arrays RK4 loop"),
    ]  # fmt: skip
    # the wind's normal draws per update (gust, drift), shared with the dependencies page
    wind = _read("env-core/src/wind.rs")
    update = re.search(r"fn advance_by\(&mut self, step: &WindStep\) \{(.*?)\n    \}", wind, re.S)
    draws = update[1].count(".step(&mut self.rng,")
    out += [
        (page, f"with {words[draws]} normal draws per update from xoshiro256++"),
        ("docs/dependencies.md", f"for the {words[draws]} draws per wind step of every ride"),
    ]  # fmt: skip
    # the branch-free cosine against libm's: the core's tests bound it by 1 unit of 2^-53
    trig = _read("env-core/src/trig.rs")
    assert "/ f64::EPSILON * 2.0" in trig  # |cos - libm| in units of 2^-53
    assert trig.count('assert!(err <= 1.0, "{err} ulp at {x}");') >= 2
    out.append((page, "vectorizes and is within 2^-53 of libm's"))
    # the numpy comparator: its timed actions, and its tests' steps
    bench = inspect.getsource(bench_module)
    assert "np.random.default_rng(0).uniform(-1.0, 1.0, (RANDOM_ACTION_STEPS," in bench
    out.append((page, f"zeros, or {RANDOM_ACTION_STEPS} steps of uniform random Box actions drawn before "
                "the timing from `numpy.random.default_rng(0)`"))  # fmt: skip
    assert "replay_options(" in bench and ".reset(seed=0)" in bench
    out.append((page, "builds it from the native env's replay options after `reset(seed=0)`"))
    batch = _read("env-core/src/batch/mod.rs")
    chunks = int(re.search(r"let per = \(num_envs / \((\d+) \* pool\.current_num_threads\(\)",
                           batch)[1])  # fmt: skip
    out.append((page, f"{words[chunks].title()} chunks per thread, rather than four"))
    checks = _read("tests/test_numpy_ride.py")
    (bit,) = re.findall(r'actions_for\("random", len\(FIXED\), (\d+)\)\n\s+worst, _ = ride_both\('
                        r"FIXED, actions, cos=core_cos", checks)  # fmt: skip
    out.append((page, f"bit-identical over {bit} steps of random actions on the fixed scenarios"))
    return out


def _prose_pages(v1: dict) -> list[tuple[str, str]]:
    """The prose of the model, thesis, stress, evaluating, scenarios, getting
    started, Ray, dependencies and development pages: the thesis's figures
    the model page quotes, the reproduction's set-up, exit codes, the
    suite's seeds and bands, the scenario defaults, the demo's runs, and the
    settings of the cluster, the tests and the benchmarks."""
    import signal

    from velogym import suites
    from velogym.cli.commands import EXIT_BAD_INPUT
    from velogym.evaluation.metrics import normalized_score
    from velogym.evaluation.stress import STOP_GRACE_S
    from velogym.sim.reproduce import compute
    from velogym.sim.simulation import power_curves

    words = {1: "one", 2: "two", 5: "five"}
    sim = v1["sim"]
    # --- the model: the thesis's power figures (the reproduction's), the wind's hold
    computed = compute()
    thesis = {c["quantity"]: int(re.search(r"\d+", c["thesis"])[0]) for c in computed["checks"]
              if c["figure"] == "4-3"}  # fmt: skip
    assert thesis["roadster at 10 m/s"] == 450 and thesis["roadster at 5 m/s"] == 100  # the model
    out = [  # page's "against 450 W" and "100 W at 5 m/s needs C_r" (checked above)
        ("docs/model.md", f"(thesis: about {thesis['sports at 10 m/s']} W, just under "
         f"{thesis['sports at 15 m/s']} W)"),
        ("docs/model.md", f"(thesis: just over {thesis['racing at 10 m/s']} W, about "
         f"{thesis['racing at 15 m/s']} W)"),
        ("docs/model.md", f"against the thesis's \"just under {thesis['roadster at 5 m/s']} W\""),
    ]  # fmt: skip
    held = sim["wind_step_s"] / sim["physics_step_s"]
    assert abs(held - round(held)) < 1e-9
    out.append(("docs/model.md", f"({_g(sim['wind_step_s'])} s by default, a whole number of "
                "physics steps)"))  # fmt: skip
    cassette = v1["drivetrain"]["cassette"]
    rear = {g: int(velogym.simulate({"drivetrain": {"gear": g}})["rear_teeth"][0])
            for g in range(1, len(cassette) + 1)}  # fmt: skip
    (largest,) = (g for g, teeth in rear.items() if teeth == max(cassette))
    assert rear[len(cassette)] == min(cassette)  # "up" is a harder gear
    out += [
        ("docs/model.md", f"Gear {largest} is the largest cog (easiest)"),
        ("docs/model.md", f"![Resistive power against speed for the {words[len(power_curves()[1])]} "
         "bike presets"),
    ]  # fmt: skip
    uncontrolled = json.loads(_read("examples/thesis_uncontrolled.json"))["drivetrain"]
    out.append(("docs/scenarios.md", f"(here the thesis's uncontrolled {uncontrolled['front_teeth']}/"
                f"{cassette[-uncontrolled['gear']]} run"))  # fmt: skip
    # --- the thesis page: the start, the shift test's cadence against the set point
    rust = _read("env-core/src/reproduce.rs")
    initial = float(re.search(r"fn fuzzy_force\(\) -> ForceCommand \{.*?initial_fraction: ([\d.]+),",
                              rust, re.S)[1])  # fmt: skip
    assert velogym.simulate({})["speed_mps"][0] == 0.0  # a scenario starts at rest by default
    out.append(("docs/thesis.md", f"Rides start at rest with force fraction {_g(initial)}, so"))
    (watched,) = (f for f in computed["figures"] if f["id"] == "fig4-12")
    panel = watched["panels"][0]
    t, cadence = (np.array(panel["series"][0][k]) for k in ("x", "y"))
    above = cadence > panel["set_point"]
    crossings = np.nonzero(np.diff(above.astype(int)))[0]
    first_up, last_down = crossings[0], crossings[-1]
    assert (
        not above[: first_up + 1].any() and above[first_up + 1] and not above[last_down + 1 :].any()
    )
    out.append(("docs/thesis.md", f"it passes {_g(panel['set_point'])} rpm as the ramp begins (at "
                f"{t[first_up + 1]:.1f} s), stays above it into the climb and falls below it for "
                f"good at {t[last_down + 1]:.1f} s"))  # fmt: skip
    # --- stress: the exit codes of a stop (128 + the signal), the stop's grace, the v2 table,
    # the paired interval's level (Newcombe's, on stress_report's Wilson intervals)
    from velogym.evaluation.stress_report import CONFIDENCE as STRESS_CONFIDENCE

    commands = _read("python/velogym/cli/commands.py")
    assert "return 128 + int(signum)" in commands
    stress_command = _read("python/velogym/cli/stress_command.py")
    assert stress_command.count("return 128 + int(flag.signum)") == 2  # in --policy, --compare
    assert STOP_GRACE_S < 1
    v2_page = " ".join(_read("docs/tasks/v2.md").split())
    v2_rides = re.search(r"`velogym stress --task ride --task-version 2 --profile harsh --rides "
                         r"(\d+)`", v2_page)[1]  # fmt: skip
    out += [
        ("docs/stress.md", "SIGTERM stops within a second"),
        ("docs/stress.md", f"marked `\"partial\": true` (exit {128 + signal.SIGINT} / "
         f"{128 + signal.SIGTERM})"),
        ("docs/stress.md", f"the table of Ride-v2's controllers on {v2_rides} harsh rides"),
        ("docs/stress.md", f"the comparisons finished before it (exit {128 + signal.SIGINT} / "
         f"{128 + signal.SIGTERM})"),
        ("docs/stress.md", f"the difference of the two rates with its {_g(100 * STRESS_CONFIDENCE)} "
         "% interval for paired"),
        ("docs/ray.md", f"report of the batches that finished from ride 0 (exit "
         f"{128 + signal.SIGINT})"),
    ]  # fmt: skip
    # --- evaluating: the suite's seeds, the metrics' band, the score, the exit status, the tasks
    suite = suites.load("standard-v1")
    seeds = [seed for s in suite.scenarios for seed in s.seeds]
    episode_stats = _read("env-core/src/env/episode_stats.rs")
    within = float(re.search(r"pub const WITHIN_RPM: f64 = ([\d.]+);", episode_stats)[1])
    low, high = (float(normalized_score(x, 3.0, 7.0)) for x in (3.0, 7.0))
    out += [
        ("docs/evaluating.md", f"their reset seeds lie in [2^{min(seeds).bit_length() - 1}, "
         f"2^{max(seeds).bit_length()})"),
        ("docs/evaluating.md", f"share within ±{_g(within)} rpm, shifts per minute"),
        ("docs/evaluating.md", f"a normalized score ({_g(low)} = `constant`, {_g(high)} = the "
         "task's reference"),
        ("docs/evaluating.md", f"wrong shape is refused naming the policy and the step (exit "
         f"status {EXIT_BAD_INPUT})"),
        ("docs/evaluating.md", f"are missing are refused with exit status {EXIT_BAD_INPUT}"),
    ]  # fmt: skip
    for s in suite.scenarios:
        tasks = [task for task in suites.TASKS if s in suite.for_task(task)]
        named = "all" if len(tasks) == len(suites.TASKS) else ", ".join(t.title() for t in tasks)
        row = re.search(rf"^\| `{re.escape(s.name)}` \|.*\| ([^|]+) \|$",
                        _read("docs/evaluating.md"), re.M)  # fmt: skip
        assert row and row[1] == named, (s.name, row and row[1], named)
    # --- scenarios: the defaults of an empty scenario
    default = velogym.simulate({})
    bikes = ["roadster", "sports", "racing", "commuting_hpv", "ultimate_hpv"]
    (preset,) = (b for b in bikes if all(
        np.array_equal(default[k], velogym.simulate({"bike": {"preset": b}})[k]) for k in default))  # fmt: skip
    assert not default["grade"].any() and not default["wind_mps"].any()  # flat, calm
    assert (default["force_fraction"] == 1.0).all()  # the pedal force is the rider's weight
    out.append(("docs/scenarios.md", f"({preset} preset, {int(default['front_teeth'][0])}/"
                f"{int(default['rear_teeth'][0])}, flat, calm, force = rider weight, "
                f"{_g(default['t_s'][-1])} s)"))  # fmt: skip
    # --- getting started: the example ride, the presets, the demo's stress run
    hilly = tomllib.loads(_read("examples/hilly_ride.toml"))
    minutes = _g(hilly["duration_s"] / 60)
    _, curves = power_curves()
    makefile = _read("Makefile")
    demo = re.search(
        r"velogym stress --task ride --policy fuzzy-both --rides (\d+) --out", makefile
    )
    stress = build_parser().parse_args(["stress", "--task", "ride", "--policy", "fuzzy-both",
                                        "--rides", demo[1]])  # fmt: skip
    out += [
        ("docs/getting-started.md", f"![A {minutes}-minute ride over rolling hills"),
        ("docs/getting-started.md", f"a {minutes}-minute ride over rolling hills with a gusty "
         "headwind, ridden by the thesis's two fuzzy controllers"),
        ("docs/getting-started.md", f"speed for the {words[len(curves)]} bike presets"),
        ("docs/getting-started.md", f"`velogym stress --task ride --policy fuzzy-both --rides "
         f"{stress.rides}`: fuzzy-both on {stress.rides} rides from the {stress.profile} "
         f"distributions; failure rates, percentiles and the {words[stress.worst]} worst rides"),
    ]  # fmt: skip
    # --- Ray: the workers' priority, the two-host script's addresses
    cluster = _read("python/velogym/cluster.py")
    nice = re.search(r"# Ray runs workers at nice (\d+) by default", cluster)[1]
    ours = re.search(r'os\.environ\.setdefault\("RAY_worker_niceness", "(\d+)"\)', cluster)[1]
    netns = _read("tools/netns_cluster.sh")
    head = re.search(r"^HEAD=([\d.]+)$", netns, re.M)[1]
    second = re.search(r"ip -n h2 addr add ([\d.]+)/", netns)[1]
    out += [
        ("docs/ray.md", f"Ray runs its workers at nice {nice} by default"),
        ("docs/ray.md", f"(velogym sets `RAY_worker_niceness={ours}` for it)"),
        ("docs/ray.md", f"(network namespaces {head} and {second} joined by a veth pair"),
    ]  # fmt: skip
    # --- development: the gymnasium the tests run on, the Ray tests' CPUs, the benches, workers
    project = tomllib.loads(_read("pyproject.toml"))["project"]
    (gymnasium,) = (re.search(r">=([\d.]+)", d)[1] for d in project["dependencies"]
                    if d.startswith("gymnasium"))  # fmt: skip
    cpus = int(re.search(r'"--num-cpus=(\d+)"', _read("tests/test_ray.py"))[1])
    benches = re.findall(r'\[\[bench\]\]\nname = "(\w+)"', _read("env-core/Cargo.toml"))
    (workers,) = set(re.findall(r"-m pytest -q .*?-n (\d+)", makefile))
    out += [
        ("docs/development.md", f"so on gymnasium {gymnasium} (Ray's pin, the lowest velogym "
         "declares)"),
        ("docs/development.md", f"(loopback, {words[cpus]} CPUs)"),
        ("docs/development.md", "runs the criterion benchmarks ("
         + ", ".join(f"`{b}`" for b in sorted(benches, key=["fuzzy", "ride", "env"].index)) + ")"),
        ("docs/development.md", f"pytest runs in {words[int(workers)]} workers (pytest-xdist)"),
    ]  # fmt: skip
    return out


def _checked_phrases() -> list[tuple[str, str]]:
    """(page, phrase) of every figure of the pages' prose that a test rebuilds."""
    out = [*_typed_figures(), *_typed_prose_figures()]
    for group in (benchmarks, interfaces, physics, training):
        out += group.phrases()
    return out


@pytest.fixture(scope="module")
def checked_phrases():
    return _checked_phrases()


def test_the_typed_figures_of_the_pages_are_the_codes(checked_phrases):
    for page, phrase in checked_phrases:
        text = " ".join((ROOT / page).read_text(encoding="utf-8").translate(PLAIN).split())
        assert " ".join(phrase.split()) in text, (page, phrase)


def test_every_number_of_the_prose_is_a_checked_figure_a_dated_record_or_no_figure(
    checked_phrases,
):
    by_page: dict[str, list[str]] = {}
    for page, phrase in checked_phrases:
        by_page.setdefault(page, []).append(phrase)
    missing = []
    for page in PAGES:
        name = str(page.relative_to(ROOT))
        if name not in RECORDS:
            missing += [f"{name}: {number}" for number in unchecked(page, by_page.get(name, []))]
    assert not missing, f"{len(missing)} numbers no test checks:\n" + "\n".join(missing)


def test_the_error_messages_the_pages_quote_are_the_codes(tmp_path):
    """The scenario page's and the guarantees' example messages are what the
    core says for the value they quote, and the guarantees' exponent forms
    are how it prints those values."""
    message = re.compile(r"`(?:(\w+\.toml): )?((\w+)\.(\w+) = ([\d.]+) is outside the allowed "
                         r"range [^`]*)`")  # fmt: skip
    for page in ("docs/scenarios.md", "docs/guarantees.md"):
        text = " ".join((ROOT / page).read_text(encoding="utf-8").split())
        found = message.search(text)
        assert found, page
        file, quoted, section, field, value = found.groups()
        source: object = {section: {field: float(value)}}
        if file:  # a file's message starts with its path
            (tmp_path / file).write_text(f"[{section}]\n{field} = {value}\n", encoding="utf-8")
            source = str(tmp_path / file)
        with pytest.raises(velogym.ScenarioError) as raised:
            velogym.simulate(source)
        assert str(raised.value) == f"{tmp_path / file if file else '<scenario>'}: {quoted}", page
    guarantees = " ".join((DOCS / "guarantees.md").read_text(encoding="utf-8").split())
    forms = re.search(r"is printed in exponent form \(`([^`]+)`, `([^`]+)`\)", guarantees)
    assert forms, "guarantees: the exponent forms"
    for form in forms.groups():
        with pytest.raises(velogym.ScenarioError, match=rf"rider\.mass_kg = {re.escape(form)} is"):
            velogym.simulate({"rider": {"mass_kg": float(form)}})
    with pytest.raises(velogym.ScenarioError, match=r"rider\.mass_kg = 1000000 is"):  # whole
        velogym.simulate({"rider": {"mass_kg": 1e6}})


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


def test_the_prose_scanner_finds_figures_and_skips_what_is_not_one(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "A ride of 42 s, checked at 7 rpm.\n\n"
        "Code `n = 5`, a block\n\n```python\nx = 6\n```\n\n| a table | 8 |\n| --- | --- |\n\n"
        "<!-- block:begin (tools/readme_figures.py) -->\n9 rides\n<!-- block:end -->\n\n"
        "Measured on 2026-12-24 on an AMD EPYC with AVX-512: 11 rides/s.\n\n"
        "Ride-v3, issue 20, #22, thesis 4.1, eq. 3.2, Figure 4-3, commit 0ca2f3d, (1).\n\n"
        "1. a numbered item\n",
        encoding="utf-8",
    )
    found = unchecked(page, ["checked at 7 rpm"])
    assert [f.split()[0] for f in found] == ["'42'"], found
