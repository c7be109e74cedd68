"""``homotopy_guidance_demo``: the real guidance node on a scripted engine-out state (``make demo``).

Starts ``homotopy_guidance_node`` with the installed default parameters file plus the
scenario's runway and glide settings, publishes an engine-out aircraft state (4 km abeam
the threshold, heading downwind) until the node answers with a plan, prints what a pilot or
integrator reads of it (status and source, the turn, the largest bank, the time to the threshold,
the path margin; headings true, in degrees) and the bank commands it sends, and writes a plot of
the path over the runway.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance.config import GuidanceConfig, settings_from
from homotopy_guidance.conversions import plan_of_message
from homotopy_guidance.frames import course_to_true_heading
from homotopy_guidance.params import BY_FIELD, load_params_file, write_params_file
from homotopy_guidance.planner import Plan, StateSample, Status, speed
from homotopy_guidance.processes import TOOL_DOMAINS, SpawnError, isolate_dds, spawn_node, stop_node

RUNWAY_LENGTH = 2500.0  # m, drawn only
SCENARIO = {"x": 0.0, "y": 4000.0, "altitude": 800.0, "heading": math.pi, "airspeed": 65.0}
OVERRIDES = {"downrange_mode": "glide", "glide_ratio": 12.0, "runway_x": 0.0, "runway_y": 0.0,
             "runway_course": 0.0, "runway_elevation": 0.0, "frame_id": "map"}
"""The scenario's guidance settings (config fields) on top of the installed parameters file."""
SOURCE_TEXT = {"homotopy": "homotopy optimum", "geometric": "geometric fallback (turns and straights)"}
"""Plan.source as the report says it."""
TURN_NAMES = {1: "left", -1: "right", 0: "no net turn"}
"""ApproachPath.turn_direction (TURN_LEFT, TURN_RIGHT, TURN_STRAIGHT) as a pilot says it."""


def node_values() -> dict[str, Any]:
    """The node's parameter values (schema names): the installed params file plus the scenario's OVERRIDES."""
    from ament_index_python.packages import get_package_share_directory

    installed = Path(get_package_share_directory("homotopy_guidance")) / "config" / "guidance.yaml"
    return {**load_params_file(installed), **{BY_FIELD[f].name: v for f, v in OVERRIDES.items()}}


def start_node(out: Path, values: dict[str, Any]) -> subprocess.Popen:
    """The guidance node with the parameter ``values`` (written to out/params.yaml; log: out/node.log)."""
    params = write_params_file(values, out / "params.yaml")
    try:
        return spawn_node(str(params), sim_time=False, log_path=out / "node.log")
    except SpawnError as err:
        sys.exit(str(err))


def scenario_sample(stamp: float) -> StateSample:
    """The scripted engine-out state at ``stamp`` (s)."""
    return StateSample(stamp, OVERRIDES["frame_id"], SCENARIO["x"], SCENARIO["y"], SCENARIO["altitude"],
                       SCENARIO["heading"], SCENARIO["airspeed"])


def fly(proc: subprocess.Popen, timeout: float) -> tuple[object, list]:
    """Publish the state until an OK approach_path arrives; returns it and 1 s of bank commands."""
    import rclpy
    from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand

    from homotopy_guidance import conversions
    from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable

    rclpy.init()
    node = rclpy.create_node("homotopy_guidance_demo")
    paths, commands = [], []
    node.create_subscription(ApproachPath, "approach_path", paths.append, qos_profile_latched())
    node.create_subscription(BankCommand, "bank_command", commands.append, qos_profile_reliable())
    pub = node.create_publisher(AircraftState, "aircraft_state", qos_profile_reliable())

    def publish() -> None:
        now = node.get_clock().now().nanoseconds / conversions.NANOSECONDS
        pub.publish(conversions.sample_to_state(scenario_sample(now)))

    node.create_timer(0.1, publish)
    deadline, plan, settle = time.monotonic() + timeout, None, math.inf
    try:
        while time.monotonic() < min(deadline, settle):
            rclpy.spin_once(node, timeout_sec=0.05)
            if proc.poll() is not None:
                sys.exit(f"homotopy_guidance_node exited with code {proc.returncode}")
            if plan is None and paths and paths[-1].status == ApproachPath.STATUS_OK:
                plan, settle, commands[:] = paths[-1], time.monotonic() + 1.0, []
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if plan is None:
        last = f"{paths[-1].status}: {paths[-1].message}" if paths else "no approach_path at all"
        sys.exit(f"no OK plan within {timeout:.0f} s ({last})")
    return plan, commands


def degrees_text(angle: float, spec: str = ".1f") -> str:
    """An angle in rad as degrees text, without the sign of one that shows as zero ("-0.0")."""
    text = format(math.degrees(angle), spec)
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def compass(yaw: float) -> float:
    """True heading (deg, clockwise from north, [0, 360)) of an ENU yaw (rad), as a pilot reads it."""
    return course_to_true_heading(yaw)


def turn_text(plan: Plan) -> str:
    """'left, 180 deg (heading 270 -> 090)': the plan's turn direction and its net heading change."""
    heading = np.unwrap(plan.heading)
    net = math.degrees(float(heading[-1] - heading[0]))
    headings = f"heading {compass(plan.heading[0]):03.0f} -> {compass(plan.heading[-1]):03.0f}"
    if plan.turn_direction == 0:
        return f"{TURN_NAMES[0]} ({headings})"
    return f"{TURN_NAMES[plan.turn_direction]}, {abs(net):.0f} deg ({headings})"


def report(msg: object, commands: list, cfg: GuidanceConfig, airspeed: float) -> str:
    """What a pilot or integrator reads of a plan: status and source, the turn, the largest bank, the time
    to the threshold (downrange / airspeed, s) and the path margin (downrange - D, m); then a few rows
    along the path and the bank commands received.

    ``msg`` is the node's approach_path, ``cfg`` its settings, ``airspeed`` (m/s) the speed it planned for.
    """
    plan = plan_of_message(msg)
    banks = np.degrees(plan.bank_angle)
    worst = int(np.argmax(np.abs(banks)))
    wing = "level" if banks[worst] == 0.0 else ("left wing down" if banks[worst] < 0.0 else "right wing down")
    n = len(plan.x)
    lines = [
        f"plan: {plan.status.name} ({plan.message}), source: {SOURCE_TEXT.get(plan.source, plan.source)}, planned in "
        f"{1e3 * plan.solve_time:.1f} ms ({plan.linear_solves} linear solves, at most {plan.linear_solve_bound})",
        f"  turn                 {turn_text(plan)}",
        f"  max bank             {abs(banks[worst]):.1f} deg, {wing} (limit {math.degrees(cfg.max_bank):.0f} deg)",
        f"  time to threshold    {plan.downrange / airspeed:.0f} s ({plan.downrange:.0f} m of path at "
        f"{airspeed:g} m/s)",
        f"  path margin          {plan.path_margin:+.0f} m (downrange {plan.downrange:.0f} m - shortest flyable "
        f"path D {plan.shortest:.0f} m)",
        f"  {'s [m]':>7}  {'east [m]':>8}  {'north [m]':>9}  {'heading [deg]':>13}  {'bank [deg]':>10}",
    ]
    for i in sorted({round(k * (n - 1) / 8) for k in range(9)}):
        lines.append(f"  {plan.arc_length[i]:7.0f}  {plan.x[i]:8.0f}  {plan.y[i]:9.0f}  "
                     f"{format(compass(plan.heading[i]), '03.0f'):>13}  {degrees_text(plan.bank_angle[i]):>10}")
    lines.append("  (heading: true, clockwise from north; bank: REP-103, negative = left wing down)")
    if commands:
        c = commands[-1]
        lines.append(f"bank_command: {len(commands)} in 1 s, last: bank {degrees_text(c.bank_angle)} deg, "
                     f"roll rate {degrees_text(c.bank_rate, '.2f')} deg/s, remaining {c.remaining_downrange:.0f} m, "
                     f"status {Status(c.status).name}")
    return "\n".join(lines)


def plot(plan: object, out: Path) -> None:
    """Path over the runway (ENU, metres) to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot([0.0, RUNWAY_LENGTH], [0.0, 0.0], color="0.3", linewidth=6, solid_capstyle="butt", label="runway")
    ax.plot(plan.x, plan.y, color="tab:blue", label=f"planned path ({plan.downrange / 1000:.1f} km)")
    ax.plot(plan.x[0], plan.y[0], "o", color="tab:red", label="engine-out state")
    ax.annotate("", xy=(plan.x[0] + 600 * math.cos(plan.heading[0]), plan.y[0] + 600 * math.sin(plan.heading[0])),
                xytext=(plan.x[0], plan.y[0]), arrowprops={"arrowstyle": "->", "color": "tab:red"})
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title("homotopy_guidance_node: emergency approach")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the demo; exit code 0 when the node planned the scenario."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("build/demo"), help="output folder (plot, node log)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the plan")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    isolate_dds(TOOL_DOMAINS, keep_domain=True)  # a domain of our own unless the caller chose one
    values = node_values()
    cfg = settings_from(values).guidance
    proc = start_node(args.out, values)
    try:
        plan, commands = fly(proc, args.timeout)
    finally:
        stop_node(proc)
    print(f"scenario: engine out {SCENARIO['y']:.0f} m north of the threshold, {SCENARIO['altitude']:.0f} m above it, "
          f"heading {compass(SCENARIO['heading']):03.0f} (downwind), {SCENARIO['airspeed']:.0f} m/s, glide ratio "
          f"{OVERRIDES['glide_ratio']:g}; runway heading {compass(OVERRIDES['runway_course']):03.0f} (landing east)")
    print(report(plan, commands, cfg, speed(scenario_sample(0.0), cfg)))
    plot(plan, args.out / "approach.png")
    print(f"plot: {args.out / 'approach.png'}   node log: {args.out / 'node.log'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
