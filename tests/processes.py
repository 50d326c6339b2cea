"""Test helper: a blade-sim command (or a script) in a child process, sent a signal once it is ready."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def env() -> dict:
    """The environment of a child that imports this checkout's packages."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def signalled(args, cwd, ready, sig, delay: float = 0.0, timeout: float = 120.0):
    """Run ``python ARGS`` in cwd, wait until ready() is true (or the child ends), then delay s, then send sig;
    (return code, stdout, stderr as text). The child is killed if it outlives the timeout."""
    proc = subprocess.Popen([sys.executable, *map(str, args)], cwd=str(cwd), env=env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + timeout
        while proc.poll() is None and not ready():
            if time.monotonic() > deadline:
                raise AssertionError(f"not ready within {timeout} s: {args}")
            time.sleep(0.02)
        time.sleep(delay)
        if proc.poll() is None:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stdout, stderr
