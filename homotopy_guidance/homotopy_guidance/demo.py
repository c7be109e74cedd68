"""``homotopy_guidance_demo``: the real guidance node on a scripted engine-out state (``make demo``).

Starts ``homotopy_guidance_node`` with the installed default parameters file plus the
scenario's runway and glide settings, publishes an engine-out aircraft state (4 km abeam
the threshold, heading downwind) until the node answers with a plan, prints the plan and
the bank commands it sends, and writes a plot of the path over the runway.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

from homotopy_guidance.params import BY_FIELD, load_params_file, write_params_file
from homotopy_guidance.processes import TOOL_DOMAINS, SpawnError, isolate_dds, spawn_node, stop_node

RUNWAY_LENGTH = 2500.0  # m, drawn only
SCENARIO = {"x": 0.0, "y": 4000.0, "altitude": 800.0, "heading": math.pi, "airspeed": 65.0}
OVERRIDES = {"downrange_mode": "glide", "glide_ratio": 12.0, "runway_x": 0.0, "runway_y": 0.0,
             "runway_course": 0.0, "runway_elevation": 0.0, "frame_id": "map"}
"""The scenario's guidance settings (config fields) on top of the installed parameters file."""


def start_node(out: Path) -> subprocess.Popen:
    """The guidance node with the installed params file and the scenario's overrides (log: out/node.log)."""
    from ament_index_python.packages import get_package_share_directory

    installed = Path(get_package_share_directory("homotopy_guidance")) / "config" / "guidance.yaml"
    values = {**load_params_file(installed), **{BY_FIELD[f].name: v for f, v in OVERRIDES.items()}}
    params = write_params_file(values, out / "params.yaml")
    try:
        return spawn_node(str(params), sim_time=False, log_path=out / "node.log")
    except SpawnError as err:
        sys.exit(str(err))


def fly(proc: subprocess.Popen, timeout: float) -> tuple[object, list]:
    """Publish the state until an OK approach_path arrives; returns it and 1 s of bank commands."""
    import rclpy
    from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand

    from homotopy_guidance import conversions
    from homotopy_guidance.planner import StateSample
    from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable

    rclpy.init()
    node = rclpy.create_node("homotopy_guidance_demo")
    paths, commands = [], []
    node.create_subscription(ApproachPath, "approach_path", paths.append, qos_profile_latched())
    node.create_subscription(BankCommand, "bank_command", commands.append, qos_profile_reliable())
    pub = node.create_publisher(AircraftState, "aircraft_state", qos_profile_reliable())

    def publish() -> None:
        now = node.get_clock().now().nanoseconds / conversions.NANOSECONDS
        pub.publish(conversions.sample_to_state(StateSample(now, OVERRIDES["frame_id"], SCENARIO["x"], SCENARIO["y"],
                                                            SCENARIO["altitude"], SCENARIO["heading"],
                                                            SCENARIO["airspeed"])))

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


def report(plan: object, commands: list) -> str:
    """The plan as text: summary, a few rows along the path, the bank commands received."""
    n = len(plan.x)
    lines = [
        f"status {plan.status} ({plan.message}), turn {'left' if plan.turn_direction > 0 else 'right'}, "
        f"downrange {plan.downrange:.0f} m, cost {plan.cost:.3e} 1/m^3, "
        f"max bank {math.degrees(max(abs(b) for b in plan.bank_angle)):.1f} deg, "
        f"solve time {1e3 * plan.solve_time:.1f} ms ({plan.linear_solves} linear solves, N = {n - 1})",
        f"{'s [m]':>9} {'x [m]':>9} {'y [m]':>9} {'heading [deg]':>14} {'bank [deg]':>11}",
    ]
    for i in sorted({round(k * (n - 1) / 8) for k in range(9)}):
        lines.append(f"{plan.arc_length[i]:9.0f} {plan.x[i]:9.0f} {plan.y[i]:9.0f} "
                     f"{math.degrees(plan.heading[i]):14.1f} {math.degrees(plan.bank_angle[i]):11.2f}")
    if commands:
        c = commands[-1]
        lines.append(f"bank_command: {len(commands)} in 1 s, last: bank {math.degrees(c.bank_angle):.2f} deg, "
                     f"rate {math.degrees(c.bank_rate):.3f} deg/s, remaining {c.remaining_downrange:.0f} m, "
                     f"status {c.status}")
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
    proc = start_node(args.out)
    try:
        plan, commands = fly(proc, args.timeout)
    finally:
        stop_node(proc)
    print(f"scenario: engine out at ({SCENARIO['x']:.0f}, {SCENARIO['y']:.0f}) m, {SCENARIO['altitude']:.0f} m, "
          f"heading {math.degrees(SCENARIO['heading']):.0f} deg (downwind), {SCENARIO['airspeed']:.0f} m/s; "
          f"runway threshold at the origin, landing east")
    print(report(plan, commands))
    plot(plan, args.out / "approach.png")
    print(f"plot: {args.out / 'approach.png'}   node log: {args.out / 'node.log'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
