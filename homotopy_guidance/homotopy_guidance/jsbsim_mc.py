"""Monte Carlo in JSBSim: seeded engine-out glides from over the envelope, flown by the guidance node.

``python -m homotopy_guidance.jsbsim_mc [--flights 50] [--seed 1] [--jobs 2] [--models c172p c182]
[--gusts RMS] [--out docs/jsbsim_mc.md]`` (``make jsbsim-mc``, ``make jsbsim-gusts``) flies each state
with ``homotopy_guidance_sim --model jsbsim:MODEL`` (or ``--model point_mass``; the node in its own
process over DDS, the lock step) and writes the document with the arrival-height and lateral error
distributions and a figure (``jsbsim/<document name without jsbsim_>.png`` beside it). The states:

- start 2-6 km from the threshold, any bearing, any heading, at the model's best-glide speed;
- the height the defaults allow to glide a path :data:`SLACK` (2-4 km) longer than the straight
  line to the final point, at the model's glide ratio, above runway.arrival_height and
  glide.reserve: room for any turn-around at the planning bank limit (a turn of 360 deg at
  25 deg and 40 m/s is 1.8 km);
- the models alternate (``--models``); the guidance is the straight_in scenario's (the defaults);
- with ``--gusts RMS``: Dryden gusts of that rms (no mean wind, the sim's ``--gusts``), flight k with
  the gust seed k + 1, the node given the wind at the aircraft (the sim's default).

The bars: still air (the path-following issue), p95 of |lateral| at the threshold <= 10 m and no
touchdown short; in gusts of 3 m/s rms (the wind issue), p95 of |lateral| <= 15 m and no touchdown short.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .jsbsim_report import MODELS, POINT_MASS, REPO, Run, fly
from .scenario import load_scenario

DISTANCE = (2000.0, 6000.0)
"""Start distance from the threshold (m)."""
SLACK = (2000.0, 4000.0)
"""Path length the height allows beyond the straight line to the final point (m)."""
LATERAL_P95_BAR = 10.0
GUST_LATERAL_P95_BAR = 15.0
"""m: the bar of p95 |lateral| in gusts (``--gusts``)."""
SCENARIO = "straight_in"


def states(n: int, seed: int, models: tuple[str, ...] = MODELS, gusts: float = 0.0) -> list[Run]:
    """``n`` seeded flights (module docstring)."""
    rng = np.random.default_rng(seed)
    sc = load_scenario(SCENARIO)
    g = sc.settings.guidance
    runs = []
    for k in range(n):
        model = models[k % len(models)]
        speed, ratio = (sc.initial.airspeed, g.glide_ratio) if model == POINT_MASS else (
            sc.jsbsim[model].airspeed, sc.jsbsim[model].glide_ratio)
        r, bearing, heading = rng.uniform(*DISTANCE), rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        x, y = r * math.cos(bearing), r * math.sin(bearing)
        straight = math.hypot(x + g.final_length, y) + g.final_length
        height = (straight + rng.uniform(*SLACK)) / ratio + g.arrival_height + g.reserve
        options = ("--x", f"{x:.1f}", "--y", f"{y:.1f}", "--heading", f"{heading:.4f}", "--airspeed",
                   f"{speed:g}", "--altitude", f"{g.runway_elevation + height:.1f}")
        gust = ("--gusts", f"{gusts:g}", "--seed", str(k + 1)) if gusts > 0.0 else ()
        runs.append(Run(SCENARIO, model, options + gust, f"mc{k:03d}"))
    return runs


def figure(rows: list[dict[str, Any]], path: Path, head: str) -> None:
    """Histograms of the crossing height above runway.arrival_height and of the lateral error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    crossed = [r for r in rows if r["outcome"] == "crossing"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    a.hist([r["above"] for r in crossed], bins=20, color="tab:blue")
    a.axvspan(-10.0, 20.0, color="tab:green", alpha=0.12, label="bar")
    a.set(xlabel="crossing height above runway.arrival_height [m]", ylabel="flights")
    a.legend()
    b.hist([r["lateral_error_m"] for r in crossed], bins=20, color="tab:orange")
    b.set(xlabel="lateral error at the threshold [m, + left]")
    fig.suptitle(f"{head}, {len(rows)} flights (homotopy guidance after Seiya Ueno, "
                 "\"Numerical Methods for Trajectory Optimization of Aircraft\")", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _number(value: float | None) -> float:
    """A result's number, NaN for none (a flight that did not cross has no error at the threshold)."""
    return math.nan if value is None else float(value)


def row(run: Run, r: dict[str, Any]) -> dict[str, Any]:
    """The figures of one flight for the document."""
    bar = r.get("arrival_bar_m") or [math.nan, math.nan]
    arrival = bar[0] + 10.0
    return {"flight": run.tag, "model": run.model, "start": " ".join(run.options), "outcome": r["outcome"],
            "lateral_error_m": _number(r["lateral_error_m"]), "track_error_deg": _number(r["track_error_deg"]),
            "above": (r["height_at_threshold_m"] - arrival) if r["outcome"] == "crossing" else math.nan,
            "max_bank_deg": r["max_bank_deg"], "meets_bar": r["meets_bar"], "replans": r["replans"],
            "statuses": r.get("plan_statuses", {})}


def title(models: tuple[str, ...], gusts: float) -> str:
    """The document's and the figure's title."""
    where = "Point-mass" if models == (POINT_MASS,) else "JSBSim"
    return f"{where} Monte Carlo: engine-out glides over the envelope" + (
        f", in gusts of {gusts:g} m/s rms" if gusts > 0.0 else "")


def write_doc(path: Path, rows: list[dict[str, Any]], figure_path: Path, command: str, wall: float,
              head: str, gusts: float) -> None:
    """The document: the bars' numbers, the figure, one row per flight."""
    crossed = [r for r in rows if r["outcome"] == "crossing"]
    short = sum(r["outcome"] == "touchdown" for r in rows)
    lateral = np.abs([r["lateral_error_m"] for r in crossed]) if crossed else np.array([math.nan])
    above = np.array([r["above"] for r in crossed]) if crossed else np.array([math.nan])
    p95, bar = float(np.percentile(lateral, 95)), GUST_LATERAL_P95_BAR if gusts > 0.0 else LATERAL_P95_BAR
    gust, gusty = ("", "") if gusts <= 0.0 else (
        f" --gusts {gusts:g} --seed K+1", " (Dryden, MIL-F-8785C low altitude, no mean wind; flight K's gust seed K+1)")
    lines = [
        f"# {head}", "",
        f"Measured with `{command}` ({len(rows)} flights, {wall / 60:.1f} min on this machine). "
        "Generated by `homotopy_guidance.jsbsim_mc`; the states and the bars are in its docstring. Each flight is "
        "`homotopy_guidance_sim --scenario straight_in --model MODEL --x X --y Y --heading H --airspeed V "
        f"--altitude Z{gust}`{gusty} with the start in the table: the node in its own process, real DDS, the lock "
        "step.", "",
        f"- crossings: {len(crossed)} of {len(rows)}; touchdowns short: **{short}**; meeting every bar of the "
        f"sim: {sum(r['meets_bar'] for r in rows)}",
        f"- |lateral| at the threshold: median {np.median(lateral):.2f} m, **p95 {p95:.2f} m** (bar "
        f"{bar:g} m), max {lateral.max():.2f} m",
        f"- crossing height above runway.arrival_height: min {above.min():.1f} m, median {np.median(above):.1f} m, "
        f"max {above.max():.1f} m (bar -10 / +20 m)",
        f"- largest flown bank: {max(r['max_bank_deg'] for r in rows):.1f} deg (limit 30)", "",
        f"![distributions]({figure_path.relative_to(path.parent).as_posix()})", "",
        "| flight | model | start (sim options) | outcome | lateral [m] | track [deg] | above arrival [m] "
        "| max bank [deg] | replans | bar |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['flight']} | {r['model']} | `{r['start']}` | {r['outcome']} | {r['lateral_error_m']:.2f} "
                     f"| {r['track_error_deg']:.2f} | {r['above']:.1f} | {r['max_bank_deg']:.1f} | {r['replans']} "
                     f"| {'met' if r['meets_bar'] else 'missed'} |")
    path.write_text("\n".join(lines) + "\n")


def main(args: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m homotopy_guidance.jsbsim_mc", description=__doc__.split("\n\n")[0])
    p.add_argument("--flights", type=int, default=50)
    p.add_argument("--seed", type=int, default=1, help="seed of the states")
    p.add_argument("--jobs", type=int, default=2, help="flights at a time")
    p.add_argument("--models", nargs="+", choices=(*MODELS, POINT_MASS), default=list(MODELS),
                   help="models the flights alternate between (JSBSim aircraft, or the sim's point mass)")
    p.add_argument("--gusts", type=float, default=0.0, help="Dryden gusts of this rms (m/s), flight K seeded K+1")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "jsbsim_mc.md")
    p.add_argument("--json", type=Path, help="also write the rows as JSON")
    ns = p.parse_args(args)
    models = tuple(ns.models)
    start, runs = time.monotonic(), states(ns.flights, ns.seed, models, ns.gusts)
    folder = ns.out.parent / "jsbsim"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    with ThreadPoolExecutor(max_workers=max(ns.jobs, 1)) as pool:
        for k, (run, r) in enumerate(zip(runs, pool.map(lambda run: fly(run, folder, False), runs), strict=True)):
            rows.append(row(run, r))
            lateral, height = rows[-1]["lateral_error_m"], _number(r["height_at_threshold_m"])
            print(f"[{k + 1}/{len(runs)}] {run.tag} {run.model}: {r['outcome']}, lateral {lateral:.2f} m, height "
                  f"{height:.1f} m", file=sys.stderr, flush=True)
    head = title(models, ns.gusts)
    picture = folder / f"{ns.out.stem.removeprefix('jsbsim_')}.png"
    figure(rows, picture, head)
    command = " ".join(["python -m homotopy_guidance.jsbsim_mc", "--flights", str(ns.flights), "--seed", str(ns.seed),
                        "--jobs", str(ns.jobs), "--models", *models,
                        *(["--gusts", f"{ns.gusts:g}"] if ns.gusts > 0.0 else [])])
    write_doc(ns.out, rows, picture, command, time.monotonic() - start, head, ns.gusts)
    if ns.json:
        ns.json.write_text(json.dumps(rows, indent=1))
    print(f"wrote {ns.out} and {picture}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
