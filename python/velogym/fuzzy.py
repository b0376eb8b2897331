"""The former home of :mod:`velogym.sim.fuzzy`, which this path names: ``velogym.fuzzy`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import fuzzy as _moved
from velogym.sim.fuzzy import *  # noqa: F403

sys.modules[__name__] = _moved
