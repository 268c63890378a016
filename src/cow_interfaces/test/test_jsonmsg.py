import json

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from cow_interfaces import jsonmsg
from cow_interfaces.errors import ContractError
from cow_interfaces.topics import COMMAND, JSON_TOPICS, TOPOLOGY


@pytest.mark.parametrize("topic", sorted(JSON_TOPICS))
def test_round_trip(topic):
    spec = JSON_TOPICS[topic]
    payload = {k: 1 for k in spec.required}
    msg = deserialize_message(serialize_message(jsonmsg.to_msg(topic, payload, 9)), String)
    body = jsonmsg.from_msg(topic, msg, expect_request=9)
    assert body["version"] == 1 and body["request_id"] == 9
    assert all(body[k] == 1 for k in spec.required)


@pytest.mark.parametrize("text, problem", [
    ("not json", "invalid JSON"),
    ("[1, 2]", "not an object"),
    (json.dumps({"version": 2, "target": "x", "phase": "y"}), "protocol version 2"),
    (json.dumps({"version": 1, "target": "x"}), "missing field(s) phase"),
    (json.dumps({"version": 1, "target": "x", "phase": "y", "request_id": -3}), "request_id"),
    (json.dumps({"version": 1, "target": "x", "phase": "y", "request_id": "7"}), "request_id"),
    ('{"version": 1, "target": "x", "phase": NaN}', "invalid JSON"),
])
def test_rejections(text, problem):
    with pytest.raises(ContractError) as e:
        jsonmsg.from_msg(COMMAND.name, String(data=text))
    assert problem in str(e.value) and COMMAND.name in str(e.value)


def test_no_nan_out_and_stale_id():
    with pytest.raises(ContractError, match="NaN"):
        jsonmsg.dumps(TOPOLOGY.name, {"x": float("nan")})
    msg = jsonmsg.to_msg(COMMAND.name, {"target": "a", "phase": "b"}, 3)
    with pytest.raises(ContractError, match="does not answer"):
        jsonmsg.from_msg(COMMAND.name, msg, expect_request=4)
    with pytest.raises(ContractError, match="not a JSON topic"):
        jsonmsg.dumps("/cow/heart/aortic_pressure", {})
