"""Foxglove bridge: every /cow topic forwarded, as received (CDR bytes, ros2msg schema), to a
foxglove-sdk WebSocket server on 127.0.0.1 (docs/security.md: loopback unless told otherwise),
so Foxglove Studio shows a run — live or replayed — without deserialising anything here."""
from __future__ import annotations

import time

from rclpy.node import Node

from cow_bag.mcap_io import schema_text
from cow_bag.tap import RawTap
from cow_interfaces.errors import ConfigError


class FoxgloveBridge(RawTap, Node):
    def __init__(self, host="127.0.0.1", port=8765, name="cowsim"):
        import foxglove

        try:
            server = foxglove.start_server(name=name, host=host, port=port)
        except Exception as exc:  # noqa: BLE001 — the SDK raises several kinds
            raise ConfigError(f"foxglove: cannot serve on {host}:{port} ({exc})") from None
        super().__init__("cow_foxglove_bridge")
        self._foxglove = foxglove
        self.server = server
        self.port = self.server.port if hasattr(self.server, "port") else port
        self.channels = {}
        self.forwarded = 0
        self.start_tap()

    def on_new_topic(self, topic, type_name, transient):
        fg = self._foxglove
        schema = fg.Schema(name=type_name, encoding="ros2msg",
                           data=schema_text(type_name).encode())
        self.channels[topic] = fg.Channel(topic, schema=schema, message_encoding="cdr")

    def on_raw(self, topic, type_name, data, info):
        self.channels[topic].log(bytes(data), log_time=time.time_ns())
        self.forwarded += 1

    def close(self):
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 — stopping twice is harmless
            pass
