"""The former home of :mod:`velogym.sim.render`, which this path names: ``velogym.render`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import render as _moved
from velogym.sim.render import *  # noqa: F403

sys.modules[__name__] = _moved
