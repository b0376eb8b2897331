"""The command line ``velogym`` (``velogym.cli:main``; ``python -m velogym.cli``).

``velogym.cli`` keeps every name the former module ``velogym/cli.py`` had.
"""

from velogym.cli.commands import EXIT_BAD_INPUT as EXIT_BAD_INPUT
from velogym.cli.commands import EXIT_INTERNAL as EXIT_INTERNAL
from velogym.cli.commands import MAX_BATCH as MAX_BATCH
from velogym.cli.commands import MAX_CURVE_POINTS as MAX_CURVE_POINTS
from velogym.cli.commands import MAX_REPS as MAX_REPS
from velogym.cli.commands import MAX_RIDES as MAX_RIDES
from velogym.cli.commands import MAX_SPEED_RANGE_MPS as MAX_SPEED_RANGE_MPS
from velogym.cli.commands import MAX_WORST as MAX_WORST
from velogym.cli.commands import SEED_LIMIT as SEED_LIMIT
from velogym.cli.commands import STEP_RANGE_MPS as STEP_RANGE_MPS
from velogym.cli.commands import UsageError as UsageError
from velogym.cli.commands import check_int as check_int
from velogym.cli.commands import check_real as check_real
from velogym.cli.commands import cmd_bench as cmd_bench
from velogym.cli.commands import cmd_evaluate as cmd_evaluate
from velogym.cli.commands import cmd_power_curve as cmd_power_curve
from velogym.cli.commands import cmd_reproduce as cmd_reproduce
from velogym.cli.commands import cmd_simulate as cmd_simulate
from velogym.cli.commands import cmd_train as cmd_train
from velogym.cli.commands import curve_speeds as curve_speeds
from velogym.cli.commands import model_option_inputs as model_option_inputs
from velogym.cli.commands import model_options as model_options
from velogym.cli.commands import policy_inputs as policy_inputs
from velogym.cli.commands import power_curves as power_curves
from velogym.cli.commands import run_writing_csv as run_writing_csv
from velogym.cli.commands import scenario_inputs as scenario_inputs
from velogym.cli.commands import summarize as summarize
from velogym.cli.parser import build_parser as build_parser
from velogym.cli.parser import main as main
from velogym.cli.stress_command import cmd_stress as cmd_stress
