"""The former home of :mod:`velogym.policies.model_files`, which this path names: ``velogym.model_files`` is
that module itself (same object), so every name, patch and pickle works as before."""

import sys

from velogym.policies import model_files as _moved
from velogym.policies.model_files import *  # noqa: F403

sys.modules[__name__] = _moved
