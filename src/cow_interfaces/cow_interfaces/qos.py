"""QoS profiles of the contract: reliable + keep-last everywhere, transient-local topology.

Depths (docs/topics.md, "QoS and DDS settings"): RELIABLE is not lossless under bursts — with
Jazzy's Fast DDS a keep-last depth of 1 delivered 10 of 1000 messages of a burst, depth 10
delivered 16 — so data topics keep 10 with one request in flight per node at a time, the command
and status topics 100, and the recorder and the coordinator subscribe with depth 1000."""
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


def publisher(node, msg_type, topic: str, qos_profile=None):
    """A cowsim publisher of ``node`` on ``topic``: the contract's profile (:func:`profile`)
    unless ``qos_profile`` is given, and none of rclpy's default middleware-event callbacks.

    rclpy's defaults (an incompatible-QoS and an incompatible-type warning) are two waitables
    per endpoint, and rclpy's executor adds every waitable to a new wait set each time it
    wakes; with the recorder's and the coordinator's dozens of endpoints that was about an
    eighth of a run's CPU (baseline: 9.4 → 8.1 s over all processes, 6.8 → 5.9 s with
    ``--single-process``; docs/topics.md). Every endpoint of the run's processes, the Foxglove
    bridge and the replay and retest harnesses is made here, with its QoS from this module,
    so they cannot disagree among themselves; the monitoring tools (``cow topic``, ``cow
    status``), whose wait sets are small, keep rclpy's warnings for foreign publishers."""
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(msg_type, topic,
                                 profile(topic) if qos_profile is None else qos_profile,
                                 event_callbacks=PublisherEventCallbacks(
                                     use_default_callbacks=False))


def subscription(node, msg_type, topic: str, callback, qos_profile=None, matched=None,
                 raw=False):
    """A cowsim subscription of ``node`` (see :func:`publisher`): its only event callback is
    ``matched(status)``, if given, called when a publisher matches or goes."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    return node.create_subscription(msg_type, topic, callback,
                                    profile(topic) if qos_profile is None else qos_profile,
                                    event_callbacks=SubscriptionEventCallbacks(
                                        matched=matched, use_default_callbacks=False),
                                    raw=raw)
