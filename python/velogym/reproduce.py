"""The former home of :mod:`velogym.sim.reproduce`, which this path names: ``velogym.reproduce`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import reproduce as _moved
from velogym.sim.reproduce import *  # noqa: F403

sys.modules[__name__] = _moved
