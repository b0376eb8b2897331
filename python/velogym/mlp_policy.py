"""The former home of :mod:`velogym.policies.mlp`, which this path names: ``velogym.mlp_policy`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.policies import mlp as _moved
from velogym.policies.mlp import *  # noqa: F403

sys.modules[__name__] = _moved
