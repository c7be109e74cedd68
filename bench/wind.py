"""Plan time in a wind against still air, in the same process: ``python bench/wind.py [--states N] [--seed S]``.

Seeded engine-out states (1-6 km from the threshold, any bearing and heading, 35-55 m/s, a height
that glides 1.3-2.5 x the distance at the default glide ratio) are planned by the node's planner
(``homotopy_guidance.planner.Planner``, default parameters) twice each, interleaved: in still air and
in a seeded wind of 0-20 m/s from any direction (at most half the airspeed). Printed: the plan time
median / p90 / p99 of each and their ratios (the wind issue's bar: <= 1.1), the share of OK plans of
each (every OK plan is verified), and the states OK in still air but not in the wind. Times are
``time.perf_counter`` around ``Planner.plan``; the ratios, not the absolute times, are the result on a
shared machine (docs/wind.md).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.planner import Planner, StateSample
from homotopy_guidance.wind import Wind

DISTANCE = (1000.0, 6000.0)
SPEED = (35.0, 55.0)
GLIDE_SHARE = (1.3, 2.5)
WIND = (0.0, 20.0)


def cases(n: int, seed: int, cfg: GuidanceConfig) -> list[tuple[StateSample, Wind]]:
    """``n`` seeded (state, wind) pairs (module docstring)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        r, bearing, heading = rng.uniform(*DISTANCE), rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        v = rng.uniform(*SPEED)
        height = rng.uniform(*GLIDE_SHARE) * r / cfg.glide_ratio + cfg.arrival_height + cfg.reserve
        w, towards = min(rng.uniform(*WIND), 0.5 * v), rng.uniform(-math.pi, math.pi)
        s = StateSample(float(k), "map", r * math.cos(bearing), r * math.sin(bearing), height, heading, v)
        out.append((s, Wind(w * math.cos(towards), w * math.sin(towards))))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python bench/wind.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--states", type=int, default=500)
    p.add_argument("--seed", type=int, default=1)
    ns = p.parse_args(argv)
    cfg = GuidanceConfig()
    planner = Planner(cfg)
    planner.warm_up()
    times: dict[str, list[float]] = {"still air": [], "wind": []}
    ok = {"still air": 0, "wind": 0}
    lost = 0
    for s, w in cases(ns.states, ns.seed, cfg):
        results = {}
        for name, pl in (("still air", planner), ("wind", planner.in_wind(w))):
            t0 = time.perf_counter()
            plan = pl.plan(s)
            times[name].append(time.perf_counter() - t0)
            results[name] = plan.ok
            ok[name] += plan.ok
        lost += results["still air"] and not results["wind"]
    q = {name: np.percentile(np.array(t) * 1e3, [50, 90, 99]) for name, t in times.items()}
    print(f"{ns.states} states, seed {ns.seed}; plan time [ms] median / p90 / p99")
    for name in times:
        print(f"  {name:9s}: {q[name][0]:.2f} / {q[name][1]:.2f} / {q[name][2]:.2f}   OK {ok[name]}/{ns.states}")
    ratio = q["wind"] / q["still air"]
    print(f"  ratio wind / still air: {ratio[0]:.2f} / {ratio[1]:.2f} / {ratio[2]:.2f} (bar 1.1)")
    print(f"  OK in still air, not in the wind: {lost}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
