"""The package's layout: every former module path still imports with the names it
had, no import cycles among velogym's modules, no module over 600 lines.

``PUBLIC`` was recorded from the modules before the package was grouped
(``envs/``, ``policies/``, ``evaluation/``, ``train/``, ``cli/``, ``sim/``): for each
module, its ``__all__`` and every other name not starting with ``_`` that is
velogym's own (defined in velogym or the core; not a module, not a name imported from
another library).
"""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "velogym"

PUBLIC = {
    "velogym": "CadenceEnv CadenceVectorEnv DEFAULT_MAX_EPISODE_STEPS EPISODE_STAT_KEYS EnvError MAX_EPISODE_STEPS PRESETS RideEnv RideVectorEnv ScenarioError ShiftEnv ShiftVectorEnv StatsError TRACE_COLUMNS VectorEnv __version__ metrics power_curves simulate suites",
    "velogym.agents": "AGENTS SELECTED_AT log_path path",
    "velogym.baselines": "BaselinePolicy ConstantPolicy FuzzyBothPolicy FuzzyForcePolicy FuzzyShiftPolicy POLICIES PidPolicy PolicyError dumps make_policy",
    "velogym.bench": "ACTIONS BenchArgumentError EnvResults MAX_BATCH MAX_RIDES MAX_RUNS MAX_SECONDS NATIVE NUMPY RANDOM_ACTION_STEPS bench_env bench_fuzzy bench_stress bench_stress_ray bench_suite bench_train check_args env_key print_env_table print_table",
    "velogym.cli": "EXIT_BAD_INPUT EXIT_INTERNAL MAX_BATCH MAX_CURVE_POINTS MAX_REPS MAX_RIDES MAX_SPEED_RANGE_MPS MAX_WORST SEED_LIMIT STEP_RANGE_MPS UsageError build_parser check_int check_real cmd_bench cmd_evaluate cmd_power_curve cmd_reproduce cmd_simulate cmd_stress cmd_train curve_speeds main model_option_inputs model_options policy_inputs power_curves run_writing_csv scenario_inputs summarize",
    "velogym.cluster": "CONNECT_TIMEOUT_S ClusterError INIT_TIMEOUT_S MAX_RETRIES POLL_S connect map_chunks portable_spec",
    "velogym.envs": "CadenceEnv RENDER_MODES RideEnv ShiftEnv VelogymEnv build_config check_count check_seed core_spaces dumps flatten_action options_json stats_dict status_line",
    "velogym.evaluation": "CONFIDENCE DEFAULT_BATCH DEFAULT_SUITE EpisodeRun EvaluationError EvaluationResult ModelOptions OUTPUT_FILES PolicyError PolicySource PolicyStepError REFERENCES SUMMARY TASKS TRACE_KEYS compute_results env_id episode_chunk episode_rows evaluate load_policy make_vec_env prepare progress_enabled results_document run_first_episodes stat_keys summary_table write_outputs",
    "velogym.fuzzy": "FORCE_CONTROLLER_FIS FuzzyError FuzzySystem GEAR_SHIFTER_FIS load save thesis_force_controller thesis_gear_shifter",
    "velogym.metrics": "STATISTICS StatsError aggregate iqm normalized_score probability_of_improvement",
    "velogym.mlp_policy": "ACTIVATIONS FORMAT MAX_ARRAYS MAX_ARRAY_BYTES MAX_HEADER_BYTES MAX_LAYERS MAX_WIDTH MlpPolicy MlpPolicyError VERSION actor_layers contents discrete_output export from_model write",
    "velogym.model_files": "LAYOUTS ModelFiles ModelFilesError ModelOptions VECNORMALIZE VELOGYM_META find inputs zoo_env_name",
    "velogym.numpy_ride": "COGS CRANK_M EFFICIENCY FLOAT_INFO G INT_INFO NumpyRideBatch OBS_HIGH OBS_LOW PRESETS WHEEL_M round_half_away",
    "velogym.output": "Interrupted OutputError OutputSet POLL_S STDOUT T TMP_INFIX Worker atomic_folder check_files check_folder critical exit_interrupted exit_now file_mode folder_mode foreign_entries handle_signals is_stdout on_interrupt remove_temporaries run_in_worker run_with_timeout umask",
    "velogym.plots": "check_plot_path power_curve_figure save_atomically save_figure trace_figure",
    "velogym.policies": "ALGORITHMS Actor BASELINES BASELINE_ENV_KWARGS ModelOptions POLICY_ENV_KWARGS PolicyError PolicyLoadError PolicySource PolicyStepError REFERENCES flatten_action known_policies_text load_policy split_policy_env_kwargs",
    "velogym.render": "AHEAD_M BEHIND_M SideView",
    "velogym.report": "ERROR_RANGE_RPM cadence_error_figure example_ride_figure write_csv write_json",
    "velogym.reproduce": "OUTPUT_FILES compute draw report_markdown reproduce",
    "velogym.rllib": "DEFAULT_ENVS_PER_RUNNER DEFAULT_ENV_RUNNERS EPISODE_COUNT EPISODE_RETURN_SUM INSTALL_HINT MAX_ENVS_PER_RUNNER MAX_ENV_RUNNERS PPO_DEFAULTS RLlibError SB3_NAMES SB3_PPO_DEFAULTS TASKS TASK_IDS TYPE_CHECKING VECTORIZE_MODES bench_sampling default_action_mode deterministic_actions ensure_ray export ppo_config ppo_hyperparameters require_rllib resolve_task to_mlp_policy",
    "velogym.sb3": "MAX_EPISODE_STEPS SubEnv VelogymSB3VecEnv build_config check_count check_seed core_spaces flatten_action make_sb3_vec_env options_json stats_dict",
    "velogym.simulation": "dumps power_curves run_writing_csv simulate",
    "velogym.stress": "CONFIDENCE DEFAULT_BATCH DEFAULT_WORST EvaluationError FAILURES ModelOptions OUTPUT_FILES PERCENTILES PolicySource ROLLOUT_CHUNK STOP_GRACE_S StopFlag StressResult StressRun build_report env_id load_policy make_vec_env progress_enabled ride_chunk ride_rows run_first_episodes stat_keys stop_on_signals stress stress_stoppably summary wilson_interval worst_scenario write_outputs",
    "velogym.suites": "EVALUATION_SEED_START SCENARIO_KEYS SEED_RANGE SUITE_KEYS Scenario Suite SuiteError TASKS load load_scenario load_suite_file names parse_scenario write_scenario",
    "velogym.train": "ALGORITHMS BACKENDS DEFAULT_BACKEND DEFAULT_ENVS DEFAULT_EVAL_EVERY INSTALL_HINT LOG_COLUMNS MAX_ENVS MAX_SEED MAX_SEEDS MAX_STEPS PPO_CLASSIC PPO_DEFAULTS SAC_DEFAULTS SelectionRule SweepResult TASKS TrainConfig TrainResult TrainingError VALIDATION_SEEDS Validation bench_training default_action_mode env_id hyperparameters learning_curve model_kwargs parse_set require_sb3 train train_seeds",
    "velogym.train.bench": "BENCH_CANDIDATES DEFAULT_ENVS PPO_CLASSIC bench_sb3 bench_training default_action_mode env_id hyperparameters model_kwargs require_sb3",
    "velogym.train.checkpoints": "BACKENDS CHECKPOINT_FILES CHECKPOINT_FORMAT Checkpoint DEFAULT_PROFILE TrainConfig TrainingError backend_of check_dir checkpoint_dirs checkpoint_name latest_checkpoint read_checkpoint",
    "velogym.train.config": "ACTIVATIONS ALGORITHMS BACKENDS CHECKPOINT_FILES CHECKPOINT_FORMAT DEFAULT_BACKEND DEFAULT_ENVS DEFAULT_EVAL_EVERY DEFAULT_PROFILE DEFAULT_SEED INSTALL_HINT LOG_COLUMNS MAX_ENVS MAX_LAYERS MAX_SEED MAX_STEPS MAX_WIDTH PLOT_EVERY_S PPO_CLASSIC PPO_DEFAULTS SAC_DEFAULTS SEED_STRIDE SUITE TASKS TRAIN_FILES TrainConfig TrainResult TrainingError VALIDATION_SEEDS activation_fn default_action_mode env_id env_seed hyperparameters learning_rate_start model_kwargs parse_set randomization require_sb3 schedule",
    "velogym.train.curves": "atomic_file learning_curve",
    "velogym.train.files": "atomic_file copy_atomic csv_line readable umask write_json",
    "velogym.train.rllib_backend": "Checkpoint ClusterError RLlibTrainer Stop TrainConfig Trainer TrainingError copy_atomic",
    "velogym.train.run": "ALGORITHMS BACKENDS SUITE Stop TASKS TrainConfig TrainResult Trainer TrainingError VALIDATION_SEEDS check_dir finish require_sb3 route_signals train trainer_class write_json",
    "velogym.train.sb3_backend": "Checkpoint DEFAULT_ENVS SB3Trainer Stop Trainer TrainingError checkpoint_dirs copy_atomic env_seed hyperparameters model_kwargs",
    "velogym.train.sbx_backend": "INSTALL_HINT SB3Trainer SBXTrainer TrainingError actor_contents require_sbx sbx_model_kwargs schedule",
    "velogym.train.sweep": "LOG_COLUMNS MAX_SEEDS SUITE SWEEP_FORMAT SelectionRule SweepResult TEST_METRICS TrainConfig TrainingError atomic_file checkpoint_dirs checkpoint_name copy_atomic over_seeds read_log seed_folder summarize_seed summary_table sweep_curves sweep_document train_seed_remote train_seeds write_json",
    "velogym.train.trainer": "CHECKPOINT_FORMAT Checkpoint DEFAULT_EVAL_EVERY DEFAULT_PROFILE DEFAULT_SEED LOG_COLUMNS PLOT_EVERY_S SUITE Stop TrainConfig Trainer TrainingError VALIDATION_SEEDS Validation atomic_file checkpoint_name csv_line default_action_mode env_id learning_curve randomization readable route_signals umask",
    "velogym.train.validation": "SUITE TrainingError VALIDATION_SEEDS Validation",
    "velogym.training": "ALGORITHMS BACKENDS DEFAULT_BACKEND DEFAULT_ENVS DEFAULT_EVAL_EVERY INSTALL_HINT LOG_COLUMNS MAX_ENVS MAX_SEED MAX_SEEDS MAX_STEPS PPO_CLASSIC PPO_DEFAULTS SAC_DEFAULTS SelectionRule SweepResult TASKS TrainConfig TrainResult TrainingError VALIDATION_SEEDS Validation bench_training default_action_mode env_id hyperparameters learning_curve model_kwargs parse_set require_sb3 train train_seeds",
    "velogym.vector": "CadenceVectorEnv RideVectorEnv ShiftVectorEnv VectorEnv build_config check_count check_seed core_spaces flatten_action options_json",
    "velogym.zoo": "ALGORITHMS path",
}

MAX_LINES = 600
#: Modules allowed over MAX_LINES, each with the reason it is not split yet (none now).
OVER_MAX: dict[str, str] = {}


@pytest.mark.parametrize("module", sorted(PUBLIC))
def test_a_former_module_path_imports_with_its_names(module):
    mod = importlib.import_module(module)
    missing = [name for name in PUBLIC[module].split() if not hasattr(mod, name)]
    assert not missing, f"{module} lost {missing}"


def test_a_former_path_is_the_moved_module_itself():
    import velogym.baselines
    import velogym.policies.baselines
    import velogym.sb3

    assert velogym.baselines is velogym.policies.baselines
    assert sys.modules["velogym.sb3"] is sys.modules["velogym.train.sb3"]


def test_the_entry_points_resolve():
    import gymnasium
    import velogym
    from velogym.cli import main

    assert gymnasium.spec("velogym/Ride-v1").entry_point == "velogym.envs:RideEnv"
    assert gymnasium.spec("velogym/Ride-v1").vector_entry_point == "velogym.vector:RideVectorEnv"
    assert importlib.import_module("velogym.envs").RideEnv is velogym.RideEnv
    assert importlib.import_module("velogym.vector").RideVectorEnv is velogym.RideVectorEnv
    assert callable(main)  # [project.scripts] velogym = "velogym.cli:main"
    run = subprocess.run(
        [sys.executable, "-m", "velogym.cli", "--help"], capture_output=True, text=True, check=False
    )
    assert run.returncode == 0 and "usage" in run.stdout


def _modules() -> dict[str, Path]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _top_level_imports(tree: ast.Module):
    """Imports run when the module is imported: the module's body, into ``if`` and
    ``try`` blocks, but not functions, classes or ``if TYPE_CHECKING:``."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, ast.If):
            if not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                todo += node.body + node.orelse
        elif isinstance(node, ast.Try):
            todo += node.body + node.orelse + node.finalbody
            for handler in node.handlers:
                todo += handler.body


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    # the extension velogym._core (its stubs beside it): a module, but no Python source
    compiled = {f"velogym.{p.stem}" for p in PACKAGE.glob("*.pyi")}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in _top_level_imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                assert node.level == 0, f"{name}: relative import"
                base = node.module or ""
                # ``from X import m`` of a submodule m needs X.m (X, its parent, is
                # not an edge, as for every parent); of a name defined in X, X itself.
                subs = [f"{base}.{alias.name}" for alias in node.names]
                targets = [t if t in modules or t in compiled else base for t in subs]
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_cycle_check_sees_a_cycle(tmp_path, monkeypatch):
    pkg = tmp_path / "velogym"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("X = 1\n")
    (pkg / "a.py").write_text("from velogym.sub import b\nfrom velogym import X\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("def f():\n    import velogym.a\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    assert _graph()["velogym.a"] == {"velogym", "velogym.sub.b"}
    assert _graph()["velogym.sub.b"] == set()  # imports in functions are not edges
    (pkg / "sub" / "b.py").write_text("import velogym.a\n")
    with pytest.raises(AssertionError, match="import cycles"):
        test_no_import_cycles()


def test_no_module_over_max_lines():
    lengths = {
        name: len(path.read_text(encoding="utf-8").splitlines())
        for name, path in _modules().items()
    }
    over = {name: n for name, n in lengths.items() if n > MAX_LINES and name not in OVER_MAX}
    assert not over, f"over {MAX_LINES} lines: {over}"
    stale = [name for name in OVER_MAX if lengths.get(name, 0) <= MAX_LINES]
    assert not stale, f"allowed over {MAX_LINES} lines but no longer are: {stale}"
