"""The former home of :mod:`velogym.train.sb3`, which this path names: ``velogym.sb3`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.train import sb3 as _moved
from velogym.train.sb3 import *  # noqa: F403

sys.modules[__name__] = _moved
