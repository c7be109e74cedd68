"""homotopy_guidance.processes: the stop used for every spawned node (tests, replay, sim, demo, bench)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from homotopy_guidance.processes import stop_process_group

READY = "print('ready', flush=True)"
"""What a child's code runs once its handlers are installed (a sleep could be too short on a loaded machine)."""


def _child(code: str) -> subprocess.Popen:
    """Start ``code`` (which prints READY's line when set up) in its own session; return once it has."""
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    return proc


def _gone(pid: str) -> bool:
    """Whether process ``pid`` has exited (gone, or a zombie waiting for whoever adopted it)."""
    status = Path(f"/proc/{pid}/status")
    try:
        return "\nState:\tZ" in status.read_text()
    except FileNotFoundError:
        return True


def test_a_child_that_ignores_sigint_is_terminated():
    proc = _child(f"import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); {READY}; time.sleep(60)")
    t0 = time.monotonic()
    assert stop_process_group(proc, timeout=0.5) == -signal.SIGTERM
    assert time.monotonic() - t0 < 5.0


def test_a_child_that_exits_on_sigint_gets_nothing_harder():
    code = f"import time\ntry:\n    {READY}\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    raise SystemExit(3)"
    proc = _child(code)
    assert stop_process_group(proc, timeout=5.0) == 3


def test_its_grandchildren_are_stopped_too(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    grandchild = f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); time.sleep(60)"
    proc = _child(f"import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', {grandchild!r}]); "
                  f"{READY}; time.sleep(60)")
    deadline = time.monotonic() + 20.0
    while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    stop_process_group(proc, timeout=2.0)
    pid, deadline = pid_file.read_text(), time.monotonic() + 10.0
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(pid)


def test_an_exited_child_is_just_reaped():
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(7)"], start_new_session=True)
    proc.wait()
    assert stop_process_group(proc) == 7
