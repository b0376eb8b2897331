"""The former home of :mod:`velogym.sim.numpy_ride`, which this path names: ``velogym.numpy_ride`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.sim import numpy_ride as _moved
from velogym.sim.numpy_ride import *  # noqa: F403

sys.modules[__name__] = _moved
