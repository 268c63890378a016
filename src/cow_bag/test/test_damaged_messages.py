"""A recording whose topology message is damaged (JSON broken inside it, as a flipped byte does;
found by fuzzing recorded files): `cow bag export` says which file and which message, the
Foxglove scene feed draws nothing for it and goes on."""
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from cow_bag.bagtools import export_csv
from cow_bag.foxglove_layout import scenario_topology
from cow_bag.foxglove_scene import SOURCES, SceneFeed
from cow_bag.mcap_io import RosMcapWriter
from cow_interfaces import jsonmsg
from cow_interfaces.errors import ContractError

TOPOLOGY = "/cow/network/topology"


def _recording(path, text):
    w = RosMcapWriter(path)
    w.channel(TOPOLOGY, "std_msgs/msg/String", transient_local=True)
    w.write(TOPOLOGY, serialize_message(String(data=text)), 1_000)
    w.close()
    return path


def _good_topology():
    return jsonmsg.dumps(TOPOLOGY, scenario_topology("baseline"), 1)


def test_export_names_the_file_and_the_damaged_message(tmp_path):
    good = _good_topology()
    ok = _recording(str(tmp_path / "ok.mcap"), good)
    assert export_csv(ok, TOPOLOGY, str(tmp_path / "ok.csv")) == 1
    bad = _recording(str(tmp_path / "bad.mcap"), good[:-1].replace(",", ";", 1))
    with pytest.raises(ContractError) as e:
        export_csv(bad, TOPOLOGY, str(tmp_path / "bad.csv"))
    msg = str(e.value)
    assert msg.startswith(f"{bad}: the message at log time 1000 ns: topic {TOPOLOGY}")
    assert "\n" not in msg


def test_the_scene_feed_skips_a_message_it_cannot_decode():
    feed = SceneFeed()
    assert SOURCES[0] == TOPOLOGY
    bad = serialize_message(String(data="{not json"))
    assert feed.on_message(TOPOLOGY, bad, 1) is False
    assert feed.rejected == 1 and feed.topology is None
    assert feed.on_message(TOPOLOGY, serialize_message(String(data=_good_topology())), 2) is False
    assert feed.rejected == 1 and len(feed.topology["segments"]) > 0
