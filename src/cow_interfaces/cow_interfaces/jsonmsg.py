"""JSON messages on std_msgs/String topics (command, status, topology, paths, metrics).

Every payload is one JSON object with ``version`` (= PROTOCOL_VERSION) and ``request_id`` (the
command it answers, or null for unsolicited messages such as heartbeats)."""
from __future__ import annotations

import json

from cow_interfaces.errors import ContractError
from cow_interfaces.topics import PROTOCOL_VERSION, json_spec

MAX_JSON_BYTES = 64 * 1024 * 1024


def dumps(topic: str, payload: dict, request_id=None) -> str:
    """The message text of ``payload``; NaN and inf anywhere are refused (JSON has none, and
    Python's json would write them)."""
    if json_spec(topic) is None:
        raise ContractError(f"topic {topic}: not a JSON topic of the cowsim contract")
    body = {"version": PROTOCOL_VERSION, "request_id": request_id, **payload}
    try:
        return json.dumps(body, separators=(",", ":"), allow_nan=False)
    except ValueError:
        raise ContractError(f"topic {topic}: payload contains NaN or inf") from None


def to_msg(topic: str, payload: dict, request_id=None):
    from std_msgs.msg import String

    return String(data=dumps(topic, payload, request_id))


def loads(topic: str, text, expect_request=None) -> dict:
    """Parse and check a JSON message received on ``topic``."""
    spec = json_spec(topic)
    if spec is None:
        raise ContractError(f"topic {topic}: not a JSON topic of the cowsim contract")
    if not isinstance(text, str):
        raise ContractError(f"topic {topic}: message is not a String")
    if len(text) > MAX_JSON_BYTES:
        raise ContractError(f"topic {topic}: message of {len(text)} bytes exceeds the limit")
    try:
        body = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        raise ContractError(f"topic {topic}: invalid JSON ({exc})") from None
    if not isinstance(body, dict):
        raise ContractError(f"topic {topic}: JSON payload is not an object")
    if body.get("version") != PROTOCOL_VERSION:
        raise ContractError(f"topic {topic}: protocol version {body.get('version')!r}, "
                            f"expected {PROTOCOL_VERSION}")
    rid = body.get("request_id")
    if rid is not None and (not isinstance(rid, int) or isinstance(rid, bool) or rid < 0):
        raise ContractError(f"topic {topic}: request_id {rid!r} is not a non-negative integer")
    missing = [k for k in spec.required if k not in body]
    if missing:
        raise ContractError(f"topic {topic}: missing field(s) {', '.join(missing)}")
    if expect_request is not None and rid != expect_request:
        raise ContractError(f"topic {topic}: request id {rid} does not answer the pending "
                            f"request {expect_request}")
    return body


def _reject_constant(name):
    raise ValueError(f"{name} is not allowed")


def from_msg(topic: str, msg, expect_request=None) -> dict:
    try:
        text = msg.data
    except AttributeError:
        raise ContractError(f"topic {topic}: message is not a String") from None
    return loads(topic, text, expect_request)
