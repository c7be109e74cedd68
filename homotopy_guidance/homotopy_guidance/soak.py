"""Soak of the guidance node (issue 7): many aircraft states at the highest rate it sustains.

Usage (inside ``source ros2_ws/activate``; ``make soak`` does both)::

    python -m homotopy_guidance.soak [--messages 100000] [--out docs/soak.md]

Spawns ``homotopy_guidance_node`` (the installed parameters file, glide downrange) in its own
DDS domain, makes a plan from an engine-out state abeam the runway, then:

1. ramp: publishes ``aircraft_state`` at increasing rates for a few seconds each and keeps
   the highest rate the node *sustains*: the publisher reaches it, the node receives >= 99 %
   of the messages, and bank_command misses <= 5 % of its periods;
2. soak: ``--messages`` states at that rate, RSS of the node sampled every second.

The node reports no receive counter, so delivery is measured with tagged messages: every
``TAG_EVERY``-th state has the unknown frame_id ``soak-tag``, which the node must reject and
count (``rejections`` on /diagnostics); received / sent of the tagged ones is the delivery
ratio (sensor-data QoS is best effort: an overloaded node drops, it does not queue).
The other states fly along the plan at 60 m/s (glide downrange consistent with the height),
lap after lap. A missed command period is a gap > 1.5 / command_rate between consecutive
bank_command header stamps.

The test suite (tests/ros/test_reliability.py) runs a short version through :class:`Driver`.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ament_index_python.packages import get_package_share_directory

from homotopy_guidance.config import settings_from
from homotopy_guidance.params import BY_FIELD, load_params_file, write_params_file
from homotopy_guidance.processes import TOOL_DOMAINS, isolate_dds

CONFIG = Path(get_package_share_directory("homotopy_guidance")) / "config" / "guidance.yaml"
"""The deployed parameters file, as installed (source: homotopy_guidance/config/guidance.yaml)."""
VALUES = {**load_params_file(CONFIG), BY_FIELD["downrange_mode"].name: "glide"}
"""The deployed parameters, with the downrange from the height (a state's own glide budget)."""
SETTINGS = settings_from(VALUES)
CFG = SETTINGS.guidance
COMMAND_RATE = SETTINGS.command_rate
MAX_BANK = CFG.max_bank
MAX_ROLL_RATE = CFG.max_roll_rate
GLIDE_RATIO = CFG.glide_ratio


def node_params(directory: Path) -> Path:
    """VALUES as a params file in ``directory`` (under ``/**``: it applies in any namespace)."""
    return write_params_file(VALUES, Path(directory) / "soak_params.yaml")


def node_args(params_file: Path, namespace: str = "") -> list[str]:
    """The node's arguments: the params file of :func:`node_params`, in ``namespace`` if given."""
    return ["--ros-args", *(["-r", f"__ns:={namespace}"] if namespace else []), "--params-file", str(params_file)]


AIRSPEED = 60.0
LEFT_BASE = (0.0, 4000.0, math.pi, 9000.0)
"""Runway frame (x, y, heading, downrange): abeam on the left, downwind; height = downrange / glide ratio."""
TAG_EVERY = 20
TAG_FRAME = "soak-tag"
MISSED_FACTOR = 1.5
"""A command gap longer than this many periods is a missed period."""
RAMP_RATES = (50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0)
RAMP_SECONDS = 6.0
SUSTAINED_DELIVERY = 0.99
SUSTAINED_MISSED = 0.05
RSS_GROWTH_BOUND = 0.05
MISSED_BOUND = 0.02
"""Soak bound: missed command periods <= 2 % of the expected periods (on a shared 2-core machine
the command timer also waits for the GIL while a plan is computed, and for other processes)."""
WARM_UP_FRACTION = 0.1


def to_enu(xr: float, yr: float, psi_r: float) -> tuple[float, float, float]:
    """Runway frame (threshold at the origin, landing along +x) -> ENU (x, y, heading)."""
    x, y = CFG.threshold.to_enu(xr, yr)
    return float(x), float(y), float(CFG.threshold.heading_to_enu(psi_r))


def set_stamp(msg, t: float) -> None:
    """Header stamp of ``msg`` = t seconds."""
    sec = math.floor(t)
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), min(round((t - sec) * 1e9), 999_999_999)


def state_msg(t: float, scenario: tuple = LEFT_BASE, frame_id: str = "map"):
    """AircraftState of a runway-frame scenario, stamped t."""
    from homotopy_guidance_msgs.msg import AircraftState

    x, y, heading = to_enu(*scenario[:3])
    msg = AircraftState(heading=heading, airspeed=AIRSPEED, bank_angle=0.0)
    msg.position.x, msg.position.y = x, y
    msg.position.z = CFG.runway_elevation + scenario[3] / GLIDE_RATIO
    msg.header.frame_id = frame_id
    set_stamp(msg, t)
    return msg


@dataclass(frozen=True)
class ProcStats:
    """Threads, resident memory (kB) and open file descriptors of a process."""

    threads: int
    rss_kb: int
    fds: int


def proc_stats(pid: int) -> ProcStats:
    """Read /proc/<pid>/status (Threads, VmRSS) and count /proc/<pid>/fd."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value.split()
    return ProcStats(int(fields["Threads"][0]), int(fields["VmRSS"][0]), len(os.listdir(f"/proc/{pid}/fd")))


class Flight:
    """States flying along a plan at AIRSPEED, lap after lap over the first ``lap`` of it."""

    def __init__(self, path, lap: float = 0.6) -> None:
        self.s = np.asarray(path.arc_length)
        self.x, self.y = np.asarray(path.x), np.asarray(path.y)
        self.heading = np.unwrap(np.asarray(path.heading))
        self.downrange = float(path.downrange)
        self.lap = lap * self.downrange

    def state(self, elapsed: float, stamp: float):
        """The state ``elapsed`` seconds into the flight (height = remaining downrange / glide ratio)."""
        from homotopy_guidance_msgs.msg import AircraftState

        s = (elapsed * AIRSPEED) % self.lap
        msg = AircraftState(heading=float(np.interp(s, self.s, self.heading)), airspeed=AIRSPEED, bank_angle=0.0)
        msg.position.x, msg.position.y = float(np.interp(s, self.s, self.x)), float(np.interp(s, self.s, self.y))
        msg.position.z = CFG.runway_elevation + (self.downrange - s) / GLIDE_RATIO
        msg.header.frame_id = "map"
        set_stamp(msg, stamp)
        return msg


@dataclass
class RunResult:
    """What one run at a fixed rate measured."""

    rate: float
    sent: int = 0
    tagged_sent: int = 0
    tagged_received: int = 0
    duration: float = 0.0
    rss: list[tuple[float, int]] = field(default_factory=list)
    before: ProcStats | None = None
    after: ProcStats | None = None
    command_stamps: list[float] = field(default_factory=list)
    receive_times: list[float] = field(default_factory=list)
    load: tuple[float, float] = (math.nan, math.nan)
    """1-minute load average of the machine at the start and the end."""
    loads: list[float] = field(default_factory=list)
    """1-minute load average, sampled with the RSS."""
    bad_commands: int = 0
    statuses: dict[int, int] = field(default_factory=dict)

    @property
    def achieved_rate(self) -> float:
        return self.sent / self.duration if self.duration > 0 else 0.0

    @property
    def delivery(self) -> float:
        return self.tagged_received / self.tagged_sent if self.tagged_sent else math.nan

    @property
    def gaps(self) -> np.ndarray:
        return np.diff(np.asarray(self.command_stamps))

    @property
    def expected_periods(self) -> int:
        stamps = self.command_stamps
        return max(int(round((stamps[-1] - stamps[0]) * COMMAND_RATE)), 0) if len(stamps) > 1 else 0

    @property
    def missed(self) -> int:
        """Command periods missed: periods lost inside gaps longer than MISSED_FACTOR periods."""
        gaps = self.gaps * COMMAND_RATE
        return int(np.sum(np.round(gaps[gaps > MISSED_FACTOR]) - 1))

    def gap_report(self, count: int = 5) -> list[str]:
        """The largest gaps: when, how long, and how late the command after the gap was received
        (a late receipt means the receiving side stalled, not the node's timer)."""
        stamps, received = np.asarray(self.command_stamps), np.asarray(self.receive_times)
        gaps = np.diff(stamps)
        lines = []
        for i in np.argsort(gaps)[::-1][:count]:
            lines.append(
                f"at {stamps[i] - stamps[0]:7.1f} s: gap {1e3 * gaps[i]:6.1f} ms, next command received "
                f"{1e3 * (received[i + 1] - stamps[i + 1]):6.1f} ms after its stamp"
            )
        return lines

    @property
    def node_missed(self) -> int:
        """Missed periods inside gaps after which the command arrived on time (< 1 period late): the
        node's timer, not a stall of the receiving process."""
        stamps, received = np.asarray(self.command_stamps), np.asarray(self.receive_times)
        gaps = np.diff(stamps) * COMMAND_RATE
        late = (received[1:] - stamps[1:]) * COMMAND_RATE
        mask = (gaps > MISSED_FACTOR) & (late < 1.0)
        return int(np.sum(np.round(gaps[mask]) - 1))

    @property
    def missed_fraction(self) -> float:
        return self.missed / self.expected_periods if self.expected_periods else math.nan

    def rss_growth(self, warm_up: float = WARM_UP_FRACTION) -> tuple[int, int, float]:
        """(RSS at the end of the warm-up, final RSS, relative growth) in kB."""
        t_warm = self.rss[0][0] + warm_up * (self.rss[-1][0] - self.rss[0][0])
        warm = next(kb for t, kb in self.rss if t >= t_warm)
        final = self.rss[-1][1]
        return warm, final, (final - warm) / warm

    def is_sustained(self) -> bool:
        return (
            self.achieved_rate >= 0.95 * self.rate
            and self.delivery >= SUSTAINED_DELIVERY
            and self.missed_fraction <= SUSTAINED_MISSED
        )


class Driver:
    """The test side: publishes states, collects bank_command and the node's rejection counter."""

    def __init__(self, node, executor, pid: int, namespace: str = "") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from homotopy_guidance_msgs.msg import AircraftState, BankCommand

        self.node, self.executor, self.pid = node, executor, pid
        self.ns, self.node_name = namespace, f"{namespace}/homotopy_guidance"
        self.publisher = node.create_publisher(AircraftState, f"{namespace}/aircraft_state", 10)
        self.rejections = -1
        self.commands: list = []
        self.received: list[float] = []
        """Receive time (time.time()) of each of ``commands``."""
        node.create_subscription(BankCommand, f"{namespace}/bank_command", self._on_command, 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 100)

    def _on_command(self, msg) -> None:
        self.commands.append(msg)
        self.received.append(time.time())

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.hardware_id == self.node_name:
                values = {kv.key: kv.value for kv in status.values}
                self.rejections = max(self.rejections, int(values["rejections"]))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def run(self, flight: Flight, rate: float, count: int, sample_period: float = 1.0) -> RunResult:
        """Publish ``count`` states at ``rate`` (every TAG_EVERY-th tagged), sampling the node's RSS."""
        result = RunResult(rate=rate, before=proc_stats(self.pid))
        load0 = os.getloadavg()[0]
        # The counter changes only on rejections: its last value is current (only tags are rejected).
        rejections0, n_cmd = self.rejections, len(self.commands)
        if rejections0 < 0:
            raise RuntimeError("no /diagnostics from the node yet")
        start = time.perf_counter()
        next_sample = start
        while result.sent < count:
            now = time.perf_counter()
            due = min(count, int((now - start) * rate) + 1)
            for _ in range(min(due - result.sent, 200)):
                self._publish_one(flight, result, now - start)
            if now >= next_sample:
                result.rss.append((now - start, proc_stats(self.pid).rss_kb))
                result.loads.append(os.getloadavg()[0])
                next_sample += sample_period
            self.executor.spin_once(timeout_sec=0.0)
            ahead = start + result.sent / rate - time.perf_counter()
            if ahead > 0:
                time.sleep(min(ahead, 0.001))
        result.duration = time.perf_counter() - start
        result.rss.append((result.duration, proc_stats(self.pid).rss_kb))
        self.spin_for(0.1)  # commands in flight
        n_end = len(self.commands)
        self.spin_for(1.2)  # the rejections of the last tags reach a periodic diagnostics message
        result.after = proc_stats(self.pid)
        result.load = (load0, os.getloadavg()[0])
        result.tagged_received = self.rejections - rejections0
        self._commands_between(n_cmd, n_end, result)
        return result

    def _publish_one(self, flight: Flight, result: RunResult, elapsed: float) -> None:
        msg = flight.state(elapsed, time.time())
        if result.sent % TAG_EVERY == TAG_EVERY - 1:
            msg.header.frame_id = TAG_FRAME
            result.tagged_sent += 1
        self.publisher.publish(msg)
        result.sent += 1

    def _commands_between(self, first: int, end: int, result: RunResult) -> None:
        for c, received in zip(self.commands[first:end], self.received[first:end], strict=True):
            result.command_stamps.append(c.header.stamp.sec + c.header.stamp.nanosec * 1e-9)
            result.receive_times.append(received)
            result.statuses[c.status] = result.statuses.get(c.status, 0) + 1
            values = (c.bank_angle, c.bank_rate, c.remaining_downrange)
            if not (
                all(math.isfinite(v) for v in values)
                and abs(c.bank_angle) <= MAX_BANK
                and abs(c.bank_rate) <= MAX_ROLL_RATE
            ):
                result.bad_commands += 1


def first_plan(node, executor, driver: Driver, timeout: float = 60.0):
    """Publish the LEFT_BASE state at 10 Hz until the node latches an OK approach_path; return it."""
    from homotopy_guidance_msgs.msg import ApproachPath

    from homotopy_guidance.qos import qos_profile_latched

    paths: list = []
    node.create_subscription(ApproachPath, f"{driver.ns}/approach_path", paths.append, qos_profile_latched())
    deadline, next_pub = time.monotonic() + timeout, 0.0
    while not (paths and paths[-1].status == ApproachPath.STATUS_OK and driver.rejections >= 0):
        if time.monotonic() > deadline:
            raise RuntimeError("no OK approach_path from the node")
        if time.monotonic() >= next_pub:
            driver.publisher.publish(state_msg(time.time()))
            next_pub = time.monotonic() + 0.1
        executor.spin_once(timeout_sec=0.02)
    return paths[-1]


def ramp(driver: Driver, flight: Flight, rates=RAMP_RATES, seconds: float = RAMP_SECONDS) -> list[RunResult]:
    """Runs at increasing rates until one is not sustained (that one included)."""
    results = []
    for rate in rates:
        result = driver.run(flight, rate, int(rate * seconds))
        results.append(result)
        print(
            f"ramp {rate:7.0f} Hz: achieved {result.achieved_rate:7.0f} Hz, delivery {result.delivery:.3f}, "
            f"missed {result.missed}/{result.expected_periods}",
            flush=True,
        )
        if not result.is_sustained():
            break
    return results


def highest_sustained(results: list[RunResult]) -> float:
    sustained = [r.rate for r in results if r.is_sustained()]
    return max(sustained) if sustained else results[0].rate


def isolated_env() -> dict[str, str]:
    """This environment in a DDS domain of its own (homotopy_guidance.processes.isolate_dds)."""
    isolate_dds(TOOL_DOMAINS)
    return dict(os.environ, PYTHONUNBUFFERED="1")


def summary_lines(ramp_results: list[RunResult], soak: RunResult, command: str) -> list[str]:
    """docs/soak.md."""
    warm, final, growth = soak.rss_growth()
    peak = max(kb for _, kb in soak.rss)
    gaps = soak.gaps
    lines = [
        "# Guidance node soak",
        "",
        f"Measured {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC on {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}; node and publisher on the same machine.",
        "",
        f"Command: `{command}` (`make soak`). Node: `homotopy_guidance_node --ros-args --params-file "
        f"homotopy_guidance/config/guidance.yaml` with `{BY_FIELD['downrange_mode'].name}: glide`.",
        "Method: see the docstring of `homotopy_guidance/soak.py` (tagged unknown-frame states measure delivery).",
        "",
        "## Ramp (highest sustained rate)",
        "",
        "| target [Hz] | achieved [Hz] | delivered (tagged) | missed command periods | sustained |",
        "|---:|---:|---:|---:|:---:|",
    ]
    for r in ramp_results:
        lines.append(
            f"| {r.rate:.0f} | {r.achieved_rate:.0f} | {r.tagged_received}/{r.tagged_sent} "
            f"({r.delivery:.3f}) | {r.missed}/{r.expected_periods} | {'yes' if r.is_sustained() else 'no'} |"
        )
    lines += [
        "",
        f"Sustained: >= 95 % of the target rate reached, >= {SUSTAINED_DELIVERY:.0%} delivered, "
        f"<= {SUSTAINED_MISSED:.0%} command periods missed.",
        "",
        "## Soak",
        "",
        "| quantity | value | bound |",
        "|---|---:|---:|",
        f"| states sent | {soak.sent} in {soak.duration:.1f} s ({soak.achieved_rate:.0f} Hz, "
        f"target {soak.rate:.0f}) | |",
        f"| delivered (tagged, 1 in {TAG_EVERY}) | {soak.tagged_received}/{soak.tagged_sent} ({soak.delivery:.4f}) | |",
        f"| RSS after warm-up ({WARM_UP_FRACTION:.0%}) -> end | {warm / 1024:.1f} -> {final / 1024:.1f} MiB "
        f"({growth:+.2%}); peak {peak / 1024:.1f} MiB | < {RSS_GROWTH_BOUND:.0%} |",
        f"| threads before -> after | {soak.before.threads} -> {soak.after.threads} | |",
        f"| file descriptors before -> after | {soak.before.fds} -> {soak.after.fds} | |",
        f"| bank_command received | {len(soak.command_stamps)} (expected periods {soak.expected_periods}) | |",
        f"| missed command periods (gap > {MISSED_FACTOR} / command_rate) | {soak.missed} "
        f"({soak.missed_fraction:.2%}) | <= {MISSED_BOUND:.0%} |",
        f"| of which the node's timer (next command received < 1 period after its stamp) | {soak.node_missed} | |",
        f"| largest command gap | {1e3 * float(np.max(gaps)):.1f} ms (period {1e3 / COMMAND_RATE:.0f} ms) | |",
        f"| non-finite or out-of-limit commands | {soak.bad_commands} | 0 |",
        f"| command statuses | {dict(sorted(soak.statuses.items()))} | |",
        f"| machine load average (1 min) at start -> end (max) | {soak.load[0]:.2f} -> {soak.load[1]:.2f} "
        f"({max(soak.loads, default=math.nan):.2f}) | |",
        "",
        f"Result: **{'PASS' if verdict(soak) else 'FAIL'}**.",
        "",
        "Largest command gaps (command stamps are the node's clock at publication):",
        "",
        *[f"- {line}" for line in soak.gap_report()],
        "",
    ]
    return lines


def verdict(soak: RunResult) -> bool:
    """The soak's bounds: RSS growth, missed command periods, no bad command."""
    return soak.rss_growth()[2] < RSS_GROWTH_BOUND and soak.missed_fraction <= MISSED_BOUND and soak.bad_commands == 0


def main(argv: list[str] | None = None) -> int:
    """``make soak``: ramp, soak, report; exit status 1 if a bound is exceeded."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--out", type=Path, default=Path("docs") / "soak.md")
    parser.add_argument("--rate", type=float, default=0.0, help="skip the ramp: soak at this rate (Hz)")
    args = parser.parse_args(argv)
    env = isolated_env()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    build = Path("build")
    build.mkdir(exist_ok=True)
    log = open(build / "soak-node.log", "wb")  # noqa: SIM115 -- the node's output for the whole run
    process = subprocess.Popen(["homotopy_guidance_node", *node_args(node_params(build))], env=env, stdout=log,
                               stderr=subprocess.STDOUT)
    rclpy.init()
    node = rclpy.create_node(f"soak_{uuid.uuid4().hex[:8]}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        driver = Driver(node, executor, process.pid)
        flight = Flight(first_plan(node, executor, driver))
        ramp_results = ramp(driver, flight) if not args.rate else []
        rate = args.rate or highest_sustained(ramp_results)
        print(f"soak: {args.messages} states at {rate:.0f} Hz", flush=True)
        soak = driver.run(flight, rate, args.messages)
        if process.poll() is not None:
            raise RuntimeError(f"the node exited with {process.returncode}")
    finally:
        process.send_signal(2)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    command = " ".join(["python -m homotopy_guidance.soak", *(sys.argv[1:] if argv is None else argv)])
    lines = summary_lines(ramp_results, soak, command)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if verdict(soak) else 1


if __name__ == "__main__":
    sys.exit(main())
