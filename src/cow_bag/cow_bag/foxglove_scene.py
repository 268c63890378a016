"""What Foxglove shows of a run beyond its own topics, derived from them:

* ``/cow/scene/network`` (foxglove.SceneUpdate): every segment a line between its nodes (the
  topology's coordinates, mm → m, frame ``cow``), coloured by its cycle-mean flow — blue for
  flow along the segment's positive direction, red against it, brighter the larger |Q|
  relative to the largest — with the canonical labels as text;
* ``/cow/scene/cow_flows`` (JSON, schema cowsim.CowFlows): the cycle-mean flow of every
  canonical segment of the network by label (mL/s), for Plot panels (``.RICA``, ``.ACoA`` …).

Built from the run's messages (topology, segment flows), so a live run and a replayed recording
show the same (docs/tools.md, "Foxglove")."""
from __future__ import annotations

import numpy as np

from cow_interfaces.labels import SEGMENTS

TOPIC = "/cow/scene/network"
FLOWS_TOPIC = "/cow/scene/cow_flows"
FRAME = "cow"
SOURCES = ("/cow/network/topology", "/cow/network/segment_flow")


def segment_colours(mean_flow):
    """(r, g, b) per segment: blue along, red against the positive direction, the intensity
    |Q| / max |Q| (a floor of 0.25 keeps a segment without flow visible)."""
    q = np.asarray(mean_flow, float)
    top = float(np.max(np.abs(q))) if q.size else 0.0
    level = 0.25 + 0.75 * (np.abs(q) / top if top > 0 else np.zeros_like(q))
    return [(lv, 0.15, 0.15) if v < 0 else (0.15, 0.3, lv) for v, lv in zip(q, level)]


def network_scene(topology, mean_flow, timestamp_ns=None):
    """A foxglove SceneUpdate of the network coloured by ``mean_flow`` (mL/s, topology
    order)."""
    from foxglove import messages as m

    xyz = {n["id"]: [c / 1000.0 for c in n["xyz"]] for n in topology["nodes"]}
    points, colours, texts = [], [], []
    for s, rgb in zip(topology["segments"], segment_colours(mean_flow)):
        a, b = xyz[s["from"]], xyz[s["to"]]
        col = m.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
        points += [m.Point3(x=a[0], y=a[1], z=a[2]), m.Point3(x=b[0], y=b[1], z=b[2])]
        colours += [col, col]
        if s.get("label") in SEGMENTS:
            mid = [(u + v) / 2.0 for u, v in zip(a, b)]
            texts.append(m.TextPrimitive(pose=m.Pose(position=m.Vector3(x=mid[0], y=mid[1],
                                                                       z=mid[2])),
                                         billboard=True, font_size=12.0, scale_invariant=True,
                                         color=m.Color(r=1.0, g=1.0, b=1.0, a=1.0),
                                         text=s["label"]))
    line = m.LinePrimitive(type=m.LinePrimitiveLineType.LineList, thickness=4.0,
                           scale_invariant=True, points=points, colors=colours)
    ts = None if timestamp_ns is None else m.Timestamp.from_epoch_secs(timestamp_ns / 1e9)
    return m.SceneUpdate(entities=[m.SceneEntity(timestamp=ts, frame_id=FRAME, id="network",
                                                 lines=[line], texts=texts)])


class SceneFeed:
    """Turns the run's topology and segment-flow messages (CDR, as received or recorded) into
    scene updates for the Foxglove server of this process (cow_bag.foxglove_server)."""

    def __init__(self):
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        # both channels advertised at once, so a client can subscribe before the run's first
        # flows (a short run's last ones could otherwise be sent before a subscription made
        # when the topology arrived)
        self.channel = SceneUpdateChannel(TOPIC)
        self.flows = foxglove.Channel(FLOWS_TOPIC, message_encoding="json",
                                      schema=flows_schema())
        self.topology = None
        self.rejected = 0                 # messages that did not decode

    def on_message(self, topic, data, log_ns):
        """Feed one message; returns True when it produced a scene update. A message that does
        not decode (a damaged recording, a foreign publisher) draws nothing: the viewer keeps
        the last good scene (the raw message is forwarded as it is, by the caller)."""
        from cow_interfaces.errors import ContractError

        try:
            return self._on_message(topic, data, log_ns)
        except ContractError:
            self.rejected += 1
            return False

    def _on_message(self, topic, data, log_ns):
        from cow_bag.mcap_io import deserialize
        from cow_interfaces import arrays, jsonmsg

        if topic == SOURCES[0]:
            self.topology = jsonmsg.from_msg(topic, deserialize("std_msgs/msg/String", data))
            return False
        if topic != SOURCES[1] or self.topology is None:
            return False
        flow = arrays.from_msg(topic, deserialize("std_msgs/msg/Float64MultiArray", data))
        q = flow.values.mean(axis=1)
        if q.shape[0] != len(self.topology["segments"]):
            return False                  # a message of another condition's topology
        self.channel.log(network_scene(self.topology, q, log_ns), log_time=log_ns)
        self.flows.log({s["label"]: float(v) for s, v in zip(self.topology["segments"], q)
                        if s.get("label") in SEGMENTS}, log_time=log_ns)
        return True


def flows_schema() -> dict:
    """JSON schema of /cow/scene/cow_flows: a number (mL/s) per canonical label."""
    return {"title": "cowsim.CowFlows", "type": "object",
            "properties": {lab: {"type": "number", "description": f"{lab} mean flow, mL/s"}
                           for lab in SEGMENTS}}
