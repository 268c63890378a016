"""The Foxglove layout (cow_bag.foxglove_layout) and the derived scene topics: the shipped
layout is the one generated for the default network, and every plotted path exists."""
import json
import os
import re

import numpy as np

from cow_bag.foxglove_layout import layout, scenario_topology
from cow_bag.foxglove_scene import FLOWS_TOPIC, TOPIC, flows_schema, segment_colours
from cow_interfaces.registry import contract_topics

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))))
SHIPPED = os.path.join(ROOT, "ros2_ws", "config", "foxglove", "cowsim_default.json")


def _paths(doc):
    return [p["value"] for c in doc["configById"].values() for p in c.get("paths", [])]


def test_the_shipped_layout_is_the_generated_one():
    with open(SHIPPED) as f:
        shipped = json.load(f)
    assert shipped == layout(scenario_topology("baseline"))


def test_every_plotted_path_exists():
    topo = scenario_topology("baseline")
    doc = layout(topo)
    topics = set(contract_topics()) | {TOPIC, FLOWS_TOPIC}
    fields = set(flows_schema()["properties"])
    labels = {s["label"] for s in topo["segments"] if s.get("label")}
    paths = _paths(doc)
    assert len(paths) > len(topo["sinks"])
    rows = [s for s in topo["segments"] if s.get("oned")]
    waves = set()
    for p in paths:
        m = re.fullmatch(r"(/cow/network/oned_waveforms)\.data\[(\d+):(\d+)\]", p)
        if m:             # one field at one place of one 1D segment over the cycle's samples
            first, last = int(m[2]), int(m[3])
            assert last - first + 1 == 100, p
            row, place, field, k = np.unravel_index(first, (len(rows), 3, 4, 100))
            assert place == 1 and field in (0, 3) and k == 0, p
            waves.add((rows[row]["label"], int(field)))
            continue
        m = re.fullmatch(r"(/cow(?:/\w+)+)\.(?:data\[(\d+)\]|(\w+))", p)
        assert m, p
        topic, index, field = m.groups()
        assert topic in topics, p
        if topic == FLOWS_TOPIC:
            assert field in fields and field in labels, p
        elif topic == "/cow/cam/outlet_pressure":
            assert int(index) < len(topo["sinks"])
        else:
            assert topic == "/cow/network/convergence" and int(index) in (1, 3)
    # one outlet-pressure line per outlet, every canonical vessel of the network plotted
    assert sum("outlet_pressure" in p for p in paths) == len(topo["sinks"])
    assert {p.split(".")[-1] for p in paths if p.startswith(FLOWS_TOPIC)} == \
        labels & fields
    assert doc["configById"]["3D!network"]["topics"] == {TOPIC: {"visible": True}}
    # P and U at the middle of the CCA (1D in the coupled network, the default), ICA, MCA, BA
    assert waves == {(v, f) for v in ("RCCA", "RICA", "RMCA", "BA") for f in (0, 3)}
    assert doc["configById"]["Plot!oned_pressure"]["xAxisVal"] == "index"


def test_the_layout_plots_the_common_carotid_only_where_it_is_1d():
    from cow_coordinator.scenario import load_scenario

    for mode, plotted_cca in (("network", True), ("segments", False)):
        topo = scenario_topology(load_scenario("baseline", oned={"mode": mode}))
        doc = layout(topo)
        plotted = " ".join(_paths(doc))
        rows = [s["label"] for s in topo["segments"] if s.get("oned")]
        assert ("RCCA" in rows) == plotted_cca, mode     # 0D in the per-segment mode
        if plotted_cca:
            first = (rows.index("RCCA") * 3 + 1) * 4 * 100
            assert f"/cow/network/oned_waveforms.data[{first}:{first + 99}]" in plotted
        lines = [p["label"] for c in doc["configById"].values() for p in c.get("paths", [])
                 if p["value"].startswith("/cow/network/oned_waveforms")]
        assert ("RCCA" in lines) == plotted_cca, mode


def test_the_layout_follows_the_anatomy():
    fetal = _paths(layout(scenario_topology("fetal_pca")))
    assert f"{FLOWS_TOPIC}.RP1" not in fetal and f"{FLOWS_TOPIC}.LP1" in fetal


def test_scene_colours_show_direction_and_size():
    c = segment_colours(np.array([-2.0, 0.0, 1.0, 2.0]))
    assert c[0][0] == 1.0 and c[0][2] < 0.5            # against the positive direction: red
    assert c[3][2] == 1.0 and c[3][0] < 0.5            # along it, the largest: full blue
    assert c[1][2] == 0.25 and c[2][2] == 0.625        # no flow still visible; half as bright
