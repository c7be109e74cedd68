"""bench/wind.py runs end to end: plan time in a wind against still air, in one process."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_the_wind_benchmark_prints_both_and_their_ratio():
    proc = subprocess.run([sys.executable, str(REPO / "bench" / "wind.py"), "--states", "20"], capture_output=True,
                          text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ok = {name: int(n) for name, n in re.findall(r"(still air|wind)\s*:.*OK (\d+)/20", proc.stdout)}
    assert set(ok) == {"still air", "wind"} and ok["still air"] > 0, proc.stdout
    ratio = re.search(r"ratio wind / still air: ([\d.]+) / ([\d.]+) / ([\d.]+)", proc.stdout)
    assert ratio and all(float(r) > 0.0 for r in ratio.groups()), proc.stdout
