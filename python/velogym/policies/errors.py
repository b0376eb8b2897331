"""The errors of loading and running a policy, and how they are told."""

from __future__ import annotations

import threading
from typing import Any

from gymnasium import spaces


class PolicyError(ValueError):
    """A policy that cannot be loaded or misbehaves (a ``ValueError``)."""


class PolicyLoadError(PolicyError):
    """A policy that cannot be loaded, or does not fit the task's spaces."""


class PolicyStepError(PolicyError):
    """A policy that raised or returned an invalid action during a rollout."""


def _user_code_error(err: BaseException) -> bool:
    """Whether ``err``, raised inside a user's code, is that code's failure
    (any exception, ``SystemExit`` included) rather than a stop of this
    process (a Ctrl-C arriving in the main thread)."""
    from velogym import output

    if isinstance(err, output.Interrupted):
        return False
    return not (
        isinstance(err, KeyboardInterrupt) and threading.current_thread() is threading.main_thread()
    )


def _space_text(space: Any) -> str:
    if isinstance(space, spaces.Box):
        return f"Box(shape={space.shape})"
    return str(space)
