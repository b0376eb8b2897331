"""The former home of :mod:`velogym.evaluation.report`, which this path names: ``velogym.report`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.evaluation import report as _moved
from velogym.evaluation.report import *  # noqa: F403

sys.modules[__name__] = _moved
