"""End-to-end latency of the guidance node: aircraft_state in -> approach_path out, and bank_command jitter.

Usage (inside ``source ros2_ws/activate``)::

    python bench/node_latency.py [--seconds 15] [--json FILE]

Spawns ``homotopy_guidance_node`` as a child process in its own DDS domain (unique
``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), publishes AircraftState at
50 Hz from a simulated aircraft that flies along the latest plan at constant airspeed, and
measures, in this process:

- latency: receive time of an ``approach_path`` minus the publish time of the state whose
  stamp it carries (the node stamps a plan with the stamp of the state it planned from);
- ``bank_command`` period jitter while the node plans: periods between consecutive commands,
  by their header stamps (the node's timer) and by their receive times here.

Two configurations: the default parameters (replan at most every 1 s) and continuous
replanning (``replan_period`` 0.02 s: the node plans the latest sample as soon as a solve ends).
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from homotopy_guidance.processes import TOOL_DOMAINS, isolate_dds, stop_process_group

STATE_RATE = 50.0
AIRSPEED = 60.0
START = (-3000.0, -1500.0, 3.0 * math.pi / 4.0)
"""The seed's Fig. 1 in metres (length unit 3000 m): x, y, heading of the first state."""
CONFIGS = {
    "default parameters (replan_period 1 s)": [],
    "continuous replanning (replan_period 0.02 s)": ["-p", "replan_period:=0.02"],
}
STARTUP_TIMEOUT = 60.0
MATCH_NS = 1000
"""Stamps within 1 us match (float seconds near 1.7e9 resolve ~0.24 us)."""


@dataclass
class Measurement:
    """What one configuration measured (seconds)."""

    config: str
    states_sent: int = 0
    latency: list[float] = field(default_factory=list)
    solve_time: list[float] = field(default_factory=list)
    command_stamp_periods: list[float] = field(default_factory=list)
    command_recv_periods: list[float] = field(default_factory=list)
    statuses: dict[int, int] = field(default_factory=dict)
    unmatched: int = 0


class Aircraft:
    """A point that flies along the latest plan at constant airspeed (holds the start until the first plan)."""

    def __init__(self) -> None:
        self.x, self.y, self.heading = START
        self._plan: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._s = 0.0

    def follow(self, arc: list[float], x: list[float], y: list[float], heading: list[float]) -> None:
        """Fly the new plan from its start (the plan starts at the state it was made from)."""
        if len(arc) > 1:
            self._plan = (np.asarray(arc), np.asarray(x), np.asarray(y), np.unwrap(np.asarray(heading)))
            self._s = 0.0

    def step(self, dt: float) -> None:
        if self._plan is None:
            return
        arc, x, y, heading = self._plan
        self._s = min(self._s + AIRSPEED * dt, float(arc[-1]) * 0.9)
        self.x = float(np.interp(self._s, arc, x))
        self.y = float(np.interp(self._s, arc, y))
        self.heading = math.remainder(float(np.interp(self._s, arc, heading)), 2.0 * math.pi)


def _stamp_ns(stamp: object) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


class Probe:
    """The measuring rclpy node: publishes states, records plans and commands."""

    def __init__(self, rclpy_mod: object, result: Measurement) -> None:
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand

        from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable, qos_profile_state

        self.result, self.aircraft = result, Aircraft()
        self.node = rclpy_mod.create_node("bench_node_latency")  # type: ignore[attr-defined]
        self._state_type = AircraftState
        self._pub = self.node.create_publisher(AircraftState, "aircraft_state", qos_profile_state())
        self.node.create_subscription(ApproachPath, "approach_path", self._on_path, qos_profile_latched())
        self.node.create_subscription(BankCommand, "bank_command", self._on_command, qos_profile_reliable())
        self._sent_stamps: list[int] = []
        self._sent_times: list[float] = []
        self._last_cmd: tuple[int, float] | None = None
        self.recording = False
        self.plans = 0
        self.node.create_timer(1.0 / STATE_RATE, self._publish)

    def _publish(self) -> None:
        self.aircraft.step(1.0 / STATE_RATE)
        msg = self._state_type()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = "map"
        msg.position.x, msg.position.y, msg.position.z = self.aircraft.x, self.aircraft.y, 500.0
        msg.heading, msg.airspeed, msg.bank_angle = self.aircraft.heading, AIRSPEED, 0.0
        self._sent_stamps.append(_stamp_ns(msg.header.stamp))
        self._sent_times.append(time.perf_counter())
        self._pub.publish(msg)
        if self.recording:
            self.result.states_sent += 1

    def _sent_time(self, stamp: int) -> float | None:
        """Publish time of the state with this stamp (the node's float seconds round it by < 1 us)."""
        i = bisect.bisect_left(self._sent_stamps, stamp - MATCH_NS)
        if i < len(self._sent_stamps) and abs(self._sent_stamps[i] - stamp) <= MATCH_NS:
            return self._sent_times[i]
        return None

    def _on_path(self, msg: object) -> None:
        now = time.perf_counter()
        sent = self._sent_time(_stamp_ns(msg.header.stamp))  # type: ignore[attr-defined]
        self.plans += 1
        self.aircraft.follow(msg.arc_length, msg.x, msg.y, msg.heading)  # type: ignore[attr-defined]
        if not self.recording:
            return
        status = int(msg.status)  # type: ignore[attr-defined]
        self.result.statuses[status] = self.result.statuses.get(status, 0) + 1
        self.result.solve_time.append(float(msg.solve_time))  # type: ignore[attr-defined]
        if sent is None:
            self.result.unmatched += 1
        else:
            self.result.latency.append(now - sent)

    def _on_command(self, msg: object) -> None:
        now, stamp = time.perf_counter(), _stamp_ns(msg.header.stamp)  # type: ignore[attr-defined]
        if self.recording and self._last_cmd is not None:
            self.result.command_stamp_periods.append((stamp - self._last_cmd[0]) * 1e-9)
            self.result.command_recv_periods.append(now - self._last_cmd[1])
        self._last_cmd = (stamp, now)


def _spawn(args: list[str], log: Path) -> subprocess.Popen:
    with open(log, "wb") as out:
        return subprocess.Popen(
            ["homotopy_guidance_node", "--ros-args", *args],
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )


def measure(config: str, extra: list[str], seconds: float, log: Path) -> Measurement:
    """Spawn the node with ``extra`` parameters, wait for its first plan, record for ``seconds``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    result = Measurement(config)
    rclpy.init()
    probe = Probe(rclpy, result)
    executor = SingleThreadedExecutor()
    executor.add_node(probe.node)
    proc = _spawn(extra, log)
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while probe.plans == 0:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"node gave no plan (exit {proc.poll()}); log {log}:\n{log.read_text()[-3000:]}")
            executor.spin_once(timeout_sec=0.01)
        probe.recording = True
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
    finally:
        stop_process_group(proc)
        executor.shutdown()
        probe.node.destroy_node()
        rclpy.try_shutdown()
    return result


def summary(m: Measurement) -> dict[str, object]:
    """Medians, p99 and max in milliseconds."""

    def stats(values: list[float]) -> dict[str, float]:
        if not values:
            return {"n": 0}
        a = 1e3 * np.asarray(values)
        return {
            "n": int(a.size),
            "median_ms": float(np.median(a)),
            "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max()),
            "min_ms": float(a.min()),
        }

    return {
        "config": m.config,
        "states_sent": m.states_sent,
        "plans": len(m.solve_time),
        "unmatched_plans": m.unmatched,
        "statuses": m.statuses,
        "latency": stats(m.latency),
        "node_solve_time": stats(m.solve_time),
        "command_period_by_stamp": stats(m.command_stamp_periods),
        "command_period_by_receipt": stats(m.command_recv_periods),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0, help="recording time per configuration")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--log-dir", type=Path, default=Path("build/bench"))
    args = parser.parse_args(argv)
    dds = isolate_dds(TOOL_DOMAINS)
    args.log_dir.mkdir(parents=True, exist_ok=True)
    out = {"dds": dds, "state_rate_hz": STATE_RATE, "seconds": args.seconds, "runs": []}
    for i, (config, extra) in enumerate(CONFIGS.items()):
        m = measure(config, extra, args.seconds, args.log_dir / f"node_latency_{i}.log")
        out["runs"].append(summary(m))
    text = json.dumps(out, indent=1)
    if args.json:
        args.json.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
