"""The strict loader: a valid file loads; each of the malformed files below is rejected with
one line naming the file, the element and the problem (also through `cow network validate`)."""
import json
import os
import subprocess
import sys

import pytest
import yaml

from cow_network.loader import NetworkFileError, load_network, parse_network, to_document
from netdocs import small_doc

COW = os.path.join(os.path.dirname(sys.executable), "cow")


def write(tmp_path, doc, name="net.json"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc) if name.endswith(".yaml") else json.dumps(doc))
    return str(p)


def test_valid_json_and_yaml(tmp_path, doc):
    for name in ("net.json", "net.yaml"):
        net = load_network(write(tmp_path, doc, name))
        assert len(net.segments) == 7 and net.sources == ["S1", "S2"]
        assert net.segment("RICA").length == pytest.approx(0.1)        # mm → m
        assert net.segment("arch").model == "0d"


def test_round_trip_document(doc):
    net = parse_network(doc, "x")
    again = parse_network(to_document(net), "y")
    assert [(s.id, s.a, s.b) for s in again.segments] == [(s.id, s.a, s.b) for s in net.segments]
    assert [s.radius for s in again.segments] == pytest.approx([s.radius for s in net.segments])


def m(path, value):
    """Mutation: set doc[path] = value (path of keys/indices); value DELETE removes."""
    def apply(d):
        cur = d
        for k in path[:-1]:
            cur = cur[k]
        if value is DELETE:
            del cur[path[-1]]
        else:
            cur[path[-1]] = value
        return d
    return apply


DELETE = object()


def extra_node(d):
    d["nodes"].append({"id": "lonely", "xyz": [0, 0, 0]})
    d["nodes"].append({"id": "lonely2", "xyz": [0, 0, 0]})
    d["segments"].append({"id": "z", "from": "lonely", "to": "lonely2", "length": 5,
                          "radius": 1})
    return d


def source_no_sink(d):
    d["nodes"] += [{"id": "q1"}, {"id": "q2"}]
    d["segments"] += [{"id": "S3", "label": "RVA", "from": "J", "to": "q1", "length": 100,
                       "radius": 1.3},
                      {"id": "back", "from": "q1", "to": "q2", "length": 10, "radius": 1,
                       "model": "0d"},
                      {"id": "back2", "from": "q2", "to": "AO", "length": 10, "radius": 1,
                       "model": "0d"}]
    d["sources"].append("RVA")
    return d


MALFORMED = [
    ("missing field", m(["segments", 1, "radius"], DELETE), "segment 'S1': missing field 'radius'"),
    ("unknown node", m(["segments", 4, "to"], "nowhere"), "unknown node 'nowhere'"),
    ("zero radius", m(["segments", 4, "radius"], 0), "'radius' must be > 0"),
    ("negative radius", m(["segments", 4, "radius"], -1.0), "'radius' must be > 0"),
    ("zero length", m(["segments", 2, "length"], 0), "'length' must be > 0"),
    ("negative length", m(["segments", 2, "length"], -5), "'length' must be > 0"),
    ("non-numeric length", m(["segments", 2, "length"], "long"), "must be a number"),
    ("disconnected part", extra_node, "disconnected part"),
    ("sink without territory", m(["sinks", 0, "territory"], DELETE), "sink without territory"),
    ("unknown territory", m(["sinks", 0, "territory"], "XMCA"), "is not one of"),
    ("source without path", source_no_sink, "no path to any sink"),
    ("duplicate segment id", m(["segments", 5, "id"], "b1"), "duplicate segment id"),
    ("duplicate node id", m(["nodes", 6, "id"], "o1"), "duplicate node id"),
    ("unit mismatch (metres declared, mm values)", m(["units", "length"], "m"),
     "outside the plausible range"),
    ("unknown unit", m(["units", "radius"], "furlong"), "unit 'furlong' for radius"),
    ("missing units", m(["units"], DELETE), "missing field 'units'"),
    ("wrong format tag", m(["format"], "other/2"), "field 'format'"),
    ("unknown segment field", m(["segments", 0, "colour"], "red"), "unknown field 'colour'"),
    ("self loop", m(["segments", 4, "to"], "B"), "same node"),
    ("dead end not a sink", m(["sinks"], [{"node": "o1", "territory": "RMCA"},
                                           {"node": "o2", "territory": "LMCA"}]),
     "node 'o3': dead end that is not a sink"),
    ("unknown source", m(["sources", 1], "LVA"), "names unknown segment 'LVA'"),
    ("NaN coordinate", m(["nodes", 0, "xyz"], [0, float("nan"), 0]), "must be finite"),
]


@pytest.mark.parametrize("name, mutate, problem", MALFORMED, ids=[x[0] for x in MALFORMED])
def test_malformed(tmp_path, name, mutate, problem):
    # JSON has no NaN (rejected by the parser); YAML's .nan reaches the field checks
    path = write(tmp_path, mutate(small_doc()), "net.yaml" if "NaN" in name else "net.json")
    with pytest.raises(NetworkFileError) as e:
        load_network(path)
    msg = str(e.value)
    assert problem in msg, msg
    assert msg.startswith(path) and "\n" not in msg


@pytest.mark.parametrize("content, problem", [
    (b"{not json", "invalid JSON"), (b"\xff\xfe\x00", "not a UTF-8"), (b"[1,2]", "mapping")])
def test_unreadable_files(tmp_path, content, problem):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(NetworkFileError, match=problem):
        load_network(str(p))
    with pytest.raises(NetworkFileError, match="file not found"):
        load_network(str(tmp_path / "absent.json"))


def test_yaml_is_safe(tmp_path):
    p = tmp_path / "evil.yaml"
    p.write_text("!!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(NetworkFileError, match="invalid YAML"):
        load_network(str(p))


def test_cli_validate_one_line(tmp_path):
    bad = write(tmp_path, m(["segments", 4, "radius"], -1.0)(small_doc()))
    proc = subprocess.run([COW, "network", "validate", bad], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("cow: error: ")
    assert "Traceback" not in proc.stderr
    good = write(tmp_path, small_doc(), "good.json")
    proc = subprocess.run([COW, "network", "info", good], capture_output=True, text=True)
    assert proc.returncode == 0 and "sinks 3" in proc.stdout
