import os
import sys
from pathlib import Path

# Make the tests' helper modules (reference implementations) importable.
sys.path.insert(0, str(Path(__file__).parent))

import pytest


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
