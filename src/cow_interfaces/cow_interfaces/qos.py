"""QoS profiles of the contract: reliable + keep-last everywhere, transient-local topology.

Depths follow docs/ros2-notes: RELIABLE is not lossless under bursts, so data topics keep 10 and
the recorder keeps a deep queue; one request is in flight per node at a time."""
from __future__ import annotations

from cow_interfaces.topics import topic_spec

DATA_DEPTH = 10
CONTROL_DEPTH = 100
RECORDER_DEPTH = 1000


def profile(topic: str, depth: int | None = None):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    spec = topic_spec(topic)
    transient = bool(spec and spec.transient_local)
    if depth is None:
        depth = 1 if transient else (CONTROL_DEPTH if topic.endswith(("command", "status"))
                                     else DATA_DEPTH)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def recorder_profile(topic: str):
    """Recorder subscriptions: same reliability/durability, deep queue so bursts are kept (the
    transient-local topology too: a run publishes one per condition, possibly back to back)."""
    return profile(topic, depth=RECORDER_DEPTH)
