"""Recorder node: every /cow topic → run.mcap (ros2 profile, CDR, std_msgs schemas).

Messages are taken raw (no deserialisation) and written as received; the open chunk is flushed
every 0.5 s so a killed recorder leaves a file readable up to then. The ``flush`` command waits
until the recorder holds at least the message counts the coordinator has seen, so a finished
run's file contains every message of the run."""
from __future__ import annotations

import argparse
import time

from cow_bag.mcap_io import RosMcapWriter
from cow_bag.tap import RawTap
from cow_interfaces.node_base import DEFERRED, CowNode, params_of, spin_node


class RecorderNode(RawTap, CowNode):
    def __init__(self, path: str, flush_s: float = 0.5):
        self.writer = RosMcapWriter(path)
        super().__init__("recorder")
        self.start_tap()
        self.create_timer(flush_s, self.writer.flush)
        self.create_timer(0.05, self._check_flush)
        self._wanted = None

    def on_new_topic(self, topic, type_name, transient):
        self.writer.channel(topic, type_name, transient)

    def on_raw(self, topic, type_name, data, info):
        now = time.time_ns()
        src = info.get("source_timestamp") if isinstance(info, dict) else None
        self.writer.write(topic, data, now, src or now)

    def heartbeat_info(self):
        return {"recording": {t: self.count_publishers(t) for t in self.tapped_topics},
                "messages": sum(self.writer.counts.values()), "path": self.writer.path}

    def on_flush(self, cmd):
        want = params_of(cmd).get("counts") or {}
        self._wanted = ({t: int(n) for t, n in want.items()},
                        time.time() + float(params_of(cmd).get("timeout_s", 5.0)))
        return DEFERRED

    def _check_flush(self):
        if self._wanted is None:
            return
        want, deadline = self._wanted
        missing = {t: (self.writer.counts.get(t, 0), n) for t, n in want.items()
                   if self.writer.counts.get(t, 0) < n}
        if missing and time.time() < deadline:
            return
        self._wanted = None
        self.writer.flush()
        if missing:
            t, (have, n) = next(iter(missing.items()))
            self.finish(error=f"recorder: topic {t}: recorded {have} of {n} messages")
        else:
            self.finish({"messages": sum(self.writer.counts.values())})

    def on_shutdown(self):
        self.writer.close()


def main(args=None):
    parser = argparse.ArgumentParser(prog="cow_recorder_node")
    parser.add_argument("--out", required=True, help="MCAP file to write")
    ns, rest = parser.parse_known_args(args)
    return spin_node(lambda: RecorderNode(ns.out), rest)


if __name__ == "__main__":
    raise SystemExit(main())
