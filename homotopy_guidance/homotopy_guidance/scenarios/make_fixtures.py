"""Record the replay test fixtures: one closed-loop flight per bundled still-air scenario.

    source ros2_ws/activate
    python homotopy_guidance/homotopy_guidance/scenarios/make_fixtures.py [--out tests/fixtures/bags]
        [--model point_mass | jsbsim:NAME] [--speed K] [SCENARIO ...]

Each scenario is flown by ``homotopy_guidance_sim`` against a spawned (DDS-isolated) guidance node
and the published ``aircraft_state`` and ``wind`` messages (one each per command tick, sim time as
bag time) are written to ``<out>/<scenario>/`` (mcap) for the point mass, ``<out>/jsbsim_<NAME>/<scenario>/`` for
a JSBSim model, next to ``<scenario>.yaml``, the node's parameters as flown (the sim sets glide
mode at the model's glide ratio), and ``<scenario>.json``, the flight's result (its plans by
status: what an offline replay of the bag must give again). Existing bags are replaced. Replay a
fixture with the parameters it was flown with::

    homotopy_guidance_replay tests/fixtures/bags/downwind_left \\
        --params homotopy_guidance/homotopy_guidance/scenarios/downwind_left.yaml --offline
    homotopy_guidance_replay tests/fixtures/bags/jsbsim_c172p/tight \\
        --params tests/fixtures/bags/jsbsim_c172p/tight.yaml --offline
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def record(name: str, model: str, out: Path, speed: float) -> int:
    """Fly and record one scenario; the sim's exit code (its JSON result printed)."""
    from homotopy_guidance import sim

    folder = out if model == sim.POINT_MASS else out / model.replace(":", "_")
    folder.mkdir(parents=True, exist_ok=True)
    bag, params, result = folder / name, folder / f"{name}.yaml", folder / f"{name}.json"
    for old in (bag, params, result):
        if old.is_dir():
            shutil.rmtree(old)
        elif old.exists():
            old.unlink()
    args = ["--scenario", name, "--model", model, "--record", str(bag), "--speed", str(speed), "--json"]
    if model == sim.POINT_MASS:
        return sim.main(args)
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = sim.main([*args, "--write-params", str(params)])
    r = {k: v for k, v in json.loads(text.getvalue()).items() if k not in ("record", "params")}  # this machine's paths
    result.write_text(json.dumps(r, indent=2) + "\n")
    sys.stdout.write(text.getvalue())
    return rc


def main(args: list[str] | None = None) -> int:
    """Fly and record every bundled scenario (or the ones named); non-zero if one fails or misses the bar."""
    from homotopy_guidance import sim

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=REPO / "tests" / "fixtures" / "bags")
    p.add_argument("--model", default=sim.POINT_MASS, help=f"{sim.POINT_MASS} or {sim.JSBSIM}NAME")
    p.add_argument("--speed", type=float, default=0.0, help="sim time per real time (0: as fast as the lock-step)")
    still_air = [name for name in sim.scenario_names() if not sim.load_scenario(name).windy]
    p.add_argument("scenarios", nargs="*", default=still_air, help="default: the still-air scenarios")
    ns = p.parse_args(args)
    return max(record(name, ns.model, ns.out, ns.speed) for name in ns.scenarios)


if __name__ == "__main__":
    sys.exit(main())
