"""Ray for ``velogym evaluate --ray`` and ``velogym stress --ray``: chunks of
rides as Ray tasks, gathered as they finish.

Needs the ``ray`` extra (``pip install 'velogym[ray]'``). The work is split
into chunks that do not depend on each other (a chunk is a slice of the
episodes or rides, each fixed by its own seed and options, so the same ride
gives the same numbers in any chunk, on any node); each chunk is one Ray task
that runs a native batch on its node and returns the per-ride statistics.
The driver merges the chunks in order, so the report is the one the local
run writes, bit for bit.

| what | how |
| --- | --- |
| the runtime | ``ray.init(address)``, given at most :data:`INIT_TIMEOUT_S` (60 s; Ctrl-C and SIGTERM stop the wait at once), with ``--ray ADDRESS`` (``auto``, ``host:port`` of a head node, ``ray://...``); a bare ``--ray`` starts a local runtime on this machine, whose workers run at the driver's priority (``RAY_worker_niceness=0``; Ray's default is nice 15); a runtime already initialized by the caller is reused |
| a task | ``num_cpus=1`` (the chunk's batch runs on one thread, so that Ray's scheduling decides the parallelism); retried up to :data:`MAX_RETRIES` times when its worker or node dies (Ray's ``max_retries``); an error raised by velogym in a chunk (a policy that does not fit, say) is not retried, it is re-raised in the driver as it would be locally |
| progress | a bar over finished chunks (rides or episodes), polled every :data:`POLL_S` |
| Ctrl-C / SIGTERM | the outstanding tasks are cancelled (``ray.cancel(force=True)``) and the caller gets the finished chunks |
| the nodes | every node needs the same velogym installed (the compiled extension does not travel in a ``working_dir``); a policy file is read on the node that runs the chunk, by its absolute path |
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = [
    "INIT_TIMEOUT_S",
    "MAX_RETRIES",
    "ClusterError",
    "connect",
    "map_chunks",
    "portable_spec",
]

#: Retries of a chunk whose worker process or node dies (Ray's ``max_retries``).
MAX_RETRIES = 3
#: Seconds to wait for the head node's port to answer.
CONNECT_TIMEOUT_S = 5.0
#: Seconds between polls of the finished chunks (and of the stop flag).
POLL_S = 0.1
#: Seconds ``ray.init`` may take to connect (or to start a local runtime):
#: Ray itself would retry an address that never answers without end.
INIT_TIMEOUT_S = 60.0


class ClusterError(ValueError):
    """Ray is missing, the cluster cannot be reached, or a chunk failed on it."""


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ClusterError(
            "--ray needs Ray: pip install 'velogym[ray]' (on every node of the cluster)"
        ) from None
    return ray


def connect(address: str | None) -> Any:
    """The ``ray`` module, initialized: connected to ``address``, or a local
    runtime when ``address`` is None; an initialized runtime is reused."""
    from velogym import output

    ray = _ray()
    if ray.is_initialized():
        return ray
    if address:
        _check_reachable(address)
    else:
        # Ray runs workers at nice 15 by default; a runtime started for this run
        # works for it alone, so its workers get the priority the run has.
        os.environ.setdefault("RAY_worker_niceness", "0")
    try:
        # In a worker thread, so that a signal stops the wait (and Ray sets no
        # SIGTERM handler of its own over velogym's: it warns that it does not).
        with _without_warning("ray._private.worker", "SIGTERM handler is not set"):
            output.run_with_timeout(INIT_TIMEOUT_S, ray.init, address=address or None,
                                    include_dashboard=False, log_to_driver=False,
                                    configure_logging=False)  # fmt: skip
    except TimeoutError:
        what = "a local Ray runtime did not start" if not address else (
            f"the Ray cluster at {address} did not answer")  # fmt: skip
        raise ClusterError(f"--ray: {what} within {INIT_TIMEOUT_S:g} s "
                           "(velogym.cluster.INIT_TIMEOUT_S)") from None  # fmt: skip
    except (ConnectionError, RuntimeError, ValueError) as err:
        if not address:
            raise ClusterError(f"--ray: could not start a local Ray runtime: {err}") from None
        raise ClusterError(f"--ray: could not reach the Ray cluster at {address}: {err}"
                           f"{_auth_hint()}") from None  # fmt: skip
    return ray


@contextlib.contextmanager
def _without_warning(logger: str, start: str) -> Iterator[None]:
    """Inside the block, drop the records of ``logger`` whose message starts with ``start``."""

    def keep(record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(start)

    log = logging.getLogger(logger)
    log.addFilter(keep)
    try:
        yield
    finally:
        log.removeFilter(keep)


def _auth_hint() -> str:
    """What to check when a reachable head node refused the connection."""
    token = (
        "its token (`ray get-auth-token` on the head node) in ~/.ray/auth_token or RAY_AUTH_TOKEN"
    )
    if os.environ.get("RAY_AUTH_MODE", "").lower() == "token":
        return (
            f"; with RAY_AUTH_MODE=token, check that this machine has the cluster's token: {token}"
        )
    return f"; a cluster with token authentication needs RAY_AUTH_MODE=token here too, and {token}"


def _check_reachable(address: str) -> None:
    """Fail at once on a ``host:port`` (or ``ray://host:port``) nobody listens on,
    where Ray would retry for minutes."""
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto", "local", ...: Ray resolves those itself
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as err:
        raise ClusterError(f"--ray {address}: no Ray head node answers there ({err}); start one "
                           "with `ray start --head` and give the address it prints") from None  # fmt: skip


def portable_spec(spec: str) -> str:
    """A policy spec that names the same policy on another node or in a
    worker with another working directory: file paths made absolute."""
    path, sep, attr = spec.rpartition(":")
    if sep and path.endswith(".py"):
        return f"{os.path.abspath(path)}:{attr}"
    if spec.endswith((".zip", ".npz", ".py")) and os.path.exists(spec):
        return os.path.abspath(spec)
    return spec


def _original_error(err: BaseException) -> BaseException | None:
    """The velogym error a chunk raised (a ``ValueError``), if that is what ``err`` wraps."""
    cause = getattr(err, "cause", None)
    if isinstance(cause, ValueError):
        return cause
    return None


def map_chunks(
    fn: Callable[..., Any],
    chunks: Sequence[tuple[Any, ...]],
    *,
    on_done: Callable[[int, Any], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    max_retries: int = MAX_RETRIES,
) -> dict[int, Any]:
    """Run ``fn(*chunks[i])`` as Ray tasks (``connect`` first); returns
    ``{i: result}`` of the finished chunks: all of them, unless
    ``should_stop()`` turned true, in which case the outstanding tasks are
    cancelled. ``on_done(i, result)`` is called in the driver as each chunk
    finishes. A chunk that fails for good raises :class:`ClusterError`, or
    the velogym error it raised."""
    from velogym import output

    ray = _ray()
    task = ray.remote(num_cpus=1, max_retries=int(max_retries), retry_exceptions=False)(fn)
    refs = [task.remote(*args) for args in chunks]
    index = {ref: i for i, ref in enumerate(refs)}
    pending = list(refs)
    results: dict[int, Any] = {}

    def cancel() -> None:
        for ref in pending:
            ray.cancel(ref, force=True)

    # An interrupted command exits at once (velogym.output): its tasks go first.
    with output.on_interrupt(cancel):
        try:
            _gather(ray, pending, index, results, on_done, should_stop, max_retries)
        finally:
            cancel()
    return results


def _gather(ray: Any, pending: list[Any], index: dict[Any, int], results: dict[int, Any],
            on_done: Callable[[int, Any], None] | None, should_stop: Callable[[], bool] | None,
            max_retries: int) -> None:  # fmt: skip
    """Collect finished tasks into ``results`` until none is left or ``should_stop()``;
    ``pending`` is updated in place (what is left to cancel)."""
    while pending:
        if should_stop is not None and should_stop():
            break
        ready, rest = ray.wait(pending, num_returns=len(pending), timeout=POLL_S)
        pending[:] = rest
        for ref in ready:
            i = index[ref]
            try:
                results[i] = ray.get(ref)
            except ray.exceptions.RayTaskError as err:
                original = _original_error(err)
                if original is not None:
                    raise original from None
                raise ClusterError(f"chunk {i} failed on the Ray cluster: {err}") from None
            except ray.exceptions.RayError as err:
                raise ClusterError(f"chunk {i} failed on the Ray cluster after "
                                   f"{max_retries} retries: {err}") from None  # fmt: skip
            if on_done is not None:
                on_done(i, results[i])
