"""Evaluation: running policies on a suite (:mod:`velogym.evaluation.runner`),
stress tests (:mod:`velogym.evaluation.stress`), the statistics
(:mod:`velogym.evaluation.metrics`) and the result files
(:mod:`velogym.evaluation.report`). The suites' data is in :mod:`velogym.suites`.

``velogym.evaluation`` keeps every name the former module ``velogym/evaluation.py`` had.
"""

from velogym.evaluation.basics import CONFIDENCE as CONFIDENCE
from velogym.evaluation.basics import DEFAULT_BATCH as DEFAULT_BATCH
from velogym.evaluation.basics import DEFAULT_VERSION as DEFAULT_VERSION
from velogym.evaluation.basics import OUTPUT_FILES as OUTPUT_FILES
from velogym.evaluation.basics import SUMMARY as SUMMARY
from velogym.evaluation.basics import TRACE_KEYS as TRACE_KEYS
from velogym.evaluation.basics import VERSIONS as VERSIONS
from velogym.evaluation.basics import stat_keys as stat_keys
from velogym.evaluation.results import compute_results as compute_results
from velogym.evaluation.results import episode_rows as episode_rows
from velogym.evaluation.results import pareto_points as pareto_points
from velogym.evaluation.runner import *  # noqa: F403
from velogym.evaluation.runner import ModelOptions as ModelOptions
from velogym.evaluation.runner import PolicySource as PolicySource
from velogym.evaluation.runner import PolicyStepError as PolicyStepError
from velogym.evaluation.runner import __all__  # noqa: F401
from velogym.evaluation.runner import episode_chunk as episode_chunk
from velogym.evaluation.runner import load_policy as load_policy
from velogym.evaluation.runner import prepare as prepare
from velogym.evaluation.runner import progress_enabled as progress_enabled
from velogym.policies.loading import REFERENCES as REFERENCES
