"""The former home of :mod:`velogym.envs.vector`, which this path names: ``velogym.vector`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.envs import vector as _moved
from velogym.envs.vector import *  # noqa: F403

sys.modules[__name__] = _moved
