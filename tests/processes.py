"""A velogym command run as a user runs it, interrupted at a chosen moment."""

import signal
import subprocess
import sys
import time
from pathlib import Path


def interrupt_when(args: list[str], ready: Path, *, within_s: float = 60.0,
                   signum: int = signal.SIGINT) -> tuple[int, str]:  # fmt: skip
    """Run ``velogym ARGS`` in a subprocess, send ``signum`` once ``ready``
    exists, and return its exit status and stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "velogym.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + within_s
        while not ready.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"{ready} did not appear within {within_s} s"
            time.sleep(0.05)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err
