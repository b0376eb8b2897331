"""The former home of :mod:`velogym.sim.plots`, which this path names: ``velogym.plots`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import plots as _moved
from velogym.sim.plots import *  # noqa: F403

sys.modules[__name__] = _moved
