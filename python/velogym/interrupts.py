"""Interruption for the ``velogym`` command line: SIGINT and SIGTERM turned into
:class:`Interrupted` in the main thread (:func:`handle_signals`), blocks that
defer a signal until they end (:func:`critical`), work run in a worker
thread so that the main thread notices a signal within :data:`POLL_S`
(:func:`run_in_worker`, :class:`Worker`, :func:`run_with_timeout`), and the
registry of temporaries that an interruption removes before it exits
(:func:`exit_interrupted`, :func:`exit_now`). :mod:`velogym.output` registers
its temporary files here and re-exports these names, where the commands
reach them."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

__all__ = [
    "POLL_S",
    "Interrupted",
    "Worker",
    "critical",
    "exit_interrupted",
    "exit_now",
    "handle_signals",
    "on_interrupt",
    "remove_temporaries",
    "run_in_worker",
    "run_with_timeout",
]

T = TypeVar("T")

#: How often (s) the main thread wakes up while a worker runs.
POLL_S = 0.05


# ---------------------------------------------------------------------------
# temporaries and signals

_temporaries: set[str] = set()
_lock = threading.RLock()  # re-entrant: a signal may land while it is held


def _register(path: str | os.PathLike[str]) -> None:
    with _lock:
        _temporaries.add(os.fspath(path))


def _forget(path: str | os.PathLike[str]) -> None:
    with _lock:
        _temporaries.discard(os.fspath(path))


def _remove_tree(path: str | os.PathLike[str]) -> None:
    """Remove a temporary file or folder; retried, since a worker thread that
    is being abandoned may still be creating a file in it."""
    path = os.fspath(path)
    for _ in range(5):
        try:
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path)
            else:
                os.unlink(path)
        except FileNotFoundError:
            break
        except OSError:
            continue
        if not os.path.lexists(path):
            break
    _forget(path)


_cleanups: list[Callable[[], None]] = []


@contextlib.contextmanager
def on_interrupt(fn: Callable[[], None]) -> Iterator[None]:
    """Inside the block, :func:`exit_interrupted` calls ``fn()`` before it
    exits (to cancel work running elsewhere, such as Ray tasks)."""
    with _lock:
        _cleanups.append(fn)
    try:
        yield
    finally:
        with _lock:
            _cleanups.remove(fn)


def remove_temporaries() -> None:
    """Remove every registered temporary (on an interruption)."""
    with _lock:
        paths = sorted(_temporaries, key=len, reverse=True)
    for p in paths:
        _remove_tree(p)


class Interrupted(BaseException):
    """Raised in the main thread by SIGINT / SIGTERM inside :func:`handle_signals`."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _SignalState:
    signum: int | None = None  # the first signal received
    critical_depth: int = 0
    deferred: int | None = None


_state = _SignalState()


def _on_signal(signum: int, _frame: Any) -> None:
    if _state.signum is not None:  # already stopping: a second Ctrl-C changes nothing
        return
    if _state.critical_depth:
        if _state.deferred is None:
            _state.deferred = signum
        return
    _state.signum = signum
    raise Interrupted(signum)


@contextlib.contextmanager
def handle_signals(signums: Sequence[int] = (signal.SIGINT, signal.SIGTERM),
                   handler: Callable[[int, Any], None] | None = None) -> Iterator[None]:  # fmt: skip
    """SIGINT / SIGTERM raise :class:`Interrupted` in the main thread inside
    the block, or call ``handler`` when given (a no-op outside the main thread)."""
    previous = {}
    try:
        for s in signums:
            previous[s] = signal.signal(s, handler or _on_signal)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def critical() -> Iterator[None]:
    """A signal inside the block (a few renames) is acted on when it ends."""
    _state.critical_depth += 1
    try:
        yield
    finally:
        _state.critical_depth -= 1
        if not _state.critical_depth and _state.deferred is not None:
            signum, _state.deferred = _state.deferred, None
            if _state.signum is None:
                _state.signum = signum
                raise Interrupted(signum)


class Worker:
    """``fn(*args, **kwargs)`` started in a daemon thread: :meth:`wait` for it
    in short slices (so that the main thread acts on a signal), then
    :meth:`result` returns its value or re-raises its exception."""

    def __init__(self, fn: Callable[..., Any], *args: Any, name: str = "velogym-worker",
                 **kwargs: Any) -> None:  # fmt: skip
        self._box: dict[str, Any] = {}

        def target() -> None:
            try:
                self._box["value"] = fn(*args, **kwargs)
            except BaseException as err:  # re-raised in the caller
                self._box["error"] = err

        self._thread = threading.Thread(target=target, name=name, daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def wait(self, seconds: float = POLL_S) -> bool:
        """Wait up to ``seconds``; whether it has finished."""
        self._thread.join(seconds)
        return not self._thread.is_alive()

    def result(self) -> Any:
        """The function's return value, or its exception re-raised."""
        if "error" in self._box:
            err = self._box.pop("error")
            try:
                raise err
            finally:
                del err
        return self._box.get("value")


def run_in_worker(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` in a daemon thread while the main thread waits
    in short slices, so that a signal is acted on within :data:`POLL_S` even
    when ``fn`` is a long call into the core (which releases the GIL). The
    result is returned and an exception re-raised in the caller's thread."""
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, **kwargs)
    worker = Worker(fn, *args, **kwargs)
    while not worker.wait():
        pass
    return worker.result()


def run_with_timeout(seconds: float, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """:func:`run_in_worker` that gives up after ``seconds``: ``TimeoutError``
    (the thread is left behind, to end with the process)."""
    worker = Worker(fn, *args, **kwargs)
    deadline = time.monotonic() + seconds
    while not worker.wait():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no answer within {seconds:g} s")
    return worker.result()


def exit_interrupted(signum: int) -> None:
    """Remove the temporaries, print one line, exit 128 + signum now (a
    worker thread still in the core ends with the process)."""
    name = signal.Signals(signum).name
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
    try:
        lead = "\r\x1b[K" if sys.stderr.isatty() else ""
        sys.stderr.write(f"{lead}velogym: interrupted by {name}\n")
    except (OSError, ValueError):
        pass
    exit_now(128 + signum)


def exit_now(code: int) -> None:
    """Cancel the work registered with :func:`on_interrupt`, remove the
    temporaries, flush the output and exit with ``code`` at once, leaving
    any worker thread behind (one stuck in a policy, say)."""
    with _lock:
        cleanups = list(_cleanups)
    for fn in cleanups:
        with contextlib.suppress(Exception):
            fn()
    remove_temporaries()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)
