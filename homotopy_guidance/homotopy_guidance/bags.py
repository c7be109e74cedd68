"""rosbag2 input and output for the replay and the simulator, with the ``rosbags`` library (no DDS).

Types: the typestore is rosbags' ROS 2 Jazzy store plus the project's own messages, parsed from
the ``.msg`` files that colcon installed in ``share/homotopy_guidance_msgs/msg`` (found through the
ament index, not from ``msg_defs/`` in the source tree). Those are the very definitions the rclpy
message classes of the live node were generated from, so a bag written here carries the type
hashes the live graph uses, and the installed ``.json`` type descriptions let us check that
(``RIHS01`` hash): a stale or edited source tree can never silently disagree with the running
interfaces, and an installed deployment without the repository works the same.

Reading: a bag directory (``metadata.yaml``; the storage, ``mcap`` or ``sqlite3``, detected from
the storage file's magic bytes, else from the metadata), a bare ``.mcap``/``.db3`` file (detected
by its magic bytes, not its name), or a directory without ``metadata.yaml`` holding one complete
storage file. Messages are read as they are consumed (:class:`StateSource`), so an undecodable
message or a corrupt part of the storage stops a replay there, after everything before it.
Samples are ``homotopy_guidance_msgs/msg/AircraftState`` or ``nav_msgs/msg/Odometry`` converted to
:class:`~homotopy_guidance.planner.StateSample` with the node's own conversion rules
(:mod:`homotopy_guidance.conversions` reads attributes, and rosbags' dataclasses have the
same attribute names as the rclpy messages). Validity is not judged here: every sample goes to
:class:`~homotopy_guidance.planner.Guidance`, which rejects exactly what the node rejects.

Writing: :class:`OutputBag` (mcap by default) writes each message when it is given and always
closes the storage properly (``finally``), so a replay that fails half-way leaves a bag that opens
with everything written before the failure. The layout is rosbag2's (``ros2 bag record -o NAME``):
the bag is the directory ``NAME`` holding ``NAME_0.mcap`` (or ``NAME_0.db3``) and ``metadata.yaml``
(rosbags' own writer names the file ``NAME.mcap``; :class:`Rosbag2Writer` renames it as it is
created, so the metadata inside the file and in ``metadata.yaml`` name the file it is in).

Every failure is a :class:`BagError` with a message for a person; the CLIs exit with code 2.
"""

from __future__ import annotations

import json
import sqlite3
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from homotopy_guidance.planner import StateSample
from homotopy_guidance.wind import WindSample

if TYPE_CHECKING:
    from typing import Self

MSG_PACKAGE = "homotopy_guidance_msgs"
AIRCRAFT_STATE = f"{MSG_PACKAGE}/msg/AircraftState"
APPROACH_PATH = f"{MSG_PACKAGE}/msg/ApproachPath"
BANK_COMMAND = f"{MSG_PACKAGE}/msg/BankCommand"
ODOMETRY = "nav_msgs/msg/Odometry"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
WIND = "geometry_msgs/msg/TwistWithCovarianceStamped"
WIND_TOPIC = "wind"
"""The node's wind input (MAVROS's ``/mavros/wind_estimation`` type): recorded by the sim, replayed."""
STATE_TYPES = (AIRCRAFT_STATE, ODOMETRY)
"""Usable input types, in order of preference when a bag holds both."""

OUTPUT_TOPICS = {"approach_path": APPROACH_PATH, "bank_command": BANK_COMMAND, "/diagnostics": DIAGNOSTIC_ARRAY}
"""What the replay records: the node's outputs (topic names relative to the node's namespace)."""

MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}


class BagError(Exception):
    """A bag that cannot be read or written, with the reason for a person (CLI exit code 2)."""


# --------------------------------------------------------------------------------------- types
def msg_directory() -> Path:
    """The installed ``share/homotopy_guidance_msgs/msg`` directory (from the ament index)."""
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        return Path(get_package_share_directory(MSG_PACKAGE)) / "msg"
    except (PackageNotFoundError, ValueError) as err:
        raise BagError(f"{MSG_PACKAGE} is not installed ({err}); build the workspace (make setup) "
                       "and source ros2_ws/activate") from err


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """ROS 2 Jazzy types plus the project's messages, checked against the installed type hashes."""
    store = get_typestore(Stores.ROS2_JAZZY)
    directory = msg_directory()
    files = sorted(directory.glob("*.msg"))
    if not files:
        raise BagError(f"no .msg files in {directory}")
    types: dict = {}
    try:
        for path in files:
            types.update(get_types_from_msg(path.read_text(), f"{MSG_PACKAGE}/msg/{path.stem}"))
        store.register(types)
    except (OSError, TypesysError) as err:
        raise BagError(f"cannot register the message definitions of {directory}: {err}") from err
    for path in files:
        _check_hash(store, path)
    return store


def _check_hash(store: Typestore, msg_file: Path) -> None:
    """The RIHS01 hash rosbags computes must be the one rosidl installed next to the .msg."""
    description = msg_file.with_suffix(".json")
    if not description.is_file():
        return
    name = f"{MSG_PACKAGE}/msg/{msg_file.stem}"
    hashes = json.loads(description.read_text()).get("type_hashes", [])
    installed = next((h["hash_string"] for h in hashes if h.get("type_name") == name), "")
    if installed and installed != store.hash_rihs01(name):
        raise BagError(f"{name}: the installed type hash {installed} differs from the one of "
                       f"{msg_file} ({store.hash_rihs01(name)}); rebuild the workspace (make setup)")


# ------------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class BagInfo:
    """What is in a bag, as far as the replay cares."""

    path: Path
    storage: str
    topics: tuple[TopicInfo, ...]
    start_ns: int
    end_ns: int

    @property
    def duration(self) -> float:
        return max(self.end_ns - self.start_ns, 0) * 1e-9


def storage_of_file(path: Path) -> str:
    """'mcap' or 'sqlite3' from a storage file's magic bytes."""
    try:
        with path.open("rb") as f:
            head = f.read(16)
    except OSError as err:
        raise BagError(f"cannot read {path}: {err.strerror}") from err
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(SQLITE_MAGIC):
        return "sqlite3"
    shown = head[:8].hex(" ") if head else "empty file"
    raise BagError(f"{path}: unknown storage (neither mcap nor sqlite3; starts with {shown})")


def _storage_target(path: Path) -> tuple[Path, str]:
    """(what rosbags' Reader should open, storage id) for a bag directory or storage file."""
    if not path.exists():
        raise BagError(f"{path}: no such bag (file or directory)")
    if path.is_dir():
        meta = path / "metadata.yaml"
        files = sorted(p for p in path.iterdir() if p.is_file() and p.name != "metadata.yaml")
        if meta.is_file():
            storages = {storage_of_file(p) for p in files if p.suffix in (".mcap", ".db3")}
            return path, (storages.pop() if len(storages) == 1 else _storage_id(meta))
        candidates = [p for p in files if p.suffix in (".mcap", ".db3")]
        if len(candidates) != 1:
            raise BagError(f"{path}: not a rosbag2 directory (no metadata.yaml and "
                           f"{len(candidates)} storage files)")
        path = candidates[0]
    storage = storage_of_file(path)
    if path.suffix != SUFFIX[storage]:
        raise BagError(f"{path}: {storage} content but the name ends in {path.suffix!r}; rename it to "
                       f"{path.stem}{SUFFIX[storage]}")
    return path, storage


def _storage_id(meta: Path) -> str:
    """storage_identifier of a metadata.yaml (for the error message of an unknown storage)."""
    for line in meta.read_text(errors="replace").splitlines():
        if "storage_identifier:" in line:
            value = line.split(":", 1)[1].strip()
            if value not in STORAGES:
                raise BagError(f"{meta.parent}: unknown storage {value!r} (supported: mcap, sqlite3)")
            return value
    raise BagError(f"{meta}: no storage_identifier")


class BagReader:
    """An open input bag: its topics and its messages deserialised by :func:`typestore`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        target, self.storage = _storage_target(self.path)
        self.store = typestore()
        try:
            self._reader = Reader(target)
            self._reader.open()
        except (ReaderError, OSError, ValueError, KeyError, AssertionError, sqlite3.DatabaseError) as err:
            raise BagError(f"{self.path}: cannot open the {self.storage} bag (truncated or corrupt?): "
                           f"{err}") from err

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the storage files."""
        if self._reader.is_open:
            self._reader.close()

    def info(self) -> BagInfo:
        """Topics, counts and time span."""
        r = self._reader
        topics = tuple(TopicInfo(c.topic, c.msgtype, c.msgcount) for c in r.connections)
        return BagInfo(self.path, self.storage, topics, r.start_time, r.end_time)

    def state_topic(self, topic: str = "") -> TopicInfo:
        """The topic to replay: ``topic`` if given, else the first AircraftState, else Odometry one."""
        topics = self.info().topics
        if topic:
            found = [t for t in topics if t.name == topic]
            if not found:
                raise BagError(f"{self.path}: no topic {topic!r} (topics: {_listing(topics)})")
            if found[0].msgtype not in STATE_TYPES:
                raise BagError(f"{self.path}: topic {topic!r} has type {found[0].msgtype}, which the replay "
                               f"cannot use (usable: {', '.join(STATE_TYPES)})")
            return found[0]
        for msgtype in STATE_TYPES:
            usable = [t for t in topics if t.msgtype == msgtype and t.count > 0]
            if usable:
                return usable[0]
        raise BagError(f"{self.path}: no usable topic (needs {' or '.join(STATE_TYPES)} messages; "
                       f"topics: {_listing(topics) or 'none'})")

    def messages(self, topic: TopicInfo, keep_raw: bool = False) -> Iterator[tuple[int, Any]]:
        """(bag time in ns, deserialised message) of one topic, in bag-time order.

        With ``keep_raw`` the items are (bag time, (message, CDR bytes)).
        """
        conns = [c for c in self._reader.connections if c.topic == topic.name and c.msgtype == topic.msgtype]
        index = 0
        try:
            for conn, t_ns, raw in self._reader.messages(connections=conns):
                index += 1
                msg = self._decode(raw, conn.msgtype, topic.name, index)
                yield t_ns, ((msg, bytes(raw)) if keep_raw else msg)
        except (ReaderError, sqlite3.DatabaseError, OSError, struct.error, EOFError) as err:
            raise BagError(f"{self.path}: the bag is truncated or corrupt after {index} message(s) of "
                           f"{topic.name}: {err}") from err

    def _decode(self, raw: bytes, msgtype: str, topic: str, index: int) -> Any:
        try:
            return self.store.deserialize_cdr(raw, msgtype)
        except (SerdeError, TypesysError, KeyError, AssertionError, ValueError, IndexError, struct.error) as err:
            raise BagError(f"{self.path}: cannot decode message {index} on {topic} as {msgtype} "
                           f"({type(err).__name__}: {err}); was it recorded with another definition?") from err


def _listing(topics: tuple[TopicInfo, ...]) -> str:
    return ", ".join(f"{t.name} [{t.msgtype}]" for t in topics)


def sample_from_message(msg: Any, msgtype: str) -> StateSample:
    """A deserialised AircraftState or Odometry as a StateSample, by the node's own conversions.

    :mod:`homotopy_guidance.conversions` reads message attributes only, and rosbags' dataclasses
    have the attribute names of the rclpy messages, so the node's functions are used unchanged:
    one conversion place. Raises ValueError (the node's rejection reason) for an unusable
    Odometry orientation, exactly where the node rejects it.
    """
    from homotopy_guidance import conversions

    if msgtype == AIRCRAFT_STATE:
        return conversions.state_to_sample(msg)
    if msgtype == ODOMETRY:
        return conversions.odometry_to_sample(msg)
    raise BagError(f"cannot convert {msgtype} to a state sample")


class StateSource:
    """The state samples of one topic of an input bag, read as they are consumed.

    Iterating yields ``(bag time ns, sample or the reason it could not be converted, CDR bytes)``
    in bag-time order; a decoding error or a corrupt storage part raises :class:`BagError` at the
    message where it happens, after everything before it was yielded (and processed). Use as a
    context manager (closes the bag).
    """

    def __init__(self, path: str | Path, topic: str = "") -> None:
        self.bag = BagReader(path)
        try:
            self.topic = self.bag.state_topic(topic)
        except BaseException:
            self.bag.close()
            raise
        self.info = self.bag.info()
        self.winds = self._winds()
        """The bag's ``wind`` estimates, ``(bag time ns, WindSample, CDR bytes)`` in order (empty without)."""

    def _winds(self) -> list[tuple[int, WindSample, bytes]]:
        from homotopy_guidance import conversions

        found = [t for t in self.info.topics if t.name == WIND_TOPIC and t.msgtype == WIND]
        if not found:
            return []
        return [(t_ns, conversions.wind_of_message(msg), raw)
                for t_ns, (msg, raw) in self.bag.messages(found[0], keep_raw=True)]

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the bag."""
        self.bag.close()

    def __len__(self) -> int:
        return self.topic.count

    def __iter__(self) -> Iterator[tuple[int, StateSample | str, bytes]]:
        for t_ns, (msg, raw) in self.bag.messages(self.topic, keep_raw=True):
            try:
                sample: StateSample | str = sample_from_message(msg, self.topic.msgtype)
            except ValueError as err:
                sample = str(err)
            yield t_ns, sample, raw


def read_states(path: str | Path, topic: str = "") -> list[tuple[int, StateSample | str]]:
    """Every (bag time ns, sample or rejection reason) of a bag's state topic."""
    with StateSource(path, topic) as source:
        return [(t, s) for t, s, _ in source]


# ------------------------------------------------------------------------------------- writing
def qos(transient_local: bool = False, reliable: bool = True, depth: int = 10) -> Qos:
    """An offered QoS profile for the bag metadata (``ros2 bag play`` re-offers it)."""
    never = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def first_storage_file(bag: Path, storage: str = "mcap") -> Path:
    """rosbag2's name of a bag's first storage file: ``NAME_0.mcap`` (or ``.db3``) in the bag directory ``NAME``."""
    return bag / f"{bag.name}_0{SUFFIX[storage]}"


class _McapFile(McapWriter):
    """rosbags' mcap storage, its file renamed from ``NAME.mcap`` to ``NAME_0.mcap`` once created (header only)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self.bio.close()
        target = first_storage_file(path, "mcap")
        self.path.replace(target)
        self.path, self.bio = target, target.open("ab")


class _Sqlite3File(Sqlite3Writer):
    """rosbags' sqlite3 storage, its file renamed from ``NAME.db3`` to ``NAME_0.db3`` once created (schema only)."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self.conn.close()  # the schema script ran outside a transaction: it is all in the file
        target = first_storage_file(path, "sqlite3")
        self.path.replace(target)
        self.path = target
        self.conn = sqlite3.connect(f"file:{target}", uri=True)
        self.cursor = self.conn.cursor()


class Rosbag2Writer(Writer):
    """rosbags' Writer with rosbag2's file name: ``NAME_0.mcap`` or ``NAME_0.db3`` in the bag directory ``NAME``.

    Writer.close names in ``metadata.yaml`` (and in the metadata stored in the file) the file its
    storage has, so renaming the storage file as it is created keeps both right.
    """

    STORAGE_PLUGINS = {StoragePlugin.MCAP: _McapFile, StoragePlugin.SQLITE3: _Sqlite3File}


class OutputBag:
    """A rosbag2 being written message by message; :meth:`close` (always called) keeps what was written.

    ``path`` is the bag directory, as ``ros2 bag record -o``: it must not exist, and it holds
    ``<name>_0.mcap`` (or ``.db3``, :attr:`storage_file`) and ``metadata.yaml``.

    Use as a context manager. Unlike rosbags' own ``Writer`` context manager, which aborts on an
    exception (no summary, no metadata.yaml), this one closes the storage normally in ``finally``.
    """

    def __init__(self, path: str | Path, storage: str = "mcap") -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown output storage {storage!r} (supported: mcap, sqlite3)")
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; not overwriting it")
        self.store = typestore()
        self.counts: dict[str, int] = {}
        self.storage_file = first_storage_file(self.path, storage)
        """The storage file inside the bag directory (rosbag2's name)."""
        self._writer = Rosbag2Writer(self.path, version=Writer.VERSION_LATEST, storage_plugin=STORAGES[storage])
        self._connections: dict[str, Any] = {}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer.open()
        except (WriterError, OSError) as err:
            raise BagError(f"cannot create the output bag {self.path}: {err}") from err

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def add_topic(self, topic: str, msgtype: str, offered: Qos | None = None) -> None:
        """Declare a topic before writing to it."""
        try:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.store, offered_qos_profiles=[offered] if offered else [])
        except (WriterError, TypesysError, KeyError) as err:
            raise BagError(f"{self.path}: cannot add topic {topic} [{msgtype}]: {err}") from err
        self.counts[topic] = 0

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write one CDR-serialised message (e.g. from an rclpy raw subscription)."""
        self._writer.write(self._connections[topic], int(t_ns), data)
        self.counts[topic] += 1

    def write(self, topic: str, t_ns: int, msg: object) -> None:
        """Serialise a rosbags message object of the topic's type and write it."""
        conn = self._connections[topic]
        self.write_raw(topic, t_ns, self.store.serialize_cdr(msg, conn.msgtype))

    def close(self) -> None:
        """Finish the storage and write metadata.yaml (idempotent)."""
        if self._writer.storage is not None:
            self._writer.close()


def output_bag_for_replay(path: str | Path, storage: str = "mcap") -> OutputBag:
    """An output bag with the three replay topics declared (the node's QoS offered)."""
    bag = OutputBag(path, storage)
    try:
        bag.add_topic("approach_path", APPROACH_PATH, qos(transient_local=True, depth=1))
        bag.add_topic("bank_command", BANK_COMMAND, qos())
        bag.add_topic("/diagnostics", DIAGNOSTIC_ARRAY, qos())
    except BaseException:
        bag.close()
        raise
    return bag


def read_topic(path: str | Path, topic: str) -> list[tuple[int, Any]]:
    """Every message of one topic of a bag (tests and analysis): (bag time ns, message)."""
    with BagReader(path) as bag:
        found = [t for t in bag.info().topics if t.name == topic]
        if not found:
            raise BagError(f"{path}: no topic {topic!r} (topics: {_listing(bag.info().topics)})")
        return list(bag.messages(found[0]))
