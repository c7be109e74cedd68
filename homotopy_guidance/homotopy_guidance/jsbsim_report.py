"""``make jsbsim``: every bundled scenario flown engine out in JSBSim on the c172p and the c182; docs/jsbsim.md.

    source ros2_ws/activate
    python -m homotopy_guidance.jsbsim_report [--out docs/jsbsim.md] [--jobs 2]

Each flight is one ``homotopy_guidance_sim --model jsbsim:NAME --json --report ...`` (a child
process with its own node, in lock-step), ``--jobs`` at a time; then a wind flight and a flight
with sensor noise and latency, and one flight again to show it is the same. The autopilot's roll
steps (the self-test), the gains and the measured glides come from
:mod:`homotopy_guidance.jsbsim_aircraft` itself. The document is written whole, numbers and
figures (``docs/jsbsim/*.png``) from this run; the run's wall time goes into it.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import json
import math
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from homotopy_guidance import jsbsim_aircraft as jsb
from homotopy_guidance.aircraft import Environment, InitialState
from homotopy_guidance.scenario import load_scenario, scenario_names
from homotopy_guidance.sim import ARRIVAL_BAR, FIRST_TURN_BANK, HEADING_BAR_DEG, LATERAL_BAR, PROG

REPO = Path(__file__).resolve().parents[2]
MODELS = ("c172p", "c182")
POINT_MASS = "point_mass"
"""A :class:`Run`'s model that is the sim's point mass, not a JSBSim aircraft."""
STEP_DEG = 20.0


@dataclass(frozen=True)
class Run:
    """One flight of the document: a scenario on a model, extra sim options, what they are."""

    scenario: str
    model: str
    options: tuple[str, ...] = ()
    tag: str = ""
    """Figure name suffix ('' for the plain flights of the table)."""
    note: str = ""
    """What the extra options are, for the document."""

    def figure(self, folder: Path) -> Path:
        """The flight's report figure in ``folder``."""
        return folder / f"{self.scenario}_{self.model}{'_' + self.tag if self.tag else ''}.png"


STILL_AIR = ("straight_in", "downwind_left", "downwind_right", "tight")
"""The bundled still-air scenarios: each is flown again with a glide ratio 10 % optimistic."""
EXTRA = (Run("downwind_right", "c172p", ("--wind=-5,0",), "wind", "a 5 m/s wind from the east (a headwind on final)"),
         Run("downwind_right", "c172p", ("--noise", "2,0.5,0.5,0.5", "--latency", "0.1", "--seed", "1"), "sensors",
             "sensor noise (1 sigma: 2 m, 0.5 deg, 0.5 m/s, 0.5 deg) and 0.1 s of latency, seed 1"),
         *(Run(s, m, ("--glide-error", "0.1"), "optimistic", "glide_ratio 10 % above what the aircraft glides (the "
               "online estimate absorbs it)") for s in STILL_AIR for m in MODELS))
AGAIN = Run("downwind_right", "c172p")
"""Flown a second time: the lock-step makes it the same flight."""


def fly(run: Run, folder: Path, figure: bool = True) -> dict[str, Any]:
    """The sim's JSON result of one flight (its figure into ``folder``): in JSBSim, or on the point mass
    (:data:`POINT_MASS`)."""
    exe = shutil.which(PROG)
    if exe is None:
        raise SystemExit(f"{PROG} is not on PATH (make setup; source ros2_ws/activate)")
    model = run.model if run.model == POINT_MASS else f"jsbsim:{run.model}"
    argv = [exe, "--scenario", run.scenario, "--model", model, *run.options, "--json", "--quiet"]
    if figure:
        argv += ["--report", str(run.figure(folder))]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=600, check=False)
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout)


# ------------------------------------------------------------------------------ the tables
def outcome(r: dict[str, Any]) -> str:
    """The table's words for how a flight ended."""
    if r["outcome"] == "crossing":
        return "crossing"
    p = r["touchdown"] or r["stall"]
    where = f"{abs(p['along_m']):.0f} m {'short' if p['along_m'] < 0.0 else 'past the line'}"
    return f"**touchdown {where}**" if r["outcome"] == "touchdown" else f"**{r['outcome']}** {where}"


def number(value: float | None, fmt: str) -> str:
    """A table cell: the value formatted, a dash for none."""
    return "–" if value is None else format(value, fmt)


def plans(r: dict[str, Any]) -> str:
    """'count: OK n, ...' of a flight's plans."""
    order = sorted(r["plan_statuses"].items(), key=lambda kv: (kv[0] != "OK", kv[0]))
    return f"{r['replans']}: " + ", ".join(f"{k} {v}" for k, v in order)


def flight_row(run: Run, r: dict[str, Any], folder: Path, doc: Path) -> str:
    """The table row of one flight (its figure linked relative to the document)."""
    p = r["touchdown"] or r["stall"] or {}
    lateral = r["lateral_error_m"] if r["reached"] else p.get("lateral_m")
    figure = run.figure(folder).relative_to(doc.parent)
    return (f"| `{run.scenario}` | {run.model} | {outcome(r)} | {number(lateral, '+.1f')} | "
            f"{number(r['track_error_deg'], '+.2f')} | {number(r['height_at_threshold_m'], '.1f')} | "
            f"{r['max_bank_deg']:.1f} | {plans(r)} | {r['time_s']:.0f} | [png]({figure}) |")


TABLE_HEAD = ("| scenario | model | crossing or touchdown | lateral [m] | track error [deg] "
              "| height at the threshold [m] | max flown bank [deg] | plans by status | flight time [s] | figure |\n"
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass (the string under each field), by field name."""
    body = ast.parse(inspect.getsource(cls)).body[0].body
    docs = {}
    for a, b in zip(body, body[1:], strict=False):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = " ".join(str(b.value.value).split()).replace("|", "\\|")  # a table cell
    return docs


def gains_table() -> str:
    """The autopilot gains of every model with their meaning (the fields' docstrings)."""
    docs = field_docs(jsb.AutopilotGains)
    rows = ["| gain | " + " | ".join(MODELS) + " | meaning |", "| --- |" + " --- |" * len(MODELS) + " --- |"]
    for f in fields(jsb.AutopilotGains):
        values = []
        for m in MODELS:
            v = getattr(jsb.DEFAULT_GAINS[m], f.name)
            values.append(f"{math.degrees(v):g} deg" if f.name in ("bank_i_zone", "max_pitch_offset")
                          else f"{math.degrees(v):g} deg/s" if f.name == "max_roll_rate" else f"{v:g}")
        rows.append(f"| `{f.name}` | " + " | ".join(values) + f" | {docs.get(f.name, '')} |")
    return "\n".join(rows)


def aircraft_facts() -> tuple[str, str, dict[str, float]]:
    """(roll-step table, glide table, gear height below the reference point per model)."""
    steps = ["| model | step | 90 % after [s] | overshoot [%] | max sideslip [deg] | settled (5 %) [s] | bar |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    glides = ["| model | best-glide TAS [m/s] | glide ratio E (straight) | E(phi) = E0 / (1 + f tan^2 phi): E0, f "
              "| 1-g stall speed [m/s EAS] | scenario entry (airspeed, glide_ratio) |",
              "| --- | --- | --- | --- | --- | --- |"]
    gear = {}
    entries = load_scenario(scenario_names()[0]).jsbsim
    for m in MODELS:
        ac = jsb.JSBSimAircraft(m)
        for sign in (1.0, -1.0):
            r = ac.roll_step_response(step=math.radians(sign * STEP_DEG))
            steps.append(f"| {m} | {sign * STEP_DEG:+.0f} deg | {r.rise_time:.2f} | {100 * r.overshoot:.1f} | "
                         f"{math.degrees(r.max_sideslip):.2f} | {r.settling_time:.2f} | "
                         f"{'met' if r.meets() else 'NOT met'} |")
        g, e = jsb.GLIDE_DATA[m], entries[m]
        glides.append(f"| {m} | {g.best_glide_speed:g} | {g.glide_ratio:.2f} | {g.e0:.2f}, {g.bank_factor:.2f} | "
                      f"{ac.stall.speed_eas:.1f} | {e.airspeed:g}, {e.glide_ratio:.2f} |")
        s = ac.reset(InitialState(0.0, 0.0, 600.0, 0.0, g.best_glide_speed), Environment())
        gear[m] = s.z - s.lowest_height
    return "\n".join(steps), "\n".join(glides), gear


# ------------------------------------------------------------------------------ the document
def same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two results are the same flight (real durations and output paths aside)."""
    def strip(r: dict[str, Any]) -> dict[str, Any]:
        """Without the keys that differ between runs of one flight."""
        return {k: v for k, v in r.items() if k not in ("solve_time_median_s", "solve_time_max_s", "report")}

    return strip(a) == strip(b)


def summary(results: dict[Run, dict[str, Any]]) -> str:
    """The sentences over the table: of the still-air flights and of the wind ones, how many met the bar and
    how many touched down short."""
    plain = [r for run, r in results.items() if not run.tag]
    windy = [r for r in plain if any(r["wind_ms"].values()) or r["gusts"]["rms_ms"] > 0.0]
    still = [r for r in plain if r not in windy]

    def count(rs: list[dict[str, Any]]) -> str:
        met, short = (sum(r["meets_bar"] for r in rs), sum(r["outcome"] == "touchdown" for r in rs))
        return f"{met} of {len(rs)} meet the bar and {short} touch down short"

    return (f"Of the {len(plain)} flights ({len(MODELS)} models x {len(plain) // len(MODELS)} scenarios): in still "
            f"air, {count(still)}; in a wind or gusts, {count(windy)}. The bar: "
            f"crossing with |lateral| <= {LATERAL_BAR:g} m, |track error| <= {HEADING_BAR_DEG:g} deg, bank within "
            f"the limit, no failed replan within guidance.capture_time of the end, no bank command beyond 5 deg below "
            f"final.min_height and, gliding, the crossing height within runway.arrival_height {ARRIVAL_BAR[0]:+g} m "
            f"/ {ARRIVAL_BAR[1]:+g} m.")


def above_arrival(results: dict[Run, dict[str, Any]]) -> str:
    """The range of the crossing heights above runway.arrival_height of the gliding flights that crossed."""
    above = [r["height_at_threshold_m"] - (r["arrival_bar_m"][0] - ARRIVAL_BAR[0]) for run, r in results.items()
             if not run.tag and r["outcome"] == "crossing" and r.get("arrival_bar_m")]
    return f"{min(above):.1f} m to {max(above):.1f} m" if above else "(none crossed gliding)"


def write_doc(path: Path, results: dict[Run, dict[str, Any]], again: dict[str, Any], facts: tuple, wall: float,
              folder: Path) -> None:
    """docs/jsbsim.md from TEMPLATE: the flights, the repeated one, the aircraft facts, the run's wall time."""
    steps, glides, gear = facts
    rows = "\n".join(flight_row(run, r, folder, path) for run, r in results.items() if not run.tag)
    extra = "\n".join(flight_row(run, results[run], folder, path) for run in EXTRA)
    notes = "; ".join(f"{n}. `{run.scenario}` on the {run.model} with {run.note} (`{' '.join(run.options)}`)"
                      for n, run in enumerate(EXTRA, start=1))
    base = results[AGAIN]
    path.write_text(TEMPLATE.format(
        summary=summary(results), head=TABLE_HEAD, rows=rows, extra=extra, notes=notes, wall=wall,
        jobs_note=f"{len(results) + 1} flights", steps=steps, step=STEP_DEG, glides=glides, gains=gains_table(),
        gear=", ".join(f"{m} {h:.2f} m" for m, h in gear.items()), above=above_arrival(results),
        first_turn=math.degrees(FIRST_TURN_BANK), again=AGAIN, same="the same" if same(base, again) else
        "NOT the same (a lock-step fault: see lockstep_mismatches)", again_plans=plans(again),
        again_outcome=outcome(again), mismatches=sum(r["lockstep_mismatches"] for r in results.values())))


def main(args: list[str] | None = None) -> int:
    """Fly everything, write the document; 0 (the flights' outcomes are the document's content)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=REPO / "docs" / "jsbsim.md")
    p.add_argument("--jobs", type=int, default=2, help="flights at a time")
    ns = p.parse_args(args)
    start = time.monotonic()
    folder = ns.out.parent / "jsbsim"
    folder.mkdir(parents=True, exist_ok=True)
    runs = [Run(s, m) for m in MODELS for s in scenario_names()] + list(EXTRA)
    with ThreadPoolExecutor(max_workers=max(ns.jobs, 1)) as pool:
        done = pool.map(lambda run: fly(run, folder), runs)
        again = pool.submit(fly, AGAIN, folder, False)
        facts = aircraft_facts()
        results = dict(zip(runs, done, strict=True))
        again = again.result()
    for run, r in results.items():
        print(f"{run.scenario} {run.model} {run.tag}: {outcome(r)}, {plans(r)}", file=sys.stderr)
    write_doc(ns.out, results, again, facts, time.monotonic() - start, folder)
    print(f"wrote {ns.out} and {folder}/ in {time.monotonic() - start:.0f} s", file=sys.stderr)
    return 0


TEMPLATE = """\
# JSBSim: the guidance flown engine out in real flight dynamics

*Written by `make jsbsim` (`python -m homotopy_guidance.jsbsim_report`; {jobs_note}, {wall:.0f} s on this
machine). The numbers and figures below are that run's.*

`homotopy_guidance_sim` flies an aircraft model behind one loop and one interface
(`homotopy_guidance.aircraft.Aircraft`: `reset(start, env)`, `step(bank_command, bank_rate, dt)`)
against the real guidance node over DDS. The point mass stays the default (fast tests, its numbers
unchanged); `--model jsbsim:NAME` flies any aircraft of the jsbsim wheel (1.3.3) by name instead,
`--jsbsim-root DIR` one of a JSBSim root of one's own, engine out, behind the autopilot loops below:

    homotopy_guidance_sim --scenario downwind_right --model jsbsim:c172p --report flight.png
    homotopy_guidance_sim --model jsbsim:c182 --self-test
    homotopy_guidance_sim --scenario tight --model jsbsim:c172p --wind=-5,0 --noise 2,0.5,0.5,0.5 --latency 0.1
    homotopy_guidance_sim --scenario gusts --model jsbsim:c172p --gusts 3 --seed 7 --wind-bias=-3,0

The guidance plans the approach with the homotopy method of Seiya Ueno, "Numerical Methods for
Trajectory Optimization of Aircraft" (homotopy_core); nothing of it changes for JSBSim.

## Every bundled scenario on the c172p and the c182

{summary}

{head}
{rows}

Besides, {notes}:

{head}
{extra}

The node is given the wind (topic `wind`, `geometry_msgs/TwistWithCovarianceStamped`, ENU m/s
blowing toward, as MAVROS's `/mavros/wind_estimation`) and plans in the air mass of it
([wind.md](wind.md)). The wind scenarios of the table above: `crosswind_final`, `tailwind_downwind`,
`headwind_final`, `gusts` (Dryden turbulence, MIL-F-8785C low altitude, fed into JSBSim's gust
properties).

Definitions. *Crossing*: the runway threshold line crossed (runway-frame x from < 0 to >= 0, the
values interpolated there): lateral offset, track error (the ground track's, not the nose's), the
height of the lowest gear point above the runway. *Touchdown*: any gear, skid or structure contact
point of the model touching the ground (`FlightState.on_ground`), not a height <= 0; before the
threshold it is a TOUCHDOWN SHORT, said in words, in the JSON (`"outcome": "touchdown"`, the point
in `touchdown`) and in the exit code (1). *Stall*: `FlightState.stalled` (angle of attack past the
stall angle, equivalent airspeed below the 1-g stall speed, or JSBSim's stall hysteresis). The
point mass gets the same definitions (its lowest point is its position). A flight never meets the
bar while every plan failed. "Turn" is the side of the flown track's net heading change; the side
of the first bank command beyond {first_turn:g} deg is given apart (a plan may open with a small
bank the other way). Every time is flight time from the start, one clock.

What the energy planning changed, and what is left (what the runs show):

- The plans count what a turn costs (`glide.induced_share`, E(phi) below) and end 15 m
  (`runway.arrival_height`) plus the 10 m reserve (`glide.reserve`) over the threshold on a 500 m
  stabilised final. The model's sink beyond the planner's model comes out of the reserve: the
  flights that crossed did so {above} above the arrival height (the bar: -10 m / +20 m).
- The guidance is given the reference point's (the CG's) height; the lowest gear point hangs below
  it in the glide ({gear}): the reserve covers it.
- Left: the replans that fail near the end (INFEASIBLE "short by" when the reserve is being spent,
  below final.min_height no new plan; NOT_CONVERGED where the turn onto the final cannot be made
  from where the aircraft is), with no feedback on the path error between replans, and the bank
  stepping where consecutive plans alternate between an OK plan and a best-effort one: the
  path-following issue's.

## Glide mode at the model's glide ratio

A JSBSim aircraft glides engine out at its best-glide speed, so when a scenario is flown in JSBSim
the sim makes the guidance plan that glide: it sets `downrange.mode` to `glide` and `glide_ratio`
to the scenario's entry for the model, through the parameter schema's names
(`homotopy_guidance.params.BY_FIELD["downrange_mode"]`, `BY_FIELD["glide_ratio"]`), starts the
flight at the entry's airspeed (the scenario's `initial.airspeed` is the point mass's) and says so
(a progress line, `guidance` in the text result, `guidance_set_by_sim` in the JSON; `--write-params`
writes the parameters as flown). The entries (`scenario.aircraft.jsbsim`, every bundled scenario):

    aircraft:
      jsbsim:
        c172p: {{airspeed: 40.5, glide_ratio: 10.40}}
        c182: {{airspeed: 43.0, glide_ratio: 10.51}}

A model without an entry has its best glide measured at the start (a golden-section search on
settled glides, then a 30 s glide: a few seconds). Measured (still air, ISA, 600 m;
`homotopy_guidance.jsbsim_aircraft.GLIDE_DATA`):

{glides}

## Engine out

`propulsion/set-running` cannot stop an engine (writing it *starts* one: a test shows it), so
every engine is switched off through its controls: throttle 0, mixture 0 (idle cut-off), magnetos
off, starter off, cut-off where it exists, `set-running` 0, before and after every
re-initialisation. Every flight reports that no engine ran (`engine_running`) and the largest thrust
over the flight (`max_thrust_n`, `forces/fbx-prop-lbs` at every JSBSim step); the bundled
propellers do not windmill in JSBSim (their power tables are >= 0), so a stopped propeller gives
thrust 0, never positive.

## Frames and units

In `homotopy_guidance.frames` (tests in tests/ros/test_frames.py): the local ENU frame at the
geodetic origin (the geodetic runway's `frame_origin`, else 0 N 0 E), mapped *level*
(`enu_to_geodetic_level` / `geodetic_to_enu_level`: the ground is flat at the runway's elevation in
ENU, as the planner assumes, instead of falling 7.8 m below the tangent plane at 10 km); vectors
between the local NED frame at the aircraft and the ENU axes at the origin (`ned_to_enu_at` /
`enu_to_ned_at`, the meridian convergence included); `psi_ENU = pi/2 - psi_NED`; feet and metres.
JSBSim's terrain is set to the runway's elevation. The state the node is given has the *ground
track* as its heading (from the NED velocity, not the attitude's yaw: they differ by the crab
angle), the true airspeed, the Euler bank and the CG's position.

## The start: settled by simulation, then re-initialised

JSBSim's trim needs thrust, so the glide is settled by flying it: at the start's height, airspeed
and bank, engine off, the autopilot holding them, in stages (20 s, then 8 s); each stage's last
second's means (angle of attack, sideslip, air-path angle, pitch, body rates, controls) start the
next, until they stop moving (~45 s flown, ~0.07 s of CPU, cached). Then JSBSim is re-initialised
at the scenario's state: position, ground track (the heading that makes it good in the wind),
height, airspeed, bank, with the settled attitude, rates and controls. A start with a contact point
in the ground, or below the stall speed, is refused before the node starts (exit 2).

## The autopilot loops the sim closes

In Python at every JSBSim step (100 Hz), normalised commands clipped to [-1, 1]:

- **roll**: a PI on the bank error with roll-rate damping: p_cmd = clip(k_ff p_ff + k_phi e,
  +-p_max), aileron = a_trim + k_p (p_cmd - phidot) + I + k_pa k_ff p_ff + k_ta (r_turn - r_turn,trim),
  dI/dt = k_i e (within 3 deg, no wind-up); p_ff is the bank command's rate (`bank_rate`).
- **yaw**: coordination rudder on sideslip: rudder = r_trim - k_beta beta - I_beta - k_ari (aileron
  - a_trim) - k_r (r_turn - r_turn,trim), dI_beta/dt = k_beta_i beta.
- **speed**: the best-glide speed held with the elevator: a PI speed loop on the pitch attitude,
  theta_c = theta_trim + clip(k_v (V - V_ref) + I_v, +-12 deg), over a pitch loop with pitch-rate
  damping and the turn's load-factor feed-forward.

Gains (`homotopy_guidance.jsbsim_aircraft.AutopilotGains`, `DEFAULT_GAINS`; other models fly with
the c172p's):

{gains}

Self-test (`homotopy_guidance_sim --model jsbsim:c172p --self-test`): a {step:g} deg bank step from
wings level at best glide, 600 m; the bar is 90 % within 2.5 s, overshoot <= 10 %, sideslip <= 2 deg.

{steps}

## Lock-step on /clock

The sim owns the clock and runs in lock-step with the node (`homotopy_guidance.lockstep`, the
protocol of the live replay, shared by both tools, against a mirror `Guidance` built as the node
builds its own): at every tick of the command rate it publishes `/clock`, waits for the node's
`bank_command` stamped with that tick (checked against the mirror's: `lockstep_mismatches`, {mismatches}
over this run), waits for the plan when the node's replan rule says one is due (`replan_period`
over; the node's command timer wakes its planning worker then), publishes the state of that tick
and waits for the plan it causes, if any; then it flies the tick with that command held. A 150 s
glide takes 12-25 s of wall time (the node's start-up, ~3000 command round trips over DDS, and
`lockstep.SETTLE` before each of the ~150 time-triggered replans), and the same scenario gives the
same flight: `{again.scenario}` on the
{again.model} flown again gave {same} result ({again_outcome}; plans {again_plans}). At the end the
node's plans must be the mirror's (count, statuses, stamps, arrays within 1e-9), or the sim exits 2.
`--speed 1` flies in real time. One state per tick: an offline replay of a recorded flight makes
its plans again (tests/jsbsim/test_jsbsim_sim.py checks it on a fresh flight; tests/ros/test_replay.py
replays the JSBSim flights of tests/fixtures/bags/jsbsim_c172p/, recorded by
`scenarios/make_fixtures.py --model jsbsim:c172p`, with the parameters they were flown with).

## Wind, sensor noise and latency

Wind: `--wind EAST,NORTH` or a scenario's `wind: {{east: .., north: ..}}` (m/s, the air mass's
velocity, blowing toward). JSBSim gets it through its atmosphere (`atmosphere/wind-north-fps`,
`-east-fps`: NED, ft/s, blowing toward; rotated into the local NED frame at the start); the point
mass flies in the air mass (ground velocity = air velocity + wind; its heading is the air
velocity's, the reported one the ground track).

Sensors: `--noise POS_M,HEADING_DEG,SPEED_MS,BANK_DEG` (1-sigma white Gaussian noise on each of x,
y, z, on the track, the airspeed and the bank), `--latency S` (the state is published S seconds
late, stamped with its own time; whole command periods) and `--seed N`, or a scenario's
`sensors: {{position_m: .., heading_deg: .., speed_ms: .., bank_deg: .., latency_s: .., seed: ..}}`.
They act on the state the node gets (and the recorded bag), never on the flight; seeded, so the
lock-step's flights stay the same run after run.
"""


if __name__ == "__main__":
    sys.exit(main())
