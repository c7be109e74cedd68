"""Stopping a child started in a session of its own (a node and whatever it spawned)."""

from __future__ import annotations

import os
import signal
import subprocess

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
"""In order: a clean rclpy shutdown, then harder."""


def stop_process_group(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """Send STOP_SIGNALS to ``proc``'s process group, ``timeout`` seconds apart, until it exits.

    ``proc`` must have been started with ``start_new_session=True`` (its pid is its group).
    Returns its exit code.
    """
    for sig in STOP_SIGNALS:
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()
