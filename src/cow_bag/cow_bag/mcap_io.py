"""MCAP files as rosbag2 writes them: profile ``ros2``, schemas ``std_msgs/msg/<Type>`` encoded
``ros2msg`` (the .msg text plus its dependencies), messages CDR-serialised.

Readers here tolerate truncated files (a recorder killed mid-run): messages are read up to the
last complete chunk and the file is reported as truncated."""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from cow_interfaces.errors import ConfigError

SEPARATOR = "=" * 80
ROS2_PROFILE = "ros2"

# dependencies of the std_msgs types cowsim uses (rosbag2's concatenated .msg definition)
_DEPENDENCIES = {
    "std_msgs/msg/Float64MultiArray": ("std_msgs/msg/MultiArrayLayout",
                                       "std_msgs/msg/MultiArrayDimension"),
    "std_msgs/msg/String": (),
}

QOS_RELIABLE_VOLATILE = (
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
    "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n")
QOS_RELIABLE_TRANSIENT = QOS_RELIABLE_VOLATILE.replace("durability: 2", "durability: 1")


def _msg_file(type_name: str) -> str:
    pkg, _, name = type_name.split("/")
    import std_msgs
    # wheels install share/ under the venv prefix: <prefix>/share/std_msgs/msg/X.msg
    base = os.path.dirname(std_msgs.__file__)
    candidates = [os.path.join(p, "share", pkg, "msg", f"{name}.msg")
                  for p in (os.sys.prefix, os.path.abspath(os.path.join(base, "..", "..", "..",
                                                                        "..")))]
    for c in candidates:
        if os.path.isfile(c):
            with open(c, encoding="utf-8") as f:
                return f.read()
    raise FileNotFoundError(f"{type_name}: .msg definition not found in {candidates}")


def schema_text(type_name: str) -> str:
    """The ros2msg schema data of a type, as rosbag2 writes it."""
    text = _msg_file(type_name)
    for dep in _DEPENDENCIES.get(type_name, ()):
        pkg, _, name = dep.split("/")
        text += f"\n{SEPARATOR}\nMSG: {pkg}/{name}\n" + _msg_file(dep)
    return text


class RosMcapWriter:
    """Raw CDR messages → an MCAP file; ``flush()`` closes the open chunk so the file is
    readable up to there even if the process dies later."""

    def __init__(self, path: str, chunk_size: int = 256 * 1024):
        from mcap.writer import CompressionType, Writer

        self.path = path
        self._f = open(path, "wb")
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile=ROS2_PROFILE, library="cowsim")
        self._f.flush()             # the magic and header are on disk from the start
        self._schemas, self._channels = {}, {}
        self.counts = {}
        self.seq = {}
        self.closed = False

    def channel(self, topic: str, type_name: str, transient_local=False) -> int:
        if topic in self._channels:
            return self._channels[topic]
        if type_name not in self._schemas:
            self._schemas[type_name] = self._w.register_schema(
                name=type_name, encoding="ros2msg", data=schema_text(type_name).encode())
        qos = QOS_RELIABLE_TRANSIENT if transient_local else QOS_RELIABLE_VOLATILE
        cid = self._w.register_channel(topic=topic, message_encoding="cdr",
                                       schema_id=self._schemas[type_name],
                                       metadata={"offered_qos_profiles": qos})
        self._channels[topic] = cid
        self.counts[topic] = 0
        self.seq[topic] = 0
        return cid

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None):
        cid = self._channels[topic]
        self._w.add_message(channel_id=cid, log_time=int(log_time_ns), data=bytes(data),
                            publish_time=int(publish_time_ns or log_time_ns),
                            sequence=self.seq[topic])
        self.seq[topic] += 1
        self.counts[topic] += 1

    def flush(self):
        if not self.closed:
            self._w.flush()
            os.fsync(self._f.fileno())

    def close(self):
        if not self.closed:
            self._w.finish()
            self._f.close()
            self.closed = True


@dataclass
class ChannelInfo:
    topic: str
    type_name: str
    count: int = 0
    bytes: int = 0
    first_ns: int | None = None
    last_ns: int | None = None


@dataclass
class BagInfo:
    path: str
    profile: str
    truncated: bool
    channels: dict = field(default_factory=dict)
    messages: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    size: int = 0

    @property
    def duration_s(self) -> float:
        if self.start_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9


def _check_file(path: str):
    if not os.path.exists(path):
        raise ConfigError(f"{path}: file not found")
    if os.path.isdir(path):
        raise ConfigError(f"{path}: is a directory, expected an .mcap file")
    with open(path, "rb") as f:
        magic = f.read(8)
    if magic != b"\x89MCAP0\r\n":
        raise ConfigError(f"{path}: not an MCAP file (bad magic bytes)")


def iter_records(path: str):
    """(schema, channel, message) of every message, in file order, up to the last complete
    record; yields a final (None, None, 'truncated') marker if the file ends early."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    _check_file(path)
    schemas, channels = {}, {}
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=False)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    yield schemas.get(ch.schema_id) if ch else None, ch, rec
        except (McapError, EOFError, ValueError, OSError, KeyError) as exc:
            yield None, None, f"truncated: {type(exc).__name__}"
        except Exception as exc:  # noqa: BLE001 - zstd/lz4 decode errors of a torn chunk
            yield None, None, f"truncated: {type(exc).__name__}"


def bag_info(path: str) -> BagInfo:
    from mcap.reader import make_reader

    _check_file(path)
    size = os.path.getsize(path)
    profile = ""
    try:
        with open(path, "rb") as f:
            profile = make_reader(f).get_header().profile
    except Exception:  # noqa: BLE001
        profile = "?"
    info = BagInfo(path, profile, truncated=False, size=size)
    for schema, ch, rec in iter_records(path):
        if ch is None:
            info.truncated = True
            break
        ci = info.channels.get(ch.topic)
        if ci is None:
            ci = info.channels[ch.topic] = ChannelInfo(ch.topic, schema.name if schema else "?")
        ci.count += 1
        ci.bytes += len(rec.data)
        t = rec.log_time
        ci.first_ns = t if ci.first_ns is None else min(ci.first_ns, t)
        ci.last_ns = t if ci.last_ns is None else max(ci.last_ns, t)
        info.messages += 1
        info.start_ns = t if info.start_ns is None else min(info.start_ns, t)
        info.end_ns = t if info.end_ns is None else max(info.end_ns, t)
    if not info.truncated:
        info.truncated = not _has_footer(path)
    return info


def _has_footer(path: str) -> bool:
    with open(path, "rb") as f:
        f.seek(0, 2)
        if f.tell() < 16:
            return False
        f.seek(-8, 2)
        return f.read(8) == b"\x89MCAP0\r\n"


def read_messages(path: str, topics=None):
    """(topic, type name, log_time_ns, cdr bytes) of every message (truncation tolerated)."""
    want = set(topics) if topics else None
    for schema, ch, rec in iter_records(path):
        if ch is None:
            return
        if want is None or ch.topic in want:
            yield ch.topic, (schema.name if schema else ""), rec.log_time, rec.data


def message_class(type_name: str):
    from std_msgs.msg import Float64MultiArray, String

    table = {"std_msgs/msg/Float64MultiArray": Float64MultiArray, "std_msgs/msg/String": String}
    if type_name not in table:
        raise ConfigError(f"message type {type_name!r} is not one cowsim reads")
    return table[type_name]


def deserialize(type_name: str, data: bytes):
    from rclpy.serialization import deserialize_message

    return deserialize_message(bytes(data), message_class(type_name))
