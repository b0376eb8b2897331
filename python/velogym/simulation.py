"""The former home of :mod:`velogym.sim.simulation`, which this path names: ``velogym.simulation`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import simulation as _moved
from velogym.sim.simulation import *  # noqa: F403

sys.modules[__name__] = _moved
