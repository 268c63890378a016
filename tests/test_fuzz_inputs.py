"""Property-based fuzzing of every input parser (issue 7.1): networks, scenarios (through the
whole pre-run check), array messages and JSON messages. Every malformed input must give a
one-line error naming where it came from — never a traceback (any other exception fails the
test), never a hang (each case is bounded by hypothesis' deadline).

The case counts are recorded in build/reliability/fuzz_<kind>.json for docs/reliability.md."""
import copy
import json
import math
import os

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from std_msgs.msg import MultiArrayDimension, String

from cowtest import ROOT, record_figure
from cow_coordinator.run import prepare
from cow_coordinator.scenario import parse_scenario
from cow_interfaces import arrays, jsonmsg
from cow_interfaces.errors import CowError
from cow_interfaces.topics import ARRAY_TOPICS, JSON_TOPICS
from cow_network.loader import parse_network, read_document

os.environ.setdefault("COWSIM_WORKSPACE", os.path.join(ROOT, "ros2_ws"))
NETWORK_FILE = os.path.join(ROOT, "src", "cow_network", "cow_network", "data",
                            "default_network.json")
BASE_NETWORK = read_document(NETWORK_FILE)
with open(os.path.join(ROOT, "ros2_ws", "config", "scenarios", "fetal_pca.yaml")) as f:
    BASE_SCENARIO = yaml.safe_load(f)
SCENARIO_FILE = os.path.join(ROOT, "ros2_ws", "config", "scenarios", "fuzz.yaml")

CASES = {"network": 0, "scenario": 0, "array_message": 0, "json_message": 0}
ERRORS = {k: 0 for k in CASES}
FUZZ = settings(max_examples=300, deadline=5000, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 12, 10 ** 12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.just(""), st.just([]), st.just({}), st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
    st.sampled_from(["../../etc/passwd", "/dev/zero", "nan", "1e400", "RICA", "0d", "1d"]))


def _paths(obj, prefix=()):
    """Every (path, value) of a nested document."""
    yield prefix, obj
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


def _mutate(doc, draw, n_max=3):
    """Up to n_max edits of a deep copy: replace a value by junk, delete a key or item,
    add an unknown key, or duplicate a list item."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, n_max))):
        paths = [p for p, _ in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        op = draw(st.sampled_from(["junk", "junk", "delete", "unknown", "duplicate"]))
        if op == "junk":
            parent[key] = draw(JUNK)
        elif op == "delete":
            del parent[key]
        elif op == "unknown" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = draw(JUNK)
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
    return doc


def _check_error(exc, where, kind):
    msg = str(exc)
    assert isinstance(exc, CowError), f"{type(exc).__name__}: {msg}"
    assert msg and "\n" not in msg, repr(msg)
    assert where in msg, (where, msg)
    assert "Traceback" not in msg
    ERRORS[kind] += 1


@FUZZ
@given(st.data())
def _fuzz_networks(data):
    CASES["network"] += 1
    doc = _mutate(BASE_NETWORK, data.draw)
    try:
        net = parse_network(doc, "fuzz_network.json")
    except Exception as exc:  # noqa: BLE001 — the property: only CowErrors, one line
        _check_error(exc, "fuzz_network.json", "network")
        return
    assert net.segments and net.sinks          # accepted only when it is still a network


@FUZZ
@given(st.data())
def _fuzz_scenarios(data):
    CASES["scenario"] += 1
    doc = _mutate(BASE_SCENARIO, data.draw)
    if data.draw(st.booleans()):               # also edits deep in the sections
        section = data.draw(st.sampled_from(["cam", "oned", "heart", "inversion", "outer",
                                             "timeouts"]))
        doc[section] = _mutate({"x": 1, **(doc.get(section) or {})}
                               if isinstance(doc.get(section), dict) else {"x": 1},
                               data.draw)
    try:
        prepare(parse_scenario(doc, SCENARIO_FILE))
    except Exception as exc:  # noqa: BLE001
        _check_error(exc, SCENARIO_FILE, "scenario")


def _array_msg(topic, data_draw):
    spec = ARRAY_TOPICS[topic]
    shape = tuple(len(a.fields) if a.fields else data_draw(st.integers(1, 4)) for a in spec.axes)
    period = 1.0 if any(a.name == "time" for a in spec.axes) else None
    return arrays.to_msg(topic, np.full(shape, 0.5), 7, "scenario:1.0", period)


@FUZZ
@given(st.data())
def _fuzz_array_messages(data):
    CASES["array_message"] += 1
    topic = data.draw(st.sampled_from(sorted(ARRAY_TOPICS)))
    msg = _array_msg(topic, data.draw)
    edit = data.draw(st.sampled_from(["data", "nan", "dims", "label", "size", "stride",
                                      "meta", "offset", "extra_dim", "empty"]))
    dims = list(msg.layout.dim)
    if edit == "data":
        msg.data = [float(v) for v in data.draw(st.lists(st.floats(-1e3, 1e3), max_size=20))]
    elif edit == "nan":
        vals = list(msg.data)
        vals[data.draw(st.integers(0, len(vals) - 1))] = data.draw(
            st.sampled_from([math.nan, math.inf, -math.inf]))
        msg.data = vals
    elif edit in ("label", "size", "stride"):
        d = dims[data.draw(st.integers(0, len(dims) - 1))]
        if edit == "label":
            d.label = data.draw(st.one_of(st.text(max_size=30), st.sampled_from(
                ["cowsim/2;req=7", "cowsim/1;req=-1", "cowsim/1;req=x", "cowsim/1;unit=furlong",
                 "outlet", "time[s]", ""])))
        elif edit == "size":
            d.size = data.draw(st.integers(0, 10 ** 6))
        else:
            d.stride = data.draw(st.integers(0, 10 ** 6))
    elif edit == "meta":
        dims[-1].label = data.draw(st.sampled_from([
            "cowsim/1;req=7;unit=mmHg", "cowsim/0;req=7", "ros/1;req=7", "cowsim/1;req=99999999999"
            "9999999999", "cowsim/1;req=7;it=" + "x" * 300, "cowsim/1", "cowsim/1;req=;"]))
    elif edit == "offset":
        msg.layout.data_offset = data.draw(st.integers(1, 100))
    elif edit == "extra_dim":
        msg.layout.dim = dims + [MultiArrayDimension(label="extra", size=1, stride=1)]
    elif edit == "empty":
        msg.layout.dim = []
        msg.data = []
    try:
        out = arrays.from_msg(topic, msg)
    except Exception as exc:  # noqa: BLE001
        _check_error(exc, topic, "array_message")
        return
    assert np.all(np.isfinite(out.values))     # accepted only when it is a valid message


@FUZZ
@given(st.data())
def _fuzz_json_messages(data):
    CASES["json_message"] += 1
    topic = data.draw(st.sampled_from(sorted(JSON_TOPICS)))
    good = json.loads(jsonmsg.dumps(topic, {"node": "cam", "state": "ready", "segments": [],
                                             "target": "cam", "phase": "init"}, 3))
    kind = data.draw(st.sampled_from(["text", "mutate", "constant", "deep"]))
    if kind == "text":
        text = data.draw(st.text(max_size=200))
    elif kind == "mutate":
        text = json.dumps(_mutate(good, data.draw))
    elif kind == "constant":
        text = json.dumps(good)[:-1] + ', "x": ' + data.draw(
            st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999"])) + "}"
    else:
        text = "[" * data.draw(st.integers(100, 100000)) + "]" * 3
    msg = String(data=text)
    try:
        jsonmsg.from_msg(topic, msg)
    except Exception as exc:  # noqa: BLE001
        _check_error(exc, topic, "json_message")


def _run_property(kind, prop):
    """Run one property to the end, then check it really ran its cases and record the counts
    (build/reliability/fuzz_<kind>.json). Each test is self-contained: xdist may run them on
    any worker in any order."""
    CASES[kind] = ERRORS[kind] = 0
    prop()
    assert CASES[kind] >= 250, (kind, CASES[kind])
    record_figure(f"fuzz_{kind}", {"cases": CASES[kind], "clear_errors": ERRORS[kind],
                                   "tracebacks": 0})


def test_malformed_networks():
    _run_property("network", _fuzz_networks)


def test_malformed_scenarios():
    _run_property("scenario", _fuzz_scenarios)


def test_malformed_array_messages():
    _run_property("array_message", _fuzz_array_messages)


def test_malformed_json_messages():
    _run_property("json_message", _fuzz_json_messages)
