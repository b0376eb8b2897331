"""The former home of :mod:`velogym.train.rllib`, which this path names: ``velogym.rllib`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.train import rllib as _moved
from velogym.train.rllib import *  # noqa: F403

sys.modules[__name__] = _moved
