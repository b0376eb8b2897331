import os
import sys
from pathlib import Path

# Make the tests' helper modules (reference implementations) importable.
sys.path.insert(0, str(Path(__file__).parent))

import pytest

# One intra-op thread for PyTorch (read when torch is first imported; the CLI
# subprocesses inherit it): the tests' networks are tiny, and more threads only
# contend. On the busy 2-core machine one call of a 64x64 MLP on 64
# observations took 13 ms with two threads, 0.5 ms with one.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def ray_runtime():
    """One real local Ray runtime for the session's Ray tests: loopback only,
    two CPUs, a small object store; skipped without the ``ray`` extra."""
    ray = pytest.importorskip("ray")
    # Workers at the tests' priority, not Ray's default nice 15 (starved on a busy machine).
    os.environ.setdefault("RAY_worker_niceness", "0")
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 object_store_memory=256 * 1024**2, _node_ip_address="127.0.0.1")  # fmt: skip
    yield ray
    ray.shutdown()


#: The files whose tests share the session's Ray runtime (or start Ray themselves).
RAY_FILES = {"test_ray.py", "test_rllib.py"}


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``make test-python`` runs ``-n 2 --dist loadgroup``), every
    test on the session's Ray runtime runs in one worker: one runtime, not one a worker."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if "ray_runtime" in getattr(item, "fixturenames", ()) or item.path.name in RAY_FILES:
            item.add_marker(pytest.mark.xdist_group("ray"))
