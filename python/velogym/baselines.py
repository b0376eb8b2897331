"""The former home of :mod:`velogym.policies.baselines`, which this path names: ``velogym.baselines`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.policies import baselines as _moved
from velogym.policies.baselines import *  # noqa: F403

sys.modules[__name__] = _moved
