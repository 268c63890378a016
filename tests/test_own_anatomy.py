"""Bringing your own anatomy (issue 16): VTK centerlines and CSV pairs imported into network
files that validate and run as they are; bad input named in one line, no partial output."""
import json
import os

import numpy as np
import pytest

import anatomy
import cowsim
from cowtest import cow


@pytest.fixture(scope="module")
def centerlines(tmp_path_factory):
    d = tmp_path_factory.mktemp("anatomy")
    pts, cells, radius, labels = anatomy.geometry()
    return str(d), anatomy.write_vtp(str(d / "cow.vtp"), pts, cells, radius, labels), \
        (pts, cells, radius, labels)


@pytest.fixture(scope="module")
def imported(centerlines):
    d, vtp, _ = centerlines
    out = os.path.join(d, "net.json")
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel")
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        return out, json.load(f), p.stdout


def test_import_splits_at_bifurcations_merges_continuations_and_keeps_tapers(imported):
    out, doc, stdout = imported
    assert doc["format"] == "cowsim.network/2" and "4 sources" not in stdout
    segs = {s.get("label") or s["id"]: s for s in doc["segments"]}
    # every canonical vessel is one segment (the two-cell ICAs merged), none duplicated
    for v in anatomy.VESSELS:
        assert v[0] in segs, v[0]
    assert not any(k.startswith("RICA_") for k in segs)
    # the ICA follows its polyline: longer than the straight path between its ends
    a, m, b = (np.array(anatomy.NODES[n]) for n in ("rica0", "rmid", "ricat"))
    chord = np.linalg.norm(m - a) + np.linalg.norm(b - m)
    assert chord < segs["RICA"]["length"] < 1.05 * chord
    # tapers kept: 2.2 → 2.0 mm along the ICA
    r = [k[1] for k in segs["RICA"]["radii"]]
    assert r[0] > r[-1] and 2.0 <= min(r) and max(r) <= 2.2
    # orientation: from the sources downstream; the sources start at the aortic coupling
    assert [doc["segments"][i]["id"] for i in range(6)] == ["AoArch", "RArm", "RCCA", "LCCA",
                                                            "RSUB", "LSUB"]
    assert segs["RMCA"]["from"] == segs["RA1"]["from"]          # both leave the ICA terminus
    # outlets: every free end but the inlets, territories from the labelled vessels upstream
    terr = {}
    for k in doc["sinks"]:
        terr[k["territory"]] = terr.get(k["territory"], 0) + 1
    assert terr == {"RMCA": 4, "LMCA": 4, "RACA": 2, "LACA": 2, "RPCA": 1, "LPCA": 1}
    p = cow("network", "validate", out)
    assert p.returncode == 0 and "valid network" in p.stdout


def test_the_imported_network_runs_as_it_is(imported):
    out, _, _ = imported
    zerod = cowsim.simulate("baseline", network=out, oned={"enabled": False})
    assert zerod.converged, zerod.message
    full = cowsim.simulate("baseline", network=out)
    assert full.converged and full.summary["model"]["oned"], full.message
    s = full.summary
    assert set(s["zarrinkoob"]["rows"]) >= {"RICA", "LICA", "RVA", "LVA", "RMCA", "LMCA"}
    # the vessels' flows are the coupled network's (the default) over its last cycle, the
    # total the CAM's outlet state on the 0D surrogate with Eq 9's relaxed resistances: equal
    # to the outer loop's tolerance (J_n < 0.01; docs/validation.md)
    inflow = sum(s["vessels"][v]["mean_flow_ml_s"] for v in ("RICA", "LICA", "RVA", "LVA"))
    assert inflow == pytest.approx(s["total_cerebral_flow_ml_s"], rel=2e-3)
    assert s["mass_residual"] < 1e-6
    assert all(v["mean_flow_ml_s"] > 0 for v in s["territories"].values())
    assert abs(sum(s["attribution"]["RMCA"].values()) - 1) < 1e-9
    # the 1D correction changes the 0D flows little (Eq 9 on a resistive network)
    for t, v in s["territories"].items():
        assert v["mean_flow_ml_s"] == pytest.approx(
            zerod.summary["territories"][t]["mean_flow_ml_s"], rel=0.03)


def test_the_imported_network_runs_as_one_coupled_1d_network(imported):
    """``oned.mode: network`` on the imported anatomy (tapered ICAs, its own junctions and
    outlets): converged, the territories' flows within 3 % of the 0D network's, a pulse wave
    that reaches the MCA after the ICA."""
    out, _, _ = imported
    zerod = cowsim.simulate("baseline", network=out, oned={"enabled": False},
                            inversion={"enabled": False})
    net = cowsim.simulate("baseline", network=out, oned={"mode": "network"},
                          inversion={"enabled": False})
    assert net.converged, net.message
    s = net.summary
    for t, v in s["territories"].items():
        assert v["mean_flow_ml_s"] == pytest.approx(
            zerod.summary["territories"][t]["mean_flow_ml_s"], rel=0.03)
    wf = s["waveforms"]
    assert wf["RICA"]["model"] == wf["RMCA"]["model"] == "1d"
    assert 0 < wf["RICA"]["transit_time_s"] < wf["RMCA"]["transit_time_s"]
    assert 0.4 < wf["RMCA"]["pi"] < 1.6


def _ends(doc):
    used = {}
    for s in doc["segments"]:
        used[s["from"]] = used.get(s["from"], 0) + 1
        used[s["to"]] = used.get(s["to"], 0) + 1
    return used


def test_import_with_source_and_sink_files_and_no_labels(centerlines, imported, tmp_path):
    d, _, (pts, cells, radius, labels) = centerlines
    bare = anatomy.write_vtp(str(tmp_path / "bare.vtp"), pts, cells, radius, None)
    _, doc, _ = imported
    xyz = {n["id"]: n["xyz"] for n in doc["nodes"]}
    src = tmp_path / "sources.csv"
    with open(src, "w") as f:
        f.write("x_mm,y_mm,z_mm,label\n")
        for lab, node in (("RICA", "rica0"), ("LICA", "lica0"), ("RVA", "rva0"),
                          ("LVA", "lva0")):
            x, y, z = anatomy.NODES[node]
            f.write(f"{x + 0.3},{y},{z},{lab}\n")              # within the tolerance
    snk = tmp_path / "sinks.csv"
    with open(snk, "w") as f:
        f.write("x_mm,y_mm,z_mm,territory\n")
        for k in doc["sinks"]:
            x, y, z = xyz[k["node"]]
            f.write(f"{x},{y},{z},{k['territory']}\n")
    out = str(tmp_path / "bare.json")
    p = cow("network", "import", bare, "--out", out, "--sources", str(src), "--sinks", str(snk))
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc2 = json.load(f)
    assert sorted(k["territory"] for k in doc2["sinks"]) == sorted(
        k["territory"] for k in doc["sinks"])
    r = cowsim.simulate("baseline", network=out, oned={"enabled": False})
    assert r.converged
    # a point that matches no end is named
    with open(snk, "a") as f:
        f.write("500,500,500,RMCA\n")
    p = cow("network", "import", bare, "--out", str(tmp_path / "x.json"), "--sources",
            str(src), "--sinks", str(snk))
    assert p.returncode == 2 and "sink 'RMCA' at (500, 500, 500) mm matches no end" in p.stderr
    assert not os.path.exists(str(tmp_path / "x.json"))


def test_csv_pair_import(tmp_path):
    nodes = tmp_path / "nodes.csv"
    segs = tmp_path / "segments.csv"
    nodes.write_text("id,x,y,z\n" + "\n".join(f"{n},{x},{y},{z}" for n, (x, y, z) in [
        ("a", (-15, 0, -50)), ("b", (15, 0, -50)), ("j", (0, 10, 0)), ("m", (-25, 15, 5)),
        ("n", (25, 15, 5)), ("p", (0, 40, 20))]) + "\n")
    segs.write_text("id,from,to,radius,radius_to,length,label\n"
                    "ra,a,j,2.0,1.9,55,RICA\nla,b,j,2.0,,55,LICA\n"
                    "rm,j,m,1.4,1.3,30,RMCA\nlm,j,n,1.4,1.3,30,LMCA\naca,j,p,1.0,,40,RA2\n")
    out = str(tmp_path / "net.json")
    p = cow("network", "import", str(nodes), str(segs), "--out", out)
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc = json.load(f)
    ra = next(s for s in doc["segments"] if s["id"] == "ra")
    assert ra["radius"] == 2.0 and ra["radius_to"] == 1.9
    assert {k["territory"] for k in doc["sinks"]} == {"RMCA", "LMCA", "RACA"}
    r = cowsim.simulate("baseline", network=out, oned={"enabled": False},
                        inversion={"enabled": False})
    assert r.converged, r.message


def _bad_files(tmp_path, geom):
    import vtk
    pts, cells, radius, labels = geom
    out = {}
    ug = vtk.vtkUnstructuredGrid()
    p = vtk.vtkPoints()
    p.InsertNextPoint(0, 0, 0)
    ug.SetPoints(p)
    w = vtk.vtkUnstructuredGridWriter()
    out["ugrid"] = str(tmp_path / "grid.vtk")
    w.SetFileName(out["ugrid"])
    w.SetInputData(ug)
    w.Write()
    out["noradius"] = anatomy.write_vtp(str(tmp_path / "norad.vtp"), pts, cells, None, labels)
    out["nolines"] = anatomy.write_vtp(str(tmp_path / "nolines.vtp"), pts, [], radius, [])
    nan = radius.copy()
    nan[5] = np.nan
    out["nan"] = anatomy.write_vtp(str(tmp_path / "nan.vtp"), pts, cells, nan, labels)
    neg = radius.copy()
    neg[7] = -1.0
    out["negative"] = anatomy.write_vtp(str(tmp_path / "neg.vtp"), pts, cells, neg, labels)
    far = np.vstack([pts, pts[:3] + 1000.0])
    n = len(pts)
    out["disconnected"] = anatomy.write_vtp(str(tmp_path / "disc.vtp"), far,
                                            cells + [[n, n + 1, n + 2]],
                                            np.concatenate([radius, radius[:3]]),
                                            labels + ["RP2"])
    out["legacy"] = anatomy.write_vtp(str(tmp_path / "ok.vtk"), pts, cells, radius, labels,
                                      legacy=True)
    return out


@pytest.mark.parametrize("case, problem", [
    ("ugrid", "a vtkUnstructuredGrid, expected vtkPolyData"),
    ("noradius", "no point-data radius array 'MaximumInscribedSphereRadius'"),
    ("nolines", "no lines (polyline cells)"),
    ("nan", "point 5: radius nan must be a finite number > 0"),
    ("negative", "point 7: radius -1.0 must be a finite number > 0"),
    ("disconnected", "disconnected pieces"),
])
def test_bad_vtk_input_is_one_line_and_writes_nothing(centerlines, tmp_path, case, problem):
    files = _bad_files(tmp_path, centerlines[2])
    out = str(tmp_path / "out.json")
    p = cow("network", "import", files[case], "--out", out, "--label-array", "CanonicalLabel")
    assert p.returncode == 2, p.stderr
    assert problem in p.stderr and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert files[case] in p.stderr                              # the file is named
    assert not os.path.exists(out)


def test_tracts_whose_ends_are_close_but_not_shared_are_welded(centerlines, imported, tmp_path):
    """Centerline tools may write every tract with points of its own, the ends of neighbouring
    tracts close together but apart (vmtkbranchextractor): without --weld-mm that is named as
    disconnected pieces with the gap; with it the import is the shared-point one."""
    _, (pts, cells, radius, labels) = centerlines[0], centerlines[2]
    rng = np.random.default_rng(3)
    own_pts, own_r, own_cells = [], [], []
    for c in cells:
        ids = []
        for i in c:
            ids.append(len(own_pts))
            own_pts.append(np.asarray(pts[i], float) + rng.uniform(-0.02, 0.02, 3))
            own_r.append(radius[i])
        own_cells.append(ids)
    vtp = anatomy.write_vtp(str(tmp_path / "tracts.vtp"), np.array(own_pts), own_cells,
                            np.array(own_r), labels)
    out = str(tmp_path / "welded.json")
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel")
    assert p.returncode == 2 and "disconnected pieces" in p.stderr and "mm from the rest" in \
        p.stderr and "--weld-mm" in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert not os.path.exists(out)
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel",
            "--weld-mm", "0.2")
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc = json.load(f)
    _, ref, _ = imported
    by_label = lambda d: {s["label"]: s for s in d["segments"] if s.get("label")}  # noqa: E731
    welded, shared = by_label(doc), by_label(ref)
    assert set(welded) == set(shared)
    for lab, s in shared.items():                      # the ends moved by ≤ 0.035 mm each
        assert welded[lab]["length"] == pytest.approx(s["length"], abs=0.1), lab
    assert len(doc["sinks"]) == len(ref["sinks"])
    assert cowsim.simulate("baseline", network=out, oned={"enabled": False}).converged
    p = cow("network", "import", vtp, "--out", out, "--weld-mm", "-1")
    assert p.returncode == 2 and "--weld-mm -1.0: must be a distance >= 0" in p.stderr


def test_legacy_vtk_imports_like_vtp(centerlines, imported, tmp_path):
    files = _bad_files(tmp_path, centerlines[2])
    out = str(tmp_path / "legacy.json")
    p = cow("network", "import", files["legacy"], "--out", out, "--label-array",
            "CanonicalLabel")
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        legacy = json.load(f)
    assert [s["id"] for s in legacy["segments"]] == [s["id"] for s in imported[1]["segments"]]


def test_import_with_prescribed_inflows(centerlines, tmp_path):
    """--inflow gives a source a measured waveform instead of the heart: no coupling for it;
    with every source prescribed, no aortic node at all."""
    _, vtp, _ = centerlines
    t = np.arange(20) / 20
    q = 240 + 80 * np.sin(2 * np.pi * t)                       # mL/min, mean 240
    with open(tmp_path / "ica.csv", "w") as f:
        f.write("t_s,q_ml_min\n" + "".join(f"{a * 0.85:.4f},{b:.4f}\n" for a, b in zip(t, q)))
    with open(tmp_path / "va.csv", "w") as f:
        f.write("t_s,p_mmhg\n0,90\n0.5,100\n")
    out = str(tmp_path / "mixed.json")
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel",
            "--inflow", f"RICA={tmp_path / 'ica.csv'}",
            "--inflow", f"LVA={tmp_path / 'va.csv'}:20")
    assert p.returncode == 0, p.stderr
    for kind in ("RICA (flow)", "LVA (pressure)", "LICA (heart)"):
        assert kind in p.stdout
    with open(out) as f:
        doc = json.load(f)
    assert doc["aortic_node"] == "AO"
    assert "RCCA" not in {s["id"] for s in doc["segments"]}          # no coupling for RICA
    r = cowsim.simulate("baseline", network=out, oned={"enabled": False},
                        inversion={"enabled": False}).raise_for_status()
    assert r.vessels["mean_flow_ml_s"]["RICA"] == pytest.approx(4.0, rel=1e-9)

    every = [a for s in ("RICA", "LICA", "RVA", "LVA")
             for a in ("--inflow", f"{s}={tmp_path / 'ica.csv'}")]
    out = str(tmp_path / "all.json")
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel", *every)
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc = json.load(f)
    assert doc["aortic_node"] is None
    assert not any(s.get("model") == "0d" for s in doc["segments"])
    r = cowsim.simulate("baseline", network=out, oned={"enabled": False},
                        inversion={"enabled": False}).raise_for_status()
    assert r.summary["total_cerebral_flow_ml_s"] == pytest.approx(16.0, rel=1e-9)

    bad = str(tmp_path / "bad.json")
    p = cow("network", "import", vtp, "--out", bad, "--label-array", "CanonicalLabel",
            "--inflow", f"RPCA={tmp_path / 'ica.csv'}")
    assert p.returncode == 2 and "--inflow: RPCA is not a source" in p.stderr
    assert p.stderr.count("\n") == 1 and not os.path.exists(bad)


def test_labels_only_import_keeps_both_anterior_territories(tmp_path):
    """Issue 32.2: the left ICA in several pieces (ophthalmic branches) and unlabelled A2s —
    the import walked across the ACoA and gave every anterior outlet to RACA. Now each side
    keeps its outlets, and an outlet beyond a communicating artery only (a median artery off
    the ACoA) is assigned with a warning that names it and how to set it."""
    pts, cells, radius, labels = anatomy.geometry(
        branches=anatomy.ICA_BRANCHES + anatomy.MEDIAN_BRANCH, unlabelled=("RA2", "LA2"))
    vtp = anatomy.write_vtp(str(tmp_path / "lab.vtp"), pts, cells, radius, labels)
    out = str(tmp_path / "lab.json")
    p = cow("network", "import", vtp, "--out", out, "--label-array", "CanonicalLabel")
    assert p.returncode == 0, p.stderr
    with open(out) as f:
        doc = json.load(f)
    count = {}
    for k in doc["sinks"]:
        count[k["territory"]] = count.get(k["territory"], 0) + 1
    # two outlets of each A2's tree per side; the median artery goes to one side, said so
    assert sorted((count["RACA"], count["LACA"])) == [2, 3] and count["LOPH"] == 4
    warned = [ln for ln in p.stderr.splitlines() if ln.startswith("cow: warning:")]
    assert len(warned) == 1 and "(0.00, 30.00, 10.00) mm" in warned[0]
    assert "across a communicating artery" in warned[0] and "--sinks" in warned[0]
    assert doc["provenance"]["import_warnings"] == [warned[0][len("cow: warning: "):]]


def test_territory_warnings_name_a_lost_territory_and_unbalanced_sides():
    from cow_network.importer import territory_warnings

    segs = [{"label": "RA1"}, {"label": "LA1"}, {"label": "LA2"}, {"label": "RMCA"},
            {"label": "LMCA"}]
    sinks = {f"a{i}": "RACA" for i in range(15)}
    sinks.update({f"m{i}": "RMCA" for i in range(8)})
    sinks.update({f"n{i}": "LMCA" for i in range(2)})
    w = territory_warnings(segs, sinks)
    assert any(x.startswith("territory LACA: vessels are labelled for it (LA1, LA2) but no "
                            "outlet") and "--sinks" in x for x in w)
    assert any(x.startswith("territories RMCA and LMCA: 8 and 2 outlets") for x in w)
    assert not any("RACA and LACA" in x for x in w)     # one side empty: said above


def test_canonical_vessels_keep_their_direction_whatever_the_centerlines(tmp_path):
    """Issue 30.3: centerlines traced from the PCAs towards the basilar, the ACoA right to
    left and an A1 from the ACoA: the import orients them downstream, and the flows under the
    canonical labels are those of the network traced the canonical way."""
    pts, cells, radius, labels = anatomy.geometry()
    flip = {"RP1", "LP1", "ACoA", "LA1", "RPCoA"}
    cells = [c[::-1] if lab in flip else c for c, lab in zip(cells, labels)]
    vtp = anatomy.write_vtp(str(tmp_path / "rev.vtp"), pts, cells, radius, labels)
    doc = cowsim_import(vtp)
    seg = {s.get("label"): s for s in doc["segments"]}
    node = {n["id"]: tuple(n["xyz"]) for n in doc["nodes"]}
    assert node[seg["RP1"]["from"]] == node[seg["LP1"]["from"]] == node[seg["BA"]["to"]]
    assert node[seg["LA1"]["to"]] == node[seg["ACoA"]["from"]]          # left → right
    assert node[seg["RPCoA"]["from"]] == node[seg["RMCA"]["from"]]      # from the ICA side
    fwd = cowsim_import(anatomy.write_vtp(str(tmp_path / "fwd.vtp"),
                                          *anatomy.geometry()))
    a = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                        inversion={"enabled": False}).summary["vessels"]
    b = cowsim.simulate("baseline", network=fwd, oned={"enabled": False},
                        inversion={"enabled": False}).summary["vessels"]
    for lab in b:
        assert a[lab]["mean_flow_ml_s"] == pytest.approx(b[lab]["mean_flow_ml_s"], rel=1e-9,
                                                         abs=1e-12), lab


def cowsim_import(vtp):
    from cow_network.importer import import_centerlines

    return import_centerlines(vtp, label_array="CanonicalLabel")


def test_a_network_file_against_the_canonical_direction_reports_canonical_flows():
    """A network file (not imported) whose P1s, ACoA and an A1 run against the canonical
    direction: the topology marks them (canonical_sign −1) and every report under a label —
    vessels, communicating arteries and their directions, the Zarrinkoob rows — is the
    canonical one."""
    from cow_network.build import default_network_path

    with open(default_network_path()) as f:
        doc = json.load(f)
    flipped = {"RP1", "LP1", "ACoA", "RA1", "LPCoA"}
    for s in doc["segments"]:
        if s.get("label") in flipped:
            s["from"], s["to"] = s["to"], s["from"]
    opts = dict(oned={"enabled": False}, inversion={"enabled": False})
    rev = cowsim.simulate("baseline", network=doc, **opts)
    ref = cowsim.simulate("baseline", **opts)
    signs = {s["label"]: s.get("canonical_sign") for s in rev.record.topology["segments"]}
    assert all(signs[lab] == -1 for lab in flipped)
    assert all(v == 1 for k, v in signs.items() if k in ref.summary["vessels"] and
               k not in flipped)
    for lab, v in ref.summary["vessels"].items():
        assert rev.summary["vessels"][lab]["mean_flow_ml_s"] == pytest.approx(
            v["mean_flow_ml_s"], rel=1e-9, abs=1e-12), lab
    for lab, v in ref.summary["communicating"].items():
        assert rev.summary["communicating"][lab]["direction"] == v["direction"]
    assert rev.summary["zarrinkoob"]["passed"] == ref.summary["zarrinkoob"]["passed"]
