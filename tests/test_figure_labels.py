"""Figures and tables take their labels from the data they draw (issue 32, items 1, 3, 4): the
attribution heat map's columns are the network's own sources in θ's order, change maps print
the real change (and before → after for reversals), and the network map of an imported or a
generated network has a Circle-of-Willis panel of the ring's own extent and labels that do not
overprint each other."""
import csv
import json
import os

import numpy as np
import pytest

import anatomy
import cowsim
from cow_coordinator import figures as F
from cow_coordinator.label_layout import any_overlap
from cow_network import importer
from cow_network.build import default_network_path
from cow_network.generate import generate_network
from cow_network.loader import to_document


def test_attribution_heatmap_columns_are_the_networks_sources_in_thetas_order(tmp_path):
    """A network whose sources come as RICA, RVA, LVA, LICA: attribution.csv, summary.json and
    the heat map agree on which source feeds which territory."""
    with open(default_network_path()) as f:
        doc = json.load(f)
    order = ["RICA", "RVA", "LVA", "LICA"]
    doc["sources"] = order
    res = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                          out=str(tmp_path / "run"), figures=False)
    assert res.converged, res.message
    with open(tmp_path / "run" / "attribution.csv") as f:
        header = next(csv.reader(f))
    assert header[3:] == order
    drawn = F.run_figures(res.record, res.summary, str(tmp_path))
    heat = drawn["attribution.png"]
    assert heat["columns"] == order
    theta = np.asarray(res.record.inversion["attribution"])
    sinks = res.record.topology["sinks"]
    for terr, src in (("LMCA", "LICA"), ("RMCA", "RICA")):
        # the summary's dominant source of the territory …
        got = res.summary["attribution"][terr]
        assert max(got, key=got.get) == src
        # … is the column the figure labels with that name, for every outlet of the territory
        for j, k in enumerate(sinks):
            if k["territory"] == terr:
                assert heat["columns"][int(np.argmax(theta[j]))] == src
    # the API's table keeps the summary's values under the same names
    for terr, row in res.summary["attribution"].items():
        for src, v in row.items():
            assert res.attribution.loc[terr, src] == v


def test_a_heat_map_with_the_wrong_number_of_names_is_refused(tmp_path):
    topo = {"sinks": [{"node": "o1", "territory": "RMCA"}]}
    with pytest.raises(ValueError, match="2 columns, 4 source names"):
        F.attribution_heatmap(topo, np.ones((1, 2)), str(tmp_path / "x.png"), "t",
                              ["RICA", "LICA", "RVA", "LVA"])


def test_change_maps_label_the_real_change_and_reversals_before_and_after(tmp_path):
    from cow_studies.reproduce import flow_change

    ids = ["LPCoA", "ACoA", "RMCA", "new"]
    base = {"LPCoA": -0.146, "ACoA": -0.075, "RMCA": 2.6, "new": 0.0}
    now = {"LPCoA": -0.450, "ACoA": 0.120, "RMCA": 1.3, "new": 0.2}
    change, texts, rev = flow_change(ids, base, now)
    # −0.146 → −0.450: the flow grew 3.1-fold, +208 % (not a capped "−100")
    assert change[0] == pytest.approx(100 * (0.450 - 0.146) / 0.146)
    assert texts["LPCoA"] == "+208 %" and texts["RMCA"] == "-50 %"
    assert texts["ACoA"] == "-0.075 → +0.120 mL/s" and rev == {"ACoA"}
    assert texts["new"] == "+0.000 → +0.200 mL/s"
    # drawn on a map whose colour saturates at ±100 %: the labels keep the real values
    topo = {"nodes": [{"id": n, "xyz": list(x)} for n, x in
                      {"a": (-10, 0, 0), "b": (10, 0, 0), "c": (10, 20, 0), "d": (-10, 20, 0),
                       "e": (0, -20, 0)}.items()],
            "segments": [{"id": i, "from": a, "to": b, "label": i, "model": "1d",
                          "radius_mm": 1.0} for i, a, b in
                         (("LPCoA", "a", "b"), ("ACoA", "b", "c"), ("RMCA", "c", "d"),
                          ("new", "d", "e"))],
            "sinks": []}
    d = F.network_map(topo, change, str(tmp_path / "m.png"), "t", texts=texts,
                      reversed_ids=rev, limits=(-100, 100), flow=[now[i] for i in ids])
    assert "LPCoA +208 %" in d["labels"] and "ACoA -0.075 → +0.120 mL/s ↻" in d["labels"]


@pytest.fixture(scope="module")
def imported_topology(tmp_path_factory):
    d = tmp_path_factory.mktemp("imp")
    pts, cells, radius, labels = anatomy.geometry()
    vtp = anatomy.write_vtp(str(d / "cow.vtp"), pts, cells, radius, labels)
    doc = importer.import_centerlines(vtp, label_array="CanonicalLabel")
    res = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                          inversion={"enabled": False})
    assert res.converged, res.message
    return doc, res


def test_imported_sources_keep_their_geometry_and_the_coupling_is_compact(imported_topology):
    doc, _ = imported_topology
    xyz = {n["id"]: np.array(n["xyz"]) for n in doc["nodes"]}
    seg = {s.get("label"): s for s in doc["segments"]}
    patient = np.array([xyz[n] for s in doc["segments"] if s.get("model") != "0d"
                        for n in (s["from"], s["to"])])
    lo, hi = patient.min(axis=0), patient.max(axis=0)
    for lab, node in (("RICA", "rica0"), ("LICA", "lica0"), ("RVA", "rva0"), ("LVA", "lva0")):
        # the source starts at its own inlet, not at a made-up coupling origin
        assert np.allclose(xyz[seg[lab]["from"]], anatomy.NODES[node], atol=1e-3), lab
    for s in doc["segments"]:
        if s.get("model") == "0d":         # the generated coupling sits by the inlets
            for n in (s["from"], s["to"]):
                assert np.all(xyz[n][:2] >= lo[:2] - 1e-6) and \
                    np.all(xyz[n][:2] <= hi[:2] + 1e-6), (s["id"], n)


def _map(topology, flows, path):
    return F.network_map(topology, flows, path, "t")


def test_network_map_of_an_imported_network(imported_topology, tmp_path):
    _, res = imported_topology
    topo = res.record.topology
    d = _map(topo, res.record.mean_flow, str(tmp_path / "imp.png"))
    assert not any_overlap(d["boxes"]) and len(d["labels"]) == 18
    # the enlarged panel is the ring's extent with its margin, not the whole network's
    xyz = {n["id"]: np.array(n["xyz"][:2]) for n in topo["nodes"]}
    ring = np.array([xyz[n] for s in topo["segments"] if s.get("label") in F.CIRCLE
                     for n in (s["from"], s["to"])])
    (lo, hi) = (np.array(c) for c in d["circle_box"])
    assert np.all(lo <= ring.min(axis=0)) and np.all(hi >= ring.max(axis=0))
    span = ring.max(axis=0) - ring.min(axis=0)
    assert np.all(hi - lo <= span + 2 * (F.CIRCLE_MARGIN * span.max() + 2.0) + 1e-9)
    whole = np.array([xyz[n] for s in topo["segments"] if s["model"] == "1d"
                      for n in (s["from"], s["to"])])
    assert np.prod(hi - lo) < 0.6 * np.prod(whole.max(axis=0) - whole.min(axis=0))


def test_network_map_of_a_generated_network(tmp_path):
    doc = to_document(generate_network(120, seed=4))
    res = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                          inversion={"enabled": False})
    assert res.converged, res.message
    d = _map(res.record.topology, res.record.mean_flow, str(tmp_path / "gen.png"))
    assert not any_overlap(d["boxes"]) and len(d["labels"]) >= 18
    assert os.path.getsize(tmp_path / "gen.png") > 20000


def test_a_sweeps_levels_are_named_and_tabled(tmp_path):
    """Issue 32.8: each level's figures name its stenosis; the SweepResult has every segment's,
    vessel's and territory's flow per level and the change against level 0."""
    scen = cowsim.load_scenario("baseline", oned={"enabled": False},
                                inversion={"enabled": False})
    sw = cowsim.sweep(scen, "RP1", [0, 60], out=str(tmp_path / "sw"), figures=False)
    res = sw.results[60.0]
    drawn = F.run_figures(res.record, res.summary, str(tmp_path))
    assert drawn["network_flow.png"]["title"].startswith("baseline, RP1 60 % stenosis")
    seg, terr = sw.table("segments"), sw.table("territories", change=True)
    assert list(seg.index) == [0, 60] and set(seg.columns) == set(res.record.id_flows())
    assert (terr.loc[0] == 0).all() and terr.loc[60, "RPCA"] < 0 < seg.loc[60, "RP1"]
    ves = sw.table("vessels", change=True)
    assert ves.loc[60, "RP1"] == pytest.approx(
        res.summary["vessels"]["RP1"]["mean_flow_ml_s"]
        - sw.results[0.0].summary["vessels"]["RP1"]["mean_flow_ml_s"])
    with pytest.raises(ValueError, match="segments, vessels or territories"):
        sw.table("nodes")
