"""Record the replay test fixtures: one closed-loop flight per bundled scenario.

    source ros2_ws/activate
    python homotopy_guidance/homotopy_guidance/scenarios/make_fixtures.py [--out tests/fixtures/bags] [--speed 5]

Each scenario is flown by ``homotopy_guidance_sim`` against a spawned (DDS-isolated) guidance node
and the published ``aircraft_state`` messages (10 Hz, sim time as bag time) are written to
``<out>/<scenario>/`` (mcap, about 150 kB each). The flight's result is printed as JSON. Existing
bags are replaced. Replay a fixture with the parameters it was flown with::

    homotopy_guidance_replay tests/fixtures/bags/downwind_left \\
        --params homotopy_guidance/homotopy_guidance/scenarios/downwind_left.yaml --offline
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def main(args: list[str] | None = None) -> int:
    """Fly and record every bundled scenario; non-zero if one fails or misses the bar."""
    from homotopy_guidance import sim

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=REPO / "tests" / "fixtures" / "bags")
    p.add_argument("--speed", type=float, default=5.0, help="sim time per real time")
    p.add_argument("scenarios", nargs="*", default=sim.scenario_names())
    ns = p.parse_args(args)
    ns.out.mkdir(parents=True, exist_ok=True)
    worst = 0
    for name in ns.scenarios:
        bag = ns.out / name
        if bag.exists():
            shutil.rmtree(bag)
        rc = sim.main(["--scenario", name, "--record", str(bag), "--speed", str(ns.speed), "--json"])
        worst = max(worst, rc)
    return worst


if __name__ == "__main__":
    sys.exit(main())
