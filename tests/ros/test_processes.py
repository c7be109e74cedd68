"""homotopy_guidance.processes: the stop used for every spawned node (tests, replay, sim, demo, bench)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from homotopy_guidance.processes import stop_process_group


def _child(code: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    time.sleep(0.5)  # let it install its handlers
    return proc


def test_a_child_that_ignores_sigint_is_terminated():
    proc = _child("import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); time.sleep(60)")
    t0 = time.monotonic()
    assert stop_process_group(proc, timeout=0.5) == -signal.SIGTERM
    assert time.monotonic() - t0 < 5.0


def test_a_child_that_exits_on_sigint_gets_nothing_harder():
    proc = _child("import time\ntry:\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    raise SystemExit(3)")
    assert stop_process_group(proc, timeout=5.0) == 3


def test_its_grandchildren_are_stopped_too(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    grandchild = f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); time.sleep(60)"
    proc = _child(f"import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', {grandchild!r}]); "
                  "time.sleep(60)")
    deadline = time.monotonic() + 20.0
    while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    stop_process_group(proc, timeout=2.0)
    time.sleep(0.2)
    status = Path(f"/proc/{pid_file.read_text()}/status")
    # gone, or a zombie waiting for whoever adopted it
    assert not status.exists() or "\nState:\tZ" in status.read_text()


def test_an_exited_child_is_just_reaped():
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(7)"], start_new_session=True)
    proc.wait()
    assert stop_process_group(proc) == 7
