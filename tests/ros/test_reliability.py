"""Reliability of homotopy_guidance_node at volume, over real DDS, the node in its own process (issue 7).

What is shown (the functional cases are in test_node.py; these are about volume and abuse):
  fuzz       >= 10,000 seeded hostile/valid aircraft_state and odom messages, lock-step and in
             bursts: the node stays active, every command finite and limited, every rejection
             counted and reported on /diagnostics, a valid state afterwards planned correctly;
  params     seeded invalid parameter sets through both services: rejected with a reason,
             nothing changed;
  faults     seeded states the planner refuses (downrange below D, or just above it with no
             verified path): never OK, the plan in force stands; solver.steps = 1 set live
             still gives a verified plan within the (smaller) bound the node reports;
  stale      repeated input dropouts: STALE within two input_timeouts, wings level, recovery;
  lifecycle  5 + 100 configure/activate/deactivate/cleanup cycles: threads, fds, RSS bounded;
  soak       5,000 states at a high rate: RSS growth and missed command periods bounded.

The node runs on the deployed parameters file (homotopy_guidance/config/guidance.yaml) with
``downrange.mode: glide``: in fixed mode the downrange of a replan is what remains of the plan
in force, so after a fuzzed state was planned a valid state elsewhere could be infeasible; in
glide mode every state carries its own downrange (its height) and is planned on its own.
Every phase has a message count (asserted to have been sent) and a time budget (asserted).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from ros_helpers import GuidanceProbe, RosProcess, RosTestNode, parameter, seconds

import homotopy_core as hc
from homotopy_guidance import soak  # the long soak (make soak); its Driver runs the short one here
from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.conversions import odometry_to_sample
from homotopy_guidance.params import PARAMS
from homotopy_guidance.planner import Planner, StateSample, Status
from homotopy_guidance.qos import qos_profile_latched

CFG = soak.CFG
RUNWAY_X, RUNWAY_Y, RUNWAY_COURSE = CFG.threshold.x, CFG.threshold.y, CFG.threshold.course
ELEVATION, ENVELOPE = CFG.runway_elevation, CFG.envelope_radius
INPUT_TIMEOUT, COMMAND_RATE = soak.SETTINGS.input_timeout, soak.COMMAND_RATE
MAX_BANK, MAX_ROLL_RATE, GLIDE_RATIO = soak.MAX_BANK, soak.MAX_ROLL_RATE, soak.GLIDE_RATIO
NODE_NAME = "/homotopy_guidance"
OK, NOT_CONVERGED, INFEASIBLE, INVALID_INPUT, STALE, NO_PLAN = (
    BankCommand.STATUS_OK, BankCommand.STATUS_NOT_CONVERGED, BankCommand.STATUS_INFEASIBLE,
    BankCommand.STATUS_INVALID_INPUT, BankCommand.STATUS_STALE, BankCommand.STATUS_NO_PLAN)
LEFT_BASE = soak.LEFT_BASE
RIGHT_BASE = (0.0, -4000.0, math.pi, 9000.0)
STRAIGHT_IN = (-6000.0, 0.0, 0.0, 6500.0)
CROSSING = (-5000.0, 2000.0, -0.5, 6500.0)
FIG1 = (-3000.0, -1500.0, 3 * math.pi / 4, 6000.0)
"""The seed's Fig. 1 in metres: converges with the default solver.steps, not with 1."""
VALID = (LEFT_BASE, RIGHT_BASE, STRAIGHT_IN, CROSSING)
"""Engine-out states in the envelope (runway frame x, y, heading, downrange = glide height budget)."""
HOSTILE = (math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324, -5e-324, 0.0, -0.0, 1e154, 1e-300)
"""Values put in float fields: NaN, infinities, huge (1e154: its square overflows in the bank conversion), denormal."""
SEED = 20261214


def state_msg(t: float, scenario: tuple = LEFT_BASE, frame_id: str = "map") -> AircraftState:
    """AircraftState of a runway-frame scenario stamped t (60 m/s, height = downrange / glide ratio)."""
    return soak.state_msg(t, scenario, frame_id)


def odom_msg(t: float, scenario: tuple = LEFT_BASE, q_scale: float = 1.0) -> Odometry:
    """Odometry of a scenario (REP-105: pose in map, twist in the body frame; |twist| = 60 m/s)."""
    s = state_msg(t, scenario)
    msg = Odometry(child_frame_id="base_link")
    msg.header = s.header
    p = msg.pose.pose
    p.position = s.position
    p.orientation.w, p.orientation.z = q_scale * math.cos(s.heading / 2), q_scale * math.sin(s.heading / 2)
    msg.twist.twist.linear.x, msg.twist.twist.linear.z = 48.0, -36.0
    return msg


def assert_ends_at_threshold(path: ApproachPath) -> None:
    """A correct plan: ends at the threshold, along the runway course, finite, within the bank limit."""
    assert path.status == OK, path.message
    assert len(path.x) > 10 and np.all(np.isfinite(path.x)) and np.all(np.isfinite(path.bank_angle))
    assert math.hypot(path.x[-1] - RUNWAY_X, path.y[-1] - RUNWAY_Y) < 1.0
    assert abs(math.remainder(path.heading[-1] - RUNWAY_COURSE, 2 * math.pi)) < 1e-3
    assert max(abs(b) for b in path.bank_angle) <= MAX_BANK


# --- the probe ----------------------------------------------------------------------------


class Probe(GuidanceProbe):
    """The node's outputs, its /diagnostics as dicts (values, level, message, stamp) with its rejection
    counter and reasons, and publishers to it."""

    def __init__(self, helper: RosTestNode, process: RosProcess, ns: str = "") -> None:
        super().__init__(helper, process, ns, command_depth=100)
        self.diagnostics: list[dict] = []
        self.rejections = -1
        self.reason_at: dict[int, str] = {}
        """rejections count -> last rejection reason, from the first diagnostics message with that count."""
        self.reasons_seen: set[str] = set()

    def on_status(self, status: DiagnosticStatus, stamp: float) -> None:
        values = {kv.key: kv.value for kv in status.values}
        values["level"], values["message"], values["stamp"] = status.level, status.message, stamp
        self.diagnostics.append(values)
        count = int(values["rejections"])
        self.rejections = max(self.rejections, count)
        self.reason_at.setdefault(count, values["last rejection"])
        self.reasons_seen.add(values["last rejection"])

    def drive(self, make: Callable[[float], object], until: Callable[[], object], what: str,
              timeout: float = 15.0, period: float = 0.05) -> object:
        return super().drive(make, until, what, timeout, period)

    def plan_after(self, t0: float, status: int | None = OK) -> ApproachPath | None:
        """Newest approach_path planned from a state stamped at or after t0 (by default OK)."""
        return super().plan_after(t0, status)

    def settle(self, scenario: tuple = LEFT_BASE) -> ApproachPath:
        """Drive a valid scenario until it is planned OK and commanded OK; the plan."""
        return super().settle(lambda t: state_msg(t, scenario), f"an OK plan of {scenario}", OK)

    def lifecycle_state(self) -> str:
        """Label of the node's lifecycle state (~/get_state)."""
        client = self.helper.node.create_client(GetState, f"{self.node_name}/get_state")
        try:
            return self.helper.call(client, GetState.Request(), processes=[self.process]).current_state.label
        finally:
            self.helper.node.destroy_client(client)


@pytest.fixture(scope="module")
def probe(ros_env, tmp_path_factory, rclpy_context):
    """One node process on the deployed parameters (glide downrange) for fuzz, params, faults and stale."""
    import uuid

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    directory = tmp_path_factory.mktemp("reliability")
    process = RosProcess("homotopy_guidance_node", soak.node_args(soak.node_params(directory)), ros_env,
                         directory / "homotopy_guidance_node.log")
    node = Node(f"test_rel_{uuid.uuid4().hex[:8]}", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    p = Probe(RosTestNode(node, executor), process)
    p.wait(lambda: p.commands, "the first bank_command of the node", timeout=60.0)
    p.settle(LEFT_BASE)
    yield p
    executor.shutdown()
    node.destroy_node()
    assert process.stop() == 0, process.output()


def assert_outputs_sane(probe: Probe) -> None:
    """Every command finite and limited; every approach_path's arrays finite; no failed planning cycle."""
    for c in probe.commands:
        assert math.isfinite(c.bank_angle) and math.isfinite(c.bank_rate) and math.isfinite(c.remaining_downrange), c
        assert abs(c.bank_angle) <= MAX_BANK + 1e-12 and abs(c.bank_rate) <= MAX_ROLL_RATE + 1e-12, c
    for p in probe.paths:
        arrays = (p.arc_length, p.x, p.y, p.heading, p.curvature, p.curvature_rate, p.bank_angle)
        assert all(np.all(np.isfinite(a)) for a in arrays), p.message
        if p.status == OK:
            assert math.isfinite(p.downrange) and math.isfinite(p.cost) and np.max(np.abs(p.bank_angle)) <= MAX_BANK
    output = probe.process.output()
    assert "planning cycle failed" not in output and "Traceback" not in output, output[-3000:]


# --- fuzzing: the generator and its oracle ------------------------------------------------

STATE_FIELDS = ("position.x", "position.y", "position.z", "heading", "airspeed", "bank_angle")
ODOM_FIELDS = ("pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z",
               "pose.pose.orientation.w", "pose.pose.orientation.x", "pose.pose.orientation.y",
               "pose.pose.orientation.z", "twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.linear.z",
               "twist.twist.angular.x", "twist.twist.angular.y", "twist.twist.angular.z")
BAD_FRAMES = ("", "odom", "MAP", "map ", "earth", "map/base_link")
KINDS = {  # kind: weight
    "valid": 20, "fields": 30, "covariance": 4, "airspeed": 8, "quaternion": 8, "frame": 8, "stamp": 12,
    "envelope": 6, "scaled_quaternion": 4,
}


def set_field(msg, dotted: str, value: float) -> None:
    """``msg.<dotted> = value``."""
    *path, name = dotted.split(".")
    target = msg
    for part in path:
        target = getattr(target, part)
    setattr(target, name, value)


def stamp_at(msg, t: float) -> None:
    """Header stamp of ``msg`` = t seconds."""
    soak.set_stamp(msg, t)


@dataclass
class Fuzzer:
    """Seeded generator of hostile and valid messages; ``floor`` is a stamp the node has certainly accepted."""

    rng: np.random.Generator
    floor: float

    def message(self, t: float, topic: str | None = None) -> AircraftState | Odometry:
        """One message of a random kind, stamped t unless the kind is about stamps."""
        kinds = list(KINDS)
        weights = np.array([KINDS[k] for k in kinds], dtype=float)
        kind = kinds[self.rng.choice(len(kinds), p=weights / weights.sum())]
        odom = topic == "odom" if topic else bool(self.rng.integers(2))
        scenario = VALID[self.rng.integers(len(VALID))]
        msg = odom_msg(t, scenario) if odom else state_msg(t, scenario)
        getattr(self, f"_{kind}")(msg, odom, t)
        return msg

    def _pick(self, values):
        """One of ``values``."""
        return values[self.rng.integers(len(values))]

    def _valid(self, msg, odom, t) -> None:
        """Leave the valid message as it is."""

    def _fields(self, msg, odom, t) -> None:
        """1 to 3 float fields the node reads (or ignores: angular twist) set to HOSTILE values."""
        names = ODOM_FIELDS if odom else STATE_FIELDS
        for i in self.rng.choice(len(names), size=int(self.rng.integers(1, 4)), replace=False):
            set_field(msg, names[i], float(self._pick(HOSTILE)))

    def _covariance(self, msg, odom, t) -> None:
        """A hostile value in each covariance matrix (ignored by the node: accepted)."""
        if odom:
            for cov in (msg.pose.covariance, msg.twist.covariance):
                cov[int(self.rng.integers(36))] = float(self._pick(HOSTILE))
        else:
            self._fields(msg, odom, t)

    def _airspeed(self, msg, odom, t) -> None:
        """Zero, negative or denormal airspeed (odom: a zero twist, or a denormal one whose horizontal
        part in ENU rounds to 0 or stays denormal: rejected, or planned and failing)."""
        if odom:
            v = msg.twist.twist.linear
            v.x, v.y, v.z = (0.0, 0.0, 0.0) if self.rng.integers(2) else (5e-324, -5e-324, 0.0)
        else:
            msg.airspeed = float(self._pick((0.0, -0.0, -60.0, -1e300, -5e-324)))

    def _quaternion(self, msg, odom, t) -> None:
        """Zero, denormal, overflowing, NaN or infinite quaternion."""
        if not odom:
            return self._fields(msg, odom, t)
        value = float(self._pick((0.0, 5e-324, 1e300, math.nan, math.inf)))
        q = msg.pose.pose.orientation
        q.w, q.x, q.y, q.z = value, value, value, value
        return None

    def _scaled_quaternion(self, msg, odom, t) -> None:
        """Non-unit but valid quaternion (normalised by the node)."""
        if odom:
            q = msg.pose.pose.orientation
            k = float(10.0 ** self.rng.uniform(-3, 3))
            q.w, q.z = q.w * k, q.z * k

    def _frame(self, msg, odom, t) -> None:
        """Empty or unknown frame_id."""
        msg.header.frame_id = str(self._pick(BAD_FRAMES))

    def _stamp(self, msg, odom, t) -> None:
        """Stamp before the floor, far in the future, before 1970, or with nanosec >= 1e9."""
        choice = int(self.rng.integers(4))
        if choice == 0:
            stamp_at(msg, self.floor - 10.0 - float(self.rng.uniform(0, 1e6)))  # backwards
        elif choice == 1:
            stamp_at(msg, t + float(self.rng.choice((5.0, 3600.0, 1e6))))  # far in the future
        elif choice == 2:
            msg.header.stamp.sec, msg.header.stamp.nanosec = -int(self.rng.integers(1, 1000)), 0  # before 1970
        else:
            msg.header.stamp.nanosec = 4_000_000_000  # nanosec beyond one second: 4 s in the future

    def _envelope(self, msg, odom, t) -> None:
        """Position beyond envelope.radius, or (within 1 m) at the threshold."""
        p = msg.pose.pose.position if odom else msg.position
        if self.rng.integers(2):
            angle = float(self.rng.uniform(0, 2 * math.pi))
            r = ENVELOPE * float(self.rng.uniform(1.01, 100.0))
            p.x, p.y = RUNWAY_X + r * math.cos(angle), RUNWAY_Y + r * math.sin(angle)
        else:
            p.x, p.y = RUNWAY_X + float(self.rng.uniform(-0.5, 0.5)), RUNWAY_Y + float(self.rng.uniform(-0.5, 0.5))


def values_of(msg) -> tuple[str, tuple]:
    """(orientation problem or '', (stamp, frame, x, y, z, heading, speed, bank)) as the spec reads a message."""
    if isinstance(msg, Odometry):
        q = msg.pose.pose.orientation
        quat = (q.w, q.x, q.y, q.z)
        if not all(math.isfinite(v) for v in quat):
            return "non-finite orientation", ()
        norm = math.sqrt(sum(v * v for v in quat))
        if not (norm > 1e-9 and math.isfinite(norm)):
            return "orientation quaternion", ()
        # ground track and horizontal speed of the twist rotated into ENU (tests/ros/test_conversions.py)
        s, p = odometry_to_sample(msg), msg.pose.pose.position
        speed, heading, bank = s.airspeed, s.heading, s.bank
    else:
        p, speed, heading, bank = msg.position, msg.airspeed, msg.heading, msg.bank_angle
    return "", (seconds(msg.header.stamp), msg.header.frame_id, p.x, p.y, p.z, heading, speed, bank)


def expected_rejection(msg, latest: float, now: float) -> str:
    """The reason (a substring) the node must reject ``msg`` for, or '' if it must accept it.

    ``latest``: stamp of the newest sample the node accepted; ``now``: a lower bound of the
    node's clock when it receives the message.
    """
    problem, values = values_of(msg)
    if problem:
        return problem
    stamp, frame, x, y, z, heading, speed, bank = values
    if not all(math.isfinite(v) for v in (stamp, x, y, z, heading, speed, bank)):
        return "non-finite field"
    if frame != "map":
        return "unknown frame_id"
    if not speed > 0.0:
        return "not positive"
    distance = math.hypot(x - RUNWAY_X, y - RUNWAY_Y)
    if distance > ENVELOPE:
        return "beyond the envelope"
    if distance < 1.0:
        return "at the threshold"
    if stamp < latest:
        return "went backwards"
    if stamp > now + 1.0:
        return "in the future"
    return ""


@dataclass
class Tally:
    """What a fuzz phase sent and what the node counted."""

    sent: dict[str, int] = field(default_factory=lambda: {"aircraft_state": 0, "odom": 0})
    expected_rejections: int = 0
    lower_bound: int = 0
    counted: int = 0
    reasons_checked: int = 0
    reason_mismatches: list[str] = field(default_factory=list)
    resent: int = 0
    duplicates: int = 0
    """Messages sent again after a timeout whose first copy was counted too (late, not lost)."""
    burst_rates: list[float] = field(default_factory=list)

    @property
    def total(self) -> int:
        """Messages sent on both topics."""
        return sum(self.sent.values())

    def count(self, msg) -> None:
        """One more message sent on its topic."""
        self.sent["odom" if isinstance(msg, Odometry) else "aircraft_state"] += 1


LOCKSTEP_MESSAGES = 3000
LOCKSTEP_SEGMENT = 50
BURSTS, BURST_SIZE = 20, 400
READER_DEPTH = 5
"""Reader history of the node's sensor-data subscriptions (qos_profile_sensor_data: KEEP_LAST 5)."""
FUZZ_BUDGET = 150.0  # s, both phases


def lockstep_phase(probe: Probe, fuzzer: Fuzzer, n: int) -> Tally:
    """Messages one at a time; after each one the node must reject, wait for its count on /diagnostics.

    Segments of LOCKSTEP_SEGMENT messages on one topic, each ending with a rejected message, so
    that at a topic switch both queues are drained and the oracle knows the node's latest stamp
    exactly: then the count is exact, and so is the reason of every rejection.
    """
    tally, latest, base = Tally(), fuzzer.floor, probe.rejections
    for i in range(n):
        topic = "odom" if (i // LOCKSTEP_SEGMENT) % 2 else "aircraft_state"
        now = time.time()
        msg = fuzzer.message(now, topic)
        last_of_segment = i % LOCKSTEP_SEGMENT == LOCKSTEP_SEGMENT - 1
        while last_of_segment and not expected_rejection(msg, latest, now):
            msg = fuzzer.message(now, topic)
        reason = expected_rejection(msg, latest, now)
        probe.publish(msg)
        tally.count(msg)
        if not reason:
            latest = max(latest, seconds(msg.header.stamp))
            continue
        tally.expected_rejections += 1
        target = base + tally.duplicates + tally.expected_rejections
        check_reason(probe, target, reason, tally, await_count(probe, msg, target, tally))
        tally.duplicates += probe.rejections - target
    tally.counted = probe.rejections - base - tally.duplicates
    tally.lower_bound = tally.expected_rejections
    return tally


def await_count(probe: Probe, msg, target: int, tally: Tally) -> int:
    """Spin until the node has counted ``target`` rejections; publish again (at most twice) if the
    message seems lost (best effort). Returns how many copies beyond the first the node counted
    (a copy sent again may only have been late): 0 unless it was sent again."""
    for attempt in range(3):
        try:
            probe.wait(lambda: probe.rejections >= target, f"rejection #{target}", timeout=1.5)
            break
        except AssertionError:
            if attempt == 2:
                raise
            probe.publish(msg)
            tally.resent += 1
    if attempt:
        probe.helper.spin_for(1.0)  # any copy still in flight
    extra = probe.rejections - target
    assert 0 <= extra <= attempt, f"{probe.rejections} rejections counted, {target} expected after {msg}"
    return extra


def check_reason(probe: Probe, count: int, reason: str, tally: Tally, copies: int = 0) -> None:
    """The diagnostics messages that first carried ``count`` (.. + ``copies``) rejections give the reason."""
    for c in range(count, count + copies + 1):
        got = probe.reason_at.get(c)
        if got is None:
            continue  # that diagnostics message was overwritten on our side; the count was still exact
        tally.reasons_checked += c == count
        if reason not in got:
            tally.reason_mismatches.append(f"#{c}: expected {reason!r}, reported {got!r}")


def burst_phase(probe: Probe, fuzzer: Fuzzer, bursts: int, size: int) -> Tally:
    """Bursts of ``size`` messages on both topics as fast as rclpy publishes, each followed by a drain.

    Best effort: the node may drop messages of a burst it cannot keep up with, so the count
    per burst is bounded: at most the rejections the burst should cause (no valid message
    is ever rejected, none counted twice), at least those among the last READER_DEPTH messages
    of each topic (kept in the reader history until taken: nothing newer arrives before the
    drain). Valid messages of a burst share one stamp, so processing order between the two
    topics cannot make one of them "go backwards".
    """
    tally = Tally()
    for b in range(bursts):
        t = time.time()
        msgs = [fuzzer.message(t) for _ in range(size)]
        reasons = [expected_rejection(m, fuzzer.floor, t) for m in msgs]
        before = probe.rejections
        start = time.perf_counter()
        for m in msgs:
            probe.publish(m)
        tally.burst_rates.append(size / (time.perf_counter() - start))
        for m in msgs:
            tally.count(m)
        markers = drain(probe, b)
        counted = probe.rejections - before - markers
        expected, lower = sum(map(bool, reasons)), tail_rejections(msgs, reasons)
        assert lower <= counted <= expected, f"burst {b}: counted {counted}, bounds [{lower}, {expected}]"
        tally.expected_rejections += expected
        tally.lower_bound += lower
        tally.counted += counted
    return tally


def tail_rejections(msgs: list, reasons: list[str]) -> int:
    """Rejections among the last READER_DEPTH messages of each topic."""
    tails = {True: [], False: []}
    for m, r in zip(reversed(msgs), reversed(reasons), strict=True):
        tail = tails[isinstance(m, Odometry)]
        if len(tail) < READER_DEPTH:
            tail.append(bool(r))
    return sum(tails[True]) + sum(tails[False])


def drain(probe: Probe, b: int) -> int:
    """Wait until the node is quiet, then one rejected marker per topic, each awaited by its reason.

    Returns how many markers the node counted (a marker lost on the way is sent again; the
    count of a reason is read from the diagnostics message that first carried that count)."""
    quiet_since, last = time.monotonic(), probe.rejections
    while time.monotonic() - quiet_since < 0.3:
        probe.helper.spin_for(0.05)
        if probe.rejections != last:
            quiet_since, last = time.monotonic(), probe.rejections
    start, tags = last, []
    for topic in ("aircraft_state", "odom"):
        tag = f"drain-{b}-{topic}"
        marker = odom_msg(time.time()) if topic == "odom" else state_msg(time.time())
        marker.header.frame_id = tag
        tags.append(tag)
        for attempt in range(3):
            probe.publish(marker)
            try:
                probe.wait(lambda tag=tag: any(tag in r for r in probe.reasons_seen), f"marker {tag}", timeout=1.5)
                break
            except AssertionError:
                if attempt == 2:
                    raise
    probe.helper.spin_for(0.05)
    return sum(1 for c in range(start + 1, probe.rejections + 1) if any(t in probe.reason_at.get(c, "") for t in tags))


def test_fuzzed_inputs_never_produce_an_invalid_command(probe):
    """>= 10,000 seeded messages on aircraft_state and odom; the node survives, reports, and plans afterwards."""
    t_start = time.monotonic()
    fuzzer = Fuzzer(np.random.default_rng(SEED), floor=seconds(probe.plan_after(0.0).header.stamp))
    n_cmd = len(probe.commands)
    lock = lockstep_phase(probe, fuzzer, LOCKSTEP_MESSAGES)
    burst = burst_phase(probe, fuzzer, BURSTS, BURST_SIZE)
    elapsed = time.monotonic() - t_start
    sent = {k: lock.sent[k] + burst.sent[k] for k in lock.sent}
    print(f"\nfuzz: sent {sent} in {elapsed:.1f} s; lock-step rejections {lock.counted}/{lock.expected_rejections} "
          f"(resent {lock.resent}, {lock.duplicates} of them counted twice, reasons checked {lock.reasons_checked}); "
          f"bursts counted {burst.counted} in "
          f"[{burst.lower_bound}, {burst.expected_rejections}], burst rate {np.median(burst.burst_rates):.0f} msg/s")
    probe.process.check_alive()
    assert_outputs_sane(probe)
    assert sum(sent.values()) >= 10_000 and min(sent.values()) >= 3000, sent
    assert elapsed < FUZZ_BUDGET, elapsed
    assert lock.counted == lock.expected_rejections and lock.resent <= 0.01 * lock.total
    assert lock.reasons_checked >= 0.9 * lock.expected_rejections and not lock.reason_mismatches, \
        lock.reason_mismatches[:10]
    assert burst.lower_bound <= burst.counted <= burst.expected_rejections
    assert min(burst.burst_rates) > 20 * COMMAND_RATE  # far above the planning and command rates
    assert probe.lifecycle_state() == "active"
    assert len(probe.commands) - n_cmd >= 0.5 * elapsed * COMMAND_RATE
    t0 = time.time()
    plan = probe.drive(lambda t: state_msg(t, RIGHT_BASE), lambda: probe.plan_after(t0), "a plan after the fuzz")
    assert_ends_at_threshold(plan)
    # the energy balance: the plan spends the height down to the reserve above the arrival height
    assert plan.turn_direction == -1 and plan.height_margin == pytest.approx(node_config().reserve, abs=1.0)


# --- parameter fuzzing -------------------------------------------------------------------

RANGES = {  # name: (low, high, type) of the declared ranges of the live numeric parameters (the schema)
    p.name: (p.low, p.high, float if p.type_name == "double" else int)
    for p in PARAMS if p.low is not None and p.live and not p.optional
}
STRINGS = tuple(p.name for p in PARAMS if p.type_name == "string" and p.choices) + ("frame_id",)
FROZEN_VALID = (("solver.nodes", 60), ("command_rate", 10.0), ("frame_id", "odom"))
VALID_CHANGES = (("turn", "left"), ("limits.max_bank", 0.4), ("replan_period", 2.0), ("solver.steps", 10))
ALL_NAMES = sorted(p.name for p in PARAMS)
PARAM_SETS = 80


def bad_parameter(rng: np.random.Generator) -> tuple[str, object]:
    """One (name, value) the node must refuse: out of range, NaN/inf, wrong type, unknown, frozen, inconsistent."""
    kind = int(rng.integers(8))
    name = sorted(RANGES)[int(rng.integers(len(RANGES)))]
    low, high, typ = RANGES[name]
    if kind == 0:
        return name, typ(low - abs(low) * 0.5 - 1) if rng.integers(2) else typ(high * 2 + 1)
    if kind == 1:
        return (name, float(rng.choice((math.nan, math.inf, -math.inf)))) if typ is float else (name, 2.5)
    if kind == 2:
        wrong = ("far", True, [1.0, 2.0], 7 if typ is float else 7.5)
        return name, wrong[int(rng.integers(len(wrong)))]
    if kind == 3:
        return STRINGS[int(rng.integers(2))], str(rng.choice(("sideways", "", "AUTO", "glide ", "fixed;rm")))
    if kind == 4:
        return FROZEN_VALID[int(rng.integers(len(FROZEN_VALID)))]
    if kind == 5:
        return ("autostart", False) if rng.integers(2) else ("runway.z", 1.0)
    if kind == 6:
        return "input_timeout", float(rng.uniform(0.01, 1.9 / COMMAND_RATE))  # < two command periods
    return "limits.max_bank", float(rng.uniform(1.3901, 1.6))  # beyond the declared range and 80 deg


def parameter_values(probe: Probe, names: list[str]) -> list:
    """The node's values of ``names`` through ~/get_parameters (type and every value field)."""
    values = probe.get_parameters(names)
    return [(v.type, v.bool_value, v.integer_value, repr(v.double_value), v.string_value) for v in values]  # nan == nan


def latched_now(probe: Probe) -> ApproachPath:
    """What a new subscriber to approach_path receives now."""
    got = probe.helper.collect(ApproachPath, "approach_path", qos_profile_latched())
    return probe.wait(lambda: got and got[-1], "the latched approach_path")


def send_bad_sets(probe: Probe, rng: np.random.Generator, count: int) -> int:
    """``count`` invalid sets, alternately via set_parameters (every entry bad) and atomically (bad
    entries mixed with valid changes); each result must be unsuccessful with a reason. Rejections."""
    node = probe.helper.node
    single = node.create_client(SetParameters, f"{NODE_NAME}/set_parameters")
    atomic = node.create_client(SetParametersAtomically, f"{NODE_NAME}/set_parameters_atomically")
    rejected = 0
    for i in range(count):
        bad = [bad_parameter(rng) for _ in range(int(rng.integers(1, 4)))]
        if i % 2:
            good = [VALID_CHANGES[j] for j in rng.choice(len(VALID_CHANGES), size=int(rng.integers(0, 3)),
                                                         replace=False)]
            sets = [parameter(n, v) for n, v in [*good, *bad]]
            rng.shuffle(sets)
            result = probe.helper.call(atomic, SetParametersAtomically.Request(parameters=sets),
                                       processes=[probe.process]).result
            results = [result]
        else:
            results = probe.helper.call(single, SetParameters.Request(parameters=[parameter(n, v) for n, v in bad]),
                                        processes=[probe.process]).results
            assert len(results) == len(bad)
        for r, what in zip(results, [bad] * len(results), strict=True):
            assert not r.successful and r.reason.strip(), f"accepted: {what} ({r.reason!r})"
            rejected += 1
    return rejected


def test_fuzzed_parameter_sets_are_rejected_and_change_nothing(probe):
    """PARAM_SETS seeded invalid sets, half via set_parameters, half atomically mixed with valid changes."""
    t_start, rng = time.monotonic(), np.random.default_rng(SEED + 1)
    in_force = probe.settle(LEFT_BASE)
    assert probe.lifecycle_state() == "active" and in_force.status == OK
    probe.helper.spin_for(1.5 * INPUT_TIMEOUT)  # no states from here: stale, nothing is replanned
    latched = latched_now(probe)
    before = parameter_values(probe, ALL_NAMES)
    rejected = send_bad_sets(probe, rng, PARAM_SETS)
    assert parameter_values(probe, ALL_NAMES) == before
    after = latched_now(probe)
    assert (after.header, after.status, after.x, after.y, after.bank_angle) == \
        (latched.header, latched.status, latched.x, latched.y, latched.bank_angle)
    assert rejected >= PARAM_SETS
    assert time.monotonic() - t_start < 40.0
    print(f"\nparams: {PARAM_SETS} invalid sets, {rejected} rejections with a reason, "
          f"{time.monotonic() - t_start:.1f} s")
    assert_ends_at_threshold(probe.settle(LEFT_BASE))


# --- solver faults -----------------------------------------------------------------------

FAULTS = 12


def node_config(**changes) -> GuidanceConfig:
    """The node's GuidanceConfig (parameters file + glide), for the in-process oracle."""
    fields = dict(
        runway_x=RUNWAY_X, runway_y=RUNWAY_Y, runway_course=RUNWAY_COURSE, runway_elevation=ELEVATION,
        downrange_mode="glide", glide_ratio=GLIDE_RATIO, max_bank=MAX_BANK, max_roll_rate=MAX_ROLL_RATE,
        nodes=CFG.nodes, steps=CFG.steps, envelope_radius=ENVELOPE)
    return GuidanceConfig(**{**fields, **changes})


def sample(scenario: tuple) -> StateSample:
    """StateSample of a scenario, for the in-process planner."""
    m = state_msg(0.0, scenario)
    return StateSample(0.0, "map", m.position.x, m.position.y, m.position.z, m.heading, m.airspeed)


def fault_scenarios(rng: np.random.Generator, planner: Planner, in_force, count: int) -> list[tuple]:
    """Seeded states whose downrange is barely longer than the distance for the turn they need, and
    for which the planner fails both cold and warm-started from the plan in force with nothing
    flyable (most such states are short of height and get a best-effort path, which the node puts in
    force: tests/ros/test_node.py flies one)."""
    found = []
    while len(found) < count:
        d = float(rng.uniform(2000.0, 8000.0))
        bearing = float(rng.uniform(0.0, 2 * math.pi))
        scenario = (-d * math.cos(bearing), d * math.sin(bearing), float(rng.uniform(-math.pi, math.pi)),
                    d * float(rng.uniform(1.0005, 1.25)))
        s = sample(scenario)
        if all(p.status in (Status.NOT_CONVERGED, Status.INFEASIBLE) and not p.flyable
               for p in (planner.plan(s, prev) for prev in (None, in_force))):
            found.append(scenario)
    return found


def assert_fault_reported(probe: Probe, scenario: tuple, in_force: ApproachPath) -> int:
    """Drive a fault state until its attempt is published; never OK, plan in force kept; the status."""
    t0 = time.time()
    failed = probe.drive(lambda t: state_msg(t, scenario), lambda: probe.plan_after(t0, None),
                         f"the attempt of {scenario}")
    t_failed = time.time()
    probe.helper.spin_for(0.3)
    attempts = [p for p in probe.paths if seconds(p.header.stamp) >= t0 - 1e-6]
    assert all(p.status in (NOT_CONVERGED, INFEASIBLE) for p in attempts), [(p.status, p.message) for p in attempts]
    assert failed.message and failed.message != "ok"
    for p in attempts:
        assert (p.x, p.y, p.bank_angle, p.downrange) == (in_force.x, in_force.y, in_force.bank_angle,
                                                          in_force.downrange)
    statuses = [c.status for c in probe.commands if seconds(c.header.stamp) > t_failed]
    assert statuses and all(s in (NOT_CONVERGED, INFEASIBLE) for s in statuses), statuses
    return failed.status


def test_solver_faults_are_never_ok_and_keep_the_plan(probe):
    """FAULTS seeded states the planner refuses (below D, or no verified path), then solver.steps = 1."""
    t_start, rng = time.monotonic(), np.random.default_rng(SEED + 2)
    planner = Planner(node_config())
    faults = fault_scenarios(rng, planner, planner.plan(sample(LEFT_BASE)), FAULTS)
    probe.settle(LEFT_BASE)
    probe.helper.spin_for(1.5 * INPUT_TIMEOUT)  # the last sample may still be replanned: then stale
    in_force = probe.paths[-1]
    assert in_force.status == OK
    statuses = [assert_fault_reported(probe, s, in_force) for s in faults]
    solves = steps_one_live(probe, in_force)
    assert_outputs_sane(probe)
    print(f"\nfaults: {FAULTS} states: {statuses.count(NOT_CONVERGED)} NOT_CONVERGED, "
          f"{statuses.count(INFEASIBLE)} INFEASIBLE; steps=1: OK in {solves} linear solves; "
          f"{time.monotonic() - t_start:.1f} s")
    assert time.monotonic() - t_start < 60.0


def steps_one_live(probe: Probe, in_force: ApproachPath) -> int:
    """solver.steps = 1 (live): the corrector still takes FIG1 to a verified plan, within the bound
    the node now reports, which is below the bound of the deployed steps; the linear solves used."""
    client = probe.helper.node.create_client(SetParameters, f"{NODE_NAME}/set_parameters")
    try:
        r = probe.helper.call(client, SetParameters.Request(parameters=[parameter("solver.steps", 1)]),
                              processes=[probe.process]).results[0]
        assert r.successful, r.reason
        t0 = time.time()
        plan = probe.drive(lambda t: state_msg(t, FIG1), lambda: probe.plan_after(t0, None), "the steps = 1 plan")
    finally:
        probe.helper.call(client, SetParameters.Request(parameters=[parameter("solver.steps", CFG.steps)]),
                          processes=[probe.process])
    assert_ends_at_threshold(plan)
    check = verified(plan, FIG1)
    assert check.ok, check.failures
    assert plan.linear_solves <= plan.linear_solve_bound < in_force.linear_solve_bound
    assert_ends_at_threshold(probe.settle(FIG1))
    return plan.linear_solves


def verified(path: ApproachPath, scenario: tuple) -> hc.Verification:
    """The issue's verification of a published plan against the state it was planned from."""
    m = state_msg(0.0, scenario)
    return hc.verify_path(np.array(path.arc_length), np.array(path.x), np.array(path.y), np.array(path.heading),
                          np.array(path.curvature), np.array(path.curvature_rate), np.array(path.bank_angle),
                          start=(m.position.x, m.position.y, m.heading), end=(RUNWAY_X, RUNWAY_Y, RUNWAY_COURSE),
                          length=path.downrange, airspeed=m.airspeed, max_bank=MAX_BANK, max_roll_rate=MAX_ROLL_RATE)


# --- stale input -------------------------------------------------------------------------

STALE_CYCLES = 4
STALE_TIMEOUTS = (INPUT_TIMEOUT, 0.3)
"""The deployed input_timeout and a short one (shorter than the 1 s diagnostics period)."""


def stale_cycle(probe: Probe, timeout: float) -> tuple[float, float, float]:
    """Drive, stop, wait for STALE (command and diagnostics), resume; (command, diagnostics, recovery) delays."""
    probe.settle(LEFT_BASE)
    n_cmd, n_diag = len(probe.commands), len(probe.diagnostics)
    stopped = time.time()
    window = 2 * timeout
    cmd = probe.wait(lambda: next((c for c in probe.commands[n_cmd:] if c.status == STALE), None),
                     "a STALE bank_command", timeout=window + 2.0)
    diag = probe.wait(lambda: next((d for d in probe.diagnostics[n_diag:] if d["level"] == DiagnosticStatus.STALE),
                                   None), "STALE on /diagnostics", timeout=window + 2.0)
    probe.helper.spin_for(0.3)
    stale = [c for c in probe.commands[n_cmd:] if seconds(c.header.stamp) >= seconds(cmd.header.stamp)]
    assert all(c.status == STALE and (c.bank_angle, c.bank_rate) == (0.0, 0.0) for c in stale), stale[:3]
    assert diag["command status"] == "STALE" and float(diag["input age [s]"]) > timeout
    resumed, n_cmd = time.time(), len(probe.commands)
    ok = probe.drive(lambda t: state_msg(t, LEFT_BASE), lambda: next(
        (c for c in probe.commands[n_cmd:] if c.status == OK), None), "an OK command after the dropout", timeout=5.0)
    return seconds(cmd.header.stamp) - stopped, diag["stamp"] - stopped, seconds(ok.header.stamp) - resumed


def set_parameter(probe: Probe, name: str, value: object) -> None:
    """Set one parameter through ~/set_parameters; it must be accepted."""
    client = probe.helper.node.create_client(SetParameters, f"{NODE_NAME}/set_parameters")
    result = probe.helper.call(client, SetParameters.Request(parameters=[parameter(name, value)]),
                               processes=[probe.process]).results[0]
    probe.helper.node.destroy_client(client)
    assert result.successful, result.reason


@pytest.mark.parametrize("timeout", STALE_TIMEOUTS, ids=[f"input_timeout={t:g}s" for t in STALE_TIMEOUTS])
def test_stale_input_levels_the_wings_and_recovers_every_time(probe, timeout):
    """STALE_CYCLES dropouts: each one STALE within 2 x input_timeout on bank_command and /diagnostics."""
    t_start = time.monotonic()
    set_parameter(probe, "input_timeout", timeout)
    try:
        delays = np.array([stale_cycle(probe, timeout) for _ in range(STALE_CYCLES)])
    finally:
        set_parameter(probe, "input_timeout", INPUT_TIMEOUT)
    print(f"\nstale (input_timeout {timeout:g} s): command after {np.max(delays[:, 0]):.3f} s, diagnostics after "
          f"{np.max(delays[:, 1]):.3f} s (bound {2 * timeout:.1f} s), recovered after {np.max(delays[:, 2]):.3f} s "
          f"(max of {STALE_CYCLES})")
    assert np.all(delays[:, 0] > timeout - 0.1) and np.all(delays[:, 0] <= 2 * timeout), delays
    assert np.all(delays[:, 1] <= 2 * timeout), delays
    assert np.all(delays[:, 2] < 1.0), delays
    assert time.monotonic() - t_start < 40.0
    assert_outputs_sane(probe)


# --- lifecycle cycling --------------------------------------------------------------------

WARM_UP_CYCLES, CYCLES = 5, 100
THREADS_BOUND, FDS_BOUND = 2, 4
RSS_BOUND_KB = 10 * 1024
"""Bounds after the warm-up. A leak of one thread, fd or DDS entity per cycle would show 100-fold;
the margins allow what does not grow with the cycles: the executor's pool threads started on
demand (<= 2 more), descriptors the middleware opens lazily (<= 4), and allocator/heap
fragmentation and caches of CPython and numba (<= 10 MiB, about 4 % of the 250 MiB the node
holds; measured: about +1 MiB over 100 cycles)."""
CYCLE_TRANSITIONS = (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE,
                     Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP)


def cycle(probe: Probe, client, plan: bool) -> None:
    """configure, activate (plan once if ``plan``), deactivate, cleanup."""
    for transition in CYCLE_TRANSITIONS:
        request = ChangeState.Request(transition=Transition(id=transition))
        assert probe.helper.call(client, request, timeout=30.0, processes=[probe.process]).success, transition
        if plan and transition == Transition.TRANSITION_ACTIVATE:
            assert_ends_at_threshold(probe.settle(LEFT_BASE))


def test_lifecycle_cycles_do_not_leak(spawn_ros, ros_node, tmp_path):
    """WARM_UP_CYCLES + CYCLES cycles via ~/change_state; Threads, fds, VmRSS from /proc bounded."""
    t_start = time.monotonic()
    process = spawn_ros("homotopy_guidance_node", *soak.node_args(soak.node_params(tmp_path), "/lc"), "-p",
                        "autostart:=false")
    p = Probe(ros_node, process, ns="/lc")
    client = ros_node.node.create_client(ChangeState, f"{p.node_name}/change_state")
    assert p.lifecycle_state() == "unconfigured"
    assert "homotopy_guidance_node" in Path(f"/proc/{process.pid}/cmdline").read_text()
    for i in range(WARM_UP_CYCLES):
        cycle(p, client, plan=i == 0)
    before = soak.proc_stats(process.pid)
    for i in range(CYCLES):
        cycle(p, client, plan=i % 10 == 0)
    after = soak.proc_stats(process.pid)
    elapsed = time.monotonic() - t_start
    print(f"\nlifecycle: {CYCLES} cycles in {elapsed:.1f} s: threads {before.threads} -> {after.threads}, fds "
          f"{before.fds} -> {after.fds}, RSS {before.rss_kb / 1024:.1f} -> {after.rss_kb / 1024:.1f} MiB")
    assert p.lifecycle_state() == "unconfigured"
    assert after.threads - before.threads <= THREADS_BOUND
    assert after.fds - before.fds <= FDS_BOUND
    assert after.rss_kb - before.rss_kb <= RSS_BOUND_KB
    assert elapsed < 90.0
    assert_outputs_sane(p)


# --- short soak ---------------------------------------------------------------------------

SOAK_MESSAGES, SOAK_RATE = 5000, 400.0
"""5,000 states at 400 Hz (12.5 s): 20 times the command rate, 400 times the replan rate. The long soak
found 800 Hz sustained (100 % received) on this 2-core machine and 1600 Hz not (98.8 %); see
docs/soak.md. (With rclpy's MultiThreadedExecutor the node sustained only ~100 Hz.)"""
SOAK_RSS_GROWTH = 0.05
SOAK_MISSED = 0.04
SOAK_MAX_GAP = 0.5
"""Missed command periods (gap > 1.5 periods) <= 4 % of the ~250 periods and no gap of 10 periods
or more (measured: 0-2 %, gaps <= 0.1 s; before the executor fix 3-30 % and gaps up to 2.5 s)."""


def test_short_soak(spawn_ros, ros_node, tmp_path):
    """SOAK_MESSAGES states along the plan at SOAK_RATE: RSS growth and missed command periods bounded."""
    t_start = time.monotonic()
    process = spawn_ros("homotopy_guidance_node", *soak.node_args(soak.node_params(tmp_path), "/soak"))
    driver = soak.Driver(ros_node.node, ros_node.executor, process.pid, namespace="/soak")
    flight = soak.Flight(soak.first_plan(ros_node.node, ros_node.executor, driver))
    result = driver.run(flight, SOAK_RATE, SOAK_MESSAGES)
    warm, final, growth = result.rss_growth()
    print(f"\nsoak: {result.sent} states at {result.achieved_rate:.0f} Hz, delivered {result.delivery:.3f}, "
          f"RSS {warm / 1024:.1f} -> {final / 1024:.1f} MiB ({growth:+.2%}), missed {result.missed}/"
          f"{result.expected_periods}, max gap {1e3 * np.max(result.gaps):.0f} ms, statuses {result.statuses}")
    process.check_alive()
    assert result.sent == SOAK_MESSAGES and result.achieved_rate >= 0.95 * SOAK_RATE
    assert result.delivery >= 0.95  # measured 0.96-1.0 (tags: 1 in 20, so 250 of them)
    assert growth < SOAK_RSS_GROWTH
    assert result.missed <= SOAK_MISSED * result.expected_periods, (result.missed, result.gap_report())
    assert np.max(result.gaps) < SOAK_MAX_GAP, result.gap_report()
    # Every 20th state is tagged invalid (to count deliveries), so a command issued while the
    # latest state is a tagged one says INVALID_INPUT, still from the plan in force. How often
    # depends on callback timing: ~1 % here, 43 % in one loaded CI run (a rejection also
    # publishes /diagnostics, so the timer is more often due right after one). Both statuses
    # follow the plan; any other (STALE, NO_PLAN, a failed replan) must stay rare.
    following = result.statuses.get(OK, 0) + result.statuses.get(INVALID_INPUT, 0)
    assert result.bad_commands == 0 and following >= 0.8 * len(result.command_stamps), result.statuses
    assert time.monotonic() - t_start < 75.0
