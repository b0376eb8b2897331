"""The former home of :mod:`velogym.evaluation.metrics`, which this path names: ``velogym.metrics`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.evaluation import metrics as _moved
from velogym.evaluation.metrics import *  # noqa: F403

sys.modules[__name__] = _moved
