"""The former home of :mod:`velogym.evaluation.stress`, which this path names: ``velogym.stress`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.evaluation import stress as _moved
from velogym.evaluation.stress import *  # noqa: F403

sys.modules[__name__] = _moved
