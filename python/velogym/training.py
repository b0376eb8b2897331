"""The former home of ``velogym train``'s code, now the package
:mod:`velogym.train`; its public names are importable from here as before."""

from velogym.train import *  # noqa: F403
from velogym.train import __all__  # noqa: F401
