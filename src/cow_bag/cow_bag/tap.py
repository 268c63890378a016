"""Raw (undeserialised) subscriptions to every /cow topic: the contract's topics at once, any
other /cow/** topic as soon as discovery shows it. Shared by the recorder and the Foxglove
bridge; ``on_raw(topic, type_name, data, info)`` receives the CDR bytes."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cow_interfaces import qos as cow_qos
from cow_interfaces.registry import contract_topics
from cow_interfaces.topics import NAMESPACE, topic_spec

TYPE_NAMES = {"std_msgs/msg/Float64MultiArray", "std_msgs/msg/String"}


class RawTap:
    """Mixin for an rclpy Node; call ``start_tap()`` once the node exists."""

    def start_tap(self, discover_s: float = 0.5, topics=None):
        self._tap_subs = {}
        self._tap_types = {}
        self._tap_only = set(topics) if topics else None
        for name, spec in contract_topics().items():
            if self._tap_only is None or name in self._tap_only:
                self.tap_subscribe(name, spec.msg_type, bool(spec.transient_local))
        self.create_timer(discover_s, self._tap_discover)

    def tap_subscribe(self, topic, type_name, transient=False):
        from cow_bag.mcap_io import message_class

        if topic in self._tap_subs:
            return
        self.on_new_topic(topic, type_name, transient)
        profile = cow_qos.recorder_profile(topic) if topic_spec(topic) is not None else QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=cow_qos.RECORDER_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self._tap_types[topic] = type_name
        self._tap_subs[topic] = cow_qos.subscription(
            self, message_class(type_name), topic,
            lambda data, info, t=topic: self.on_raw(t, self._tap_types[t], data, info),
            profile, matched=getattr(self, "on_publisher_matched", None), raw=True)

    def _tap_discover(self):
        for name, types in self.get_topic_names_and_types():
            if not name.startswith(NAMESPACE + "/") or name in self._tap_subs:
                continue
            if self._tap_only is not None and name not in self._tap_only:
                continue
            for t in types:
                if t in TYPE_NAMES:
                    self.tap_subscribe(name, t, False)
                    break

    @property
    def tapped_topics(self):
        return list(self._tap_subs)

    def on_new_topic(self, topic, type_name, transient):
        """Hook: a topic is about to be tapped."""

    def on_raw(self, topic, type_name, data, info):
        raise NotImplementedError
