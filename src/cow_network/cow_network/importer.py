"""Segmented anatomy → a network file (`cow network import`; docs/own-anatomy.md).

Inputs:

* VTK PolyData centerlines (``.vtp``, or legacy ``.vtk``) as vmtk's centerline tools write them:
  polyline cells, points shared at bifurcations, a point-data radius array (default
  ``MaximumInscribedSphereRadius``) and, optionally, a cell-data string array holding the
  canonical labels (architecture.md) of the vessels;
* a CSV pair: nodes ``id,x,y,z`` and segments ``id,from,to,radius[,radius_to],length[,label]``.

From the centerlines a graph of points is built (coincident points merged); the network's
nodes are the points where the graph branches, ends, or the label changes; every chain of
points between two nodes is one segment, whose length is the length of its polyline and whose
radius profile is kept (``radii``: a tapered segment; at a branch point a chain takes the
radius of its next point, the centerline's radius there being the junction's). Chains of one
vessel that continue each other at a point of degree 2 are one segment (they are merged).

Sources (the inflow arteries) and sinks (outlets and their territories) come from CSV files of
points (``--sources``: x_mm,y_mm,z_mm,label; ``--sinks``: x_mm,y_mm,z_mm,territory), each
matched to the nearest end point within a tolerance, or — when the centerlines carry labels —
from them: an end of a RICA/LICA/RVA/LVA segment is that source, and every other end is an
outlet of the territory of the nearest labelled vessel upstream (TERRITORY_OF_LABEL).

An imported network gets the default inflow: the heart's aortic pressure through a generated
aortic coupling (:func:`aortic_coupling`: the supra-aortic 0D elements of the default network,
Alastruey et al. 2007), and every outlet the CAM bed of its territory, so `cow run` works on it
as it is. Every problem is one line naming the file and the element; nothing is written unless
the whole import succeeds (the caller writes the document)."""
from __future__ import annotations

import csv
import math
import os
from collections import defaultdict

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import SOURCES
from cow_network.inlets import InflowError, parse_inflow, waveform_kind
from cow_network.loader import FORMAT_2, LENGTH_UNITS, parse_network
from cow_network.orientation import base_label, upstream_end

DEFAULT_RADIUS_ARRAY = "MaximumInscribedSphereRadius"
#: where an imported outlet belongs when the centerlines are labelled: the territory of the
#: nearest labelled vessel upstream of it
TERRITORY_OF_LABEL = {
    "RMCA": "RMCA", "LMCA": "LMCA", "RA1": "RACA", "LA1": "LACA", "RA2": "RACA",
    "LA2": "LACA", "RP1": "RPCA", "LP1": "LPCA", "RP2": "RPCA", "LP2": "LPCA",
    "RSCA": "RCER", "LSCA": "LCER", "RAICA": "RCER", "LAICA": "LCER", "RPICA": "RCER",
    "LPICA": "LCER", "ROA": "ROPH", "LOA": "LOPH",
}
#: the supra-aortic 0D coupling elements (Alastruey et al. 2007, Table 1; as in the default
#: network): id → (from, to, length mm, radius mm); each source hangs off its element's end;
#: the common carotids are 1D vessels of the coupled network (network_model 1d)
COUPLING = {
    "AoArch": ("AO", "ARCH", 99.0, 11.2), "RArm": ("ARCH", "BCT", 34.0, 6.2),
    "RCCA": ("BCT", "RCCA_E", 177.0, 2.5), "LCCA": ("ARCH", "LCCA_E", 208.0, 2.5),
    "RSUB": ("BCT", "RSUB_E", 34.0, 4.23), "LSUB": ("ARCH", "LSUB_E", 34.0, 4.23),
}
#: the coupling element each canonical source hangs off (other sources: from the arch)
SOURCE_COUPLING = {"RICA": ("AoArch", "RArm", "RCCA"), "LICA": ("AoArch", "LCCA"),
                   "RVA": ("AoArch", "RArm", "RSUB"), "LVA": ("AoArch", "LSUB")}


class ImportFailed(ConfigError):
    pass


# ---------------------------------------------------------------------------- reading
def read_polydata(path, radius_array=DEFAULT_RADIUS_ARRAY, label_array=None):
    """(points (n × 3), lines [[point ids]], radii (n), cell labels or None) of a VTK file."""
    if not os.path.isfile(path):
        raise ImportFailed(f"{path}: file not found")
    try:
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
    except ImportError as exc:                      # pragma: no cover — vtk is in the lock
        raise ImportFailed(f"{path}: the vtk package is needed to read VTK files ({exc})")
    if path.endswith(".vtp"):
        reader = vtk.vtkXMLGenericDataObjectReader()
    elif path.endswith(".vtk"):
        reader = vtk.vtkGenericDataObjectReader()
    else:
        raise ImportFailed(f"{path}: not a VTK file (.vtp or .vtk)")
    reader.SetFileName(path)
    out = vtk.vtkOutputWindow()        # VTK prints reader errors to stderr: collect them
    errors = vtk.vtkStringOutputWindow()
    vtk.vtkOutputWindow.SetInstance(errors)
    try:
        reader.Update()
    finally:
        vtk.vtkOutputWindow.SetInstance(out)
    data = reader.GetOutput()
    if data is None or errors.GetOutput().strip() and data.GetNumberOfPoints() == 0:
        raise ImportFailed(f"{path}: not a readable VTK file")
    if not isinstance(data, vtk.vtkPolyData):
        raise ImportFailed(f"{path}: a {data.GetClassName()}, expected vtkPolyData "
                           f"(centerlines)")
    n = data.GetNumberOfPoints()
    if n == 0 or data.GetNumberOfLines() == 0:
        raise ImportFailed(f"{path}: no lines (polyline cells) in the PolyData")
    pts = vtk_to_numpy(data.GetPoints().GetData()).astype(float).reshape(n, 3)
    arr = data.GetPointData().GetArray(radius_array)
    if arr is None:
        names = [data.GetPointData().GetArrayName(i)
                 for i in range(data.GetPointData().GetNumberOfArrays())]
        raise ImportFailed(f"{path}: no point-data radius array {radius_array!r} (arrays: "
                           f"{', '.join(map(str, names)) or 'none'}; choose one with "
                           f"--radius-array)")
    radii = vtk_to_numpy(arr).astype(float).reshape(n, -1)[:, 0]
    lines, cells = [], data.GetLines()
    cells.InitTraversal()
    ids = vtk.vtkIdList()
    cell_of_line = []
    line_cells = _line_cell_ids(data)
    while cells.GetNextCell(ids):
        lines.append([ids.GetId(k) for k in range(ids.GetNumberOfIds())])
        cell_of_line.append(line_cells[len(cell_of_line)])
    labels = None
    if label_array:
        la = data.GetCellData().GetAbstractArray(label_array)
        if la is None:
            raise ImportFailed(f"{path}: no cell-data label array {label_array!r}")
        labels = []
        for c in cell_of_line:
            v = la.GetValue(c) if hasattr(la, "GetValue") else la.GetVariantValue(c).ToString()
            labels.append(str(v).strip() or None)
    return pts, lines, radii, labels


def _line_cell_ids(data):
    """Cell ids of the line cells, in the order GetLines() traverses them (vertices come
    first in a PolyData's cell numbering)."""
    first = data.GetNumberOfVerts()
    return [first + k for k in range(data.GetNumberOfLines())]


def read_csv_pair(paths):
    """(nodes {id: xyz}, segments [dict]) of a nodes CSV and a segments CSV (either order)."""
    nodes, segs = None, None
    for path in paths:
        if not os.path.isfile(path):
            raise ImportFailed(f"{path}: file not found")
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
        header = set(rows[0]) if rows else set()
        if {"id", "from", "to", "radius", "length"} <= header:
            segs = (path, rows)
        elif {"id", "x", "y", "z"} <= header:
            nodes = (path, rows)
        else:
            raise ImportFailed(f"{path}: header must be id,x,y,z (nodes) or "
                               f"id,from,to,radius[,radius_to],length[,label] (segments)")
    if nodes is None or segs is None:
        raise ImportFailed("network import: a CSV pair needs a nodes file (id,x,y,z) and a "
                           "segments file (id,from,to,radius[,radius_to],length[,label])")
    out_nodes = {}
    for i, r in enumerate(nodes[1], 2):
        nid = (r["id"] or "").strip()
        if not nid or nid in out_nodes:
            raise ImportFailed(f"{nodes[0]}: line {i}: missing or duplicate node id {nid!r}")
        out_nodes[nid] = tuple(_num(nodes[0], i, k, r[k]) for k in ("x", "y", "z"))
    out_segs = []
    for i, r in enumerate(segs[1], 2):
        sid = (r["id"] or "").strip()
        for k in ("from", "to"):
            if r[k] not in out_nodes:
                raise ImportFailed(f"{segs[0]}: line {i}: segment {sid!r}: {k} node "
                                   f"{r[k]!r} is not in {nodes[0]}")
        s = {"id": sid, "from": r["from"], "to": r["to"],
             "radius": _positive(segs[0], i, "radius", r["radius"]),
             "length": _positive(segs[0], i, "length", r["length"])}
        if (r.get("radius_to") or "").strip():
            s["radius_to"] = _positive(segs[0], i, "radius_to", r["radius_to"])
        if (r.get("label") or "").strip():
            s["label"] = r["label"].strip()
        out_segs.append(s)
    return out_nodes, out_segs


def _num(path, line, key, text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ImportFailed(f"{path}: line {line}: {key} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ImportFailed(f"{path}: line {line}: {key} {text!r} is not finite")
    return v


def _positive(path, line, key, text):
    v = _num(path, line, key, text)
    if v <= 0:
        raise ImportFailed(f"{path}: line {line}: {key} must be > 0 (got {text})")
    return v


def read_points(path, what):
    """[(xyz in mm, name)] of a --sources (label) or --sinks (territory) CSV."""
    col = "label" if what == "sources" else "territory"
    if not os.path.isfile(path):
        raise ImportFailed(f"{path}: file not found")
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows or not {"x_mm", "y_mm", "z_mm", col} <= set(rows[0]):
        raise ImportFailed(f"{path}: header must be x_mm,y_mm,z_mm,{col}")
    out = []
    for i, r in enumerate(rows, 2):
        name = (r[col] or "").strip()
        if not name:
            raise ImportFailed(f"{path}: line {i}: empty {col}")
        out.append((np.array([_num(path, i, k, r[k]) for k in ("x_mm", "y_mm", "z_mm")]),
                    name, i))
    return out


# ---------------------------------------------------------------------------- graph
def weld_points(pts, lines, size, weld):
    """The representative of every point (the smallest id of its group): points within 10⁻⁶ of
    the model's ``size`` are one point, and with ``weld`` (file units) each free line end (a
    first or last point no other line shares) also joins the nearest point of another line
    within that distance — tracts whose ends are close but not shared, as centerline tools
    write them."""
    from scipy.spatial import cKDTree

    tree = cKDTree(pts)
    rep = _groups(len(pts), [tuple(p) for p in tree.query_pairs(1e-6 * size,
                                                               output_type="ndarray")])
    if not weld:
        return rep
    uses = defaultdict(int)                       # representative → line points on it
    line_of = defaultdict(set)                    # representative → the lines through it
    for c, ln in enumerate(lines):
        for q in ln:
            uses[int(rep[q])] += 1
            line_of[int(rep[q])].add(c)
    pairs = []
    for c, ln in enumerate(lines):
        for end in {ln[0], ln[-1]}:
            if uses[int(rep[end])] != 1:
                continue                           # shared already: a junction, not a gap
            near = [q for q in tree.query_ball_point(pts[end], weld)
                    if line_of.get(int(rep[q])) and c not in line_of[int(rep[q])]]
            if near:
                d = np.linalg.norm(pts[near] - pts[end], axis=1)
                pairs.append((int(rep[end]), int(rep[near[int(np.argmin(d))]])))
    return _groups(len(pts), pairs, rep)


def _groups(n, pairs, rep=None):
    """Each point's representative (the smallest id of its group) once ``pairs`` of
    representatives are joined (on top of ``rep``)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rep = np.arange(n) if rep is None else rep
    if not pairs:
        return rep
    a, b = np.array(pairs, np.int64).T
    _, comp = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)),
                                   directed=False)
    first = np.full(comp.max() + 1, n, np.int64)
    np.minimum.at(first, comp, np.arange(n))
    return first[comp][rep]


def centerline_graph(path, pts, lines, radii, labels, scale, weld_mm=None):
    """Chains of points between branch points: [(point ids, label)] and the merged points.
    ``weld_mm``: also join line ends to another line's nearest point within that distance
    (:func:`weld_points`)."""
    if not np.all(np.isfinite(pts)):
        raise ImportFailed(f"{path}: non-finite point coordinates")
    bad = np.flatnonzero(~np.isfinite(radii) | (radii <= 0))
    used = sorted({p for ln in lines for p in ln})
    bad = [b for b in bad if b in set(used)]
    if bad:
        raise ImportFailed(f"{path}: point {bad[0]}: radius {float(radii[bad[0]])!r} must be a "
                           f"finite number > 0")
    size = float(np.ptp(pts[used], axis=0).max()) if used else 1.0
    rep = weld_points(pts, lines, size or 1.0, weld_mm / (scale * 1e3) if weld_mm else None)
    nbrs = defaultdict(set)
    edge_label = {}
    for c, ln in enumerate(lines):
        ln = [int(rep[p]) for p in ln]
        for a, b in zip(ln, ln[1:]):
            if a == b:
                continue
            nbrs[a].add(b)
            nbrs[b].add(a)
            lab = labels[c] if labels else None
            prev = edge_label.setdefault(frozenset((a, b)), lab)
            if prev is None and lab is not None:
                edge_label[frozenset((a, b))] = lab
    if not nbrs:
        raise ImportFailed(f"{path}: the lines have no two distinct points")
    # connected pieces
    seen, pieces = set(), []
    for start in sorted(nbrs):
        if start in seen:
            continue
        comp, stack = [], [start]
        seen.add(start)
        while stack:
            p = stack.pop()
            comp.append(p)
            for q in nbrs[p]:
                if q not in seen:
                    seen.add(q)
                    stack.append(q)
        pieces.append(comp)
    if len(pieces) > 1:
        from scipy.spatial import cKDTree

        small = min(pieces, key=len)
        x = pts[small[0]] * scale * 1e3
        rest = sorted(set(nbrs) - set(small))
        gap = float(cKDTree(pts[rest]).query(pts[small])[0].min()) * scale * 1e3
        raise ImportFailed(f"{path}: the centerlines are {len(pieces)} disconnected pieces; "
                           f"one of {len(small)} points starts at ({x[0]:.2f}, {x[1]:.2f}, "
                           f"{x[2]:.2f}) mm, {gap:.3g} mm from the rest (--weld-mm joins line "
                           f"ends closer than a distance you give)")

    def is_node(p):
        if len(nbrs[p]) != 2:
            return True
        a, b = (edge_label.get(frozenset((p, q))) for q in nbrs[p])
        return a != b                                   # a labelled vessel starts or ends here

    nodes = {p for p in nbrs if is_node(p)}
    if not nodes:                                       # a closed loop without ends
        raise ImportFailed(f"{path}: the centerlines form a closed loop without ends")
    chains, done = [], set()
    for n in sorted(nodes):
        for q in sorted(nbrs[n]):
            e = frozenset((n, q))
            if e in done:
                continue
            chain = [n, q]
            done.add(e)
            while chain[-1] not in nodes:
                p = chain[-1]
                nxt = next(r for r in nbrs[p] if r != chain[-2])
                done.add(frozenset((p, nxt)))
                chain.append(nxt)
            chains.append((chain, edge_label.get(e)))
    return chains, nodes, nbrs


def _chain_geometry(pts, radii, chain, scale, branch_points=()):
    """(length m, [(s m, r m)]) of a chain of points; scale: file unit → m. At a branch point
    the centerline's radius is that of the junction (vmtk's inscribed sphere spans the
    bifurcation, or the point belongs to the parent vessel): a chain ending there takes the
    radius of its next point instead."""
    xyz = pts[chain] * scale
    ds = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    r = np.array(radii[chain], dtype=float)
    if len(chain) >= 3:
        if chain[0] in branch_points:
            r[0] = r[1]
        if chain[-1] in branch_points:
            r[-1] = r[-2]
    return float(s[-1]), [(float(a), float(b) * scale) for a, b in zip(s, r)]


# ---------------------------------------------------------------------------- assembly
def aortic_coupling(sources, inlets=None):
    """The generated inflow: an aortic node AO (the heart's pressure) and the 0D supra-aortic
    elements each source needs (COUPLING). Returns (nodes {id: xyz mm}, segments [dict],
    {source label: the node it starts at}); a source of another name hangs off the arch.

    ``inlets`` {source label: xyz mm of its segment's inlet}: where the patient's source
    vessels begin. The element a canonical source hangs off ends there (the source keeps its
    own geometry), and the other nodes of the coupling — lumped elements, drawn for
    orientation only — sit compactly below the inlets: AO 0.6 of the inlets' spread below
    their centre, the arch and the brachiocephalic bifurcation between."""
    used, starts = [], {}
    for lab in sources:
        chain = SOURCE_COUPLING.get(lab, ("AoArch",))
        for el in chain:
            if el not in used:
                used.append(el)
        starts[lab] = COUPLING[chain[-1]][1]
    pts = np.array(list((inlets or {}).values()), float).reshape(-1, 3)
    if len(pts):
        c = pts.mean(axis=0)
        spread = max(float(np.ptp(pts, axis=0).max()), 20.0)
    else:
        c, spread = np.array([0.0, -100.0, -150.0]), 50.0
    place = {"AO": c + (0.0, 0.0, -0.6 * spread), "ARCH": c + (0.1 * spread, 0.0, -0.45 * spread),
             "BCT": c + (-0.25 * spread, 0.0, -0.35 * spread)}
    for lab, node in starts.items():
        if inlets and lab in inlets and node not in place:
            place[node] = np.asarray(inlets[lab], float)
    nodes = {}
    segs = []
    for el in used:
        a, b, length, r = COUPLING[el]
        for n in (a, b):
            nodes.setdefault(n, tuple(float(v) for v in place.get(n, c + (0, 0, -0.3 * spread))))
        seg = {"id": el, "label": el, "from": a, "to": b, "length": length,
               "radius": r, "model": "0d", "youngs_modulus": 0.4,
               "note": "generated aortic coupling (Alastruey et al. 2007, Table 1)"}
        if el in ("RCCA", "LCCA"):      # a vessel of the coupled 1D network (oned.mode network)
            seg["network_model"] = "1d"
        segs.append(seg)
    return nodes, segs, starts


def _match(path, points, ends, tol_mm, what):
    """Match each point to the nearest end point; one-line errors for the unmatched."""
    out = {}
    for xyz, name, line in points:
        best, dist = None, np.inf
        for node, e in ends.items():
            d = float(np.linalg.norm(e - xyz))
            if d < dist:
                best, dist = node, d
        if best is None or dist > tol_mm:
            raise ImportFailed(f"{path}: line {line}: {what} {name!r} at ({xyz[0]:g}, "
                               f"{xyz[1]:g}, {xyz[2]:g}) mm matches no end point within "
                               f"{tol_mm:g} mm (nearest {dist:.3g} mm away)")
        if best in out:
            raise ImportFailed(f"{path}: line {line}: {what} {name!r} and {out[best]!r} "
                               f"match the same end point")
        out[best] = name
    return out


def build_document(name, nodes_mm, segments, source_of_end, sink_of_end, provenance,
                   description="", inflow=None):
    """A cowsim.network/2 document from nodes (id → xyz mm) and segments (dicts with id, from,
    to, length mm, radius mm[, radius_to | radii], label) oriented so that flow runs from the
    sources to the sinks (:func:`orient`); ``source_of_end`` {end node: source label}, ``sink_of_end`` {end
    node: territory}; ``inflow`` {source label: its inflow condition mapping} for the sources
    that take a prescribed inflow instead of the heart (no coupling for them; none at all, and no
    aortic node, when every source has one)."""
    adj, _ = _hops(segments, source_of_end)
    inflow = inflow or {}
    heart_fed = [source_of_end[n] for n in source_of_end if source_of_end[n] not in inflow]
    inlets = {lab: nodes_mm[n] for n, lab in source_of_end.items() if lab in heart_fed}
    c_nodes, c_segs, starts = aortic_coupling(heart_fed, inlets) if heart_fed else ({}, [], {})
    all_nodes = dict(nodes_mm)
    for nid, xyz in c_nodes.items():
        if nid in all_nodes:
            raise ImportFailed(f"network import: node id {nid!r} clashes with the generated "
                               f"aortic coupling")
        all_nodes[nid] = xyz
    sources = []
    for end, lab in source_of_end.items():
        seg = next(s for s in adj[end])
        if seg["from"] != end:
            _reverse(seg)
        seg["label"] = lab
        if lab in inflow:             # its prescribed inflow enters at its own end
            sources.append({"segment": seg["id"], "inflow": inflow[lab]})
            continue
        # the source segment starts at its coupling element's end
        all_nodes.pop(end)
        seg["from"] = starts[lab]
        sources.append(seg["id"])
    doc = {"format": FORMAT_2, "name": name, "description": description,
           "units": {"length": "mm", "radius": "mm", "coordinates": "mm",
                     "youngs_modulus": "MPa", "pressure": "mmHg"},
           "defaults": {"youngs_modulus": 1.6, "wall_thickness_ratio": 0.25},
           "aortic_node": "AO" if heart_fed else None,
           "nodes": [{"id": n, "xyz": [round(float(v), 4) for v in xyz]}
                     for n, xyz in all_nodes.items()],
           "segments": c_segs + segments, "sources": sources,
           "sinks": [{"node": n, "territory": t} for n, t in sink_of_end.items()],
           "provenance": provenance}
    return doc


def orient(segments, source_of_end):
    """Every segment from its upstream end to its downstream one, in place: a labelled
    canonical vessel by anatomy (its neighbours' labels: cow_network.orientation — a P1 from
    the basilar tip, a PCoA from the ICA, the ACoA left to right, whatever way the centerline
    runs), every other segment breadth-first from the sources' ends (a branch of a tree runs
    away from its root). The sources run from their free end."""
    _, order = _hops(segments, source_of_end)
    up = upstream_end([(s["id"], s.get("label"), s["from"], s["to"]) for s in segments])
    for s in segments:
        if s["id"] in up:
            if up[s["id"]] != s["from"]:
                _reverse(s)
        elif order.get(s["to"], 0) < order.get(s["from"], 0):
            _reverse(s)


def _hops(segments, starts):
    """(node → its segments, node → hops from the nearest of ``starts``), breadth first."""
    adj = defaultdict(list)
    for s in segments:
        adj[s["from"]].append(s)
        adj[s["to"]].append(s)
    dist = {n: 0 for n in starts}
    frontier = list(starts)
    while frontier:
        nxt = []
        for n in frontier:
            for s in adj[n]:
                other = s["to"] if s["from"] == n else s["from"]
                if other not in dist:
                    dist[other] = dist[n] + 1
                    nxt.append(other)
        frontier = nxt
    return adj, dist


def _reverse(s):
    s["from"], s["to"] = s["to"], s["from"]
    if "radius_to" in s:
        s["radius"], s["radius_to"] = s["radius_to"], s["radius"]
    if "radii" in s:
        length = s["length"]
        s["radii"] = [[round(length - a, 6), r] for a, r in reversed(s["radii"])]


def import_centerlines(path, units="mm", radius_array=DEFAULT_RADIUS_ARRAY,
                       label_array=None, sources=None, sinks=None, tol_mm=None, name=None,
                       inflow=None, weld_mm=None):
    """The network document of a VTK centerline file (see the module docstring)."""
    if units not in LENGTH_UNITS:
        raise ImportFailed(f"--units {units!r}: one of {', '.join(LENGTH_UNITS)}")
    if weld_mm is not None and not (math.isfinite(weld_mm) and weld_mm >= 0):
        raise ImportFailed(f"--weld-mm {weld_mm!r}: must be a distance >= 0 (mm)")
    scale = LENGTH_UNITS[units]                            # file unit → m
    pts, lines, radii, labels = read_polydata(path, radius_array, label_array)
    chains, nodes, nbrs = centerline_graph(path, pts, lines, radii, labels, scale, weld_mm)
    node_id = {p: f"n{p}" for p in nodes}
    ends = {node_id[p]: pts[p] * scale * 1e3 for p in nodes if len(nbrs[p]) == 1}     # mm
    tol = tol_mm if tol_mm is not None else _default_tolerance(radii, scale)
    segs, label_count = [], defaultdict(int)
    branch_points = {p for p in nodes if len(nbrs[p]) >= 3}
    for k, (chain, lab) in enumerate(chains):
        length, prof = _chain_geometry(pts, radii, chain, scale, branch_points)
        if length <= 0:
            raise ImportFailed(f"{path}: a line between points {chain[0]} and {chain[-1]} "
                               f"has zero length")
        s = {"id": f"s{k}", "from": node_id[chain[0]], "to": node_id[chain[-1]],
             "length": round(length * 1e3, 6), "radius": round(prof[0][1] * 1e3, 6)}
        rr = [r for _, r in prof]
        if max(rr) - min(rr) > 1e-6 * max(rr):            # a taper: the profile, no radius
            del s["radius"]
            s["radii"] = [[round(a * 1e3, 6), round(r * 1e3, 6)] for a, r in prof]
        if lab:
            label_count[lab] += 1
            s["label"] = lab if label_count[lab] == 1 else f"{lab}_{label_count[lab]}"
        segs.append(s)
    source_of_end = _sources(path, sources, ends, tol, segs, node_id, labels is not None)
    orient(segs, source_of_end)
    sink_of_end, warnings = _sinks(path, sinks, ends, tol, segs, source_of_end,
                                   labels is not None)
    nodes_mm = {node_id[p]: tuple(pts[p] * scale * 1e3) for p in nodes}
    prov = {"imported_from": os.path.basename(path), "format": "VTK centerlines",
            "radius_array": radius_array, "label_array": label_array, "units": units,
            "match_tolerance_mm": tol, "weld_mm": weld_mm,
            "inflow": "generated aortic coupling (Alastruey 2007)",
            "outlets": "CAM bed of each outlet's territory (Table A2), split by r^3"}
    return _finish(path, name or os.path.splitext(os.path.basename(path))[0], nodes_mm, segs,
                   source_of_end, sink_of_end, prov, inflow, warnings)


def import_csv(paths, units="mm", sources=None, sinks=None, tol_mm=None, name=None,
               inflow=None):
    """The network document of a CSV pair (nodes, segments)."""
    if units not in LENGTH_UNITS:
        raise ImportFailed(f"--units {units!r}: one of {', '.join(LENGTH_UNITS)}")
    to_mm = LENGTH_UNITS[units] * 1e3
    nodes, segs = read_csv_pair(paths)
    nodes_mm = {n: tuple(v * to_mm for v in xyz) for n, xyz in nodes.items()}
    for s in segs:
        for k in ("radius", "radius_to", "length"):
            if k in s:
                s[k] = round(s[k] * to_mm, 9)
    degree = defaultdict(int)
    for s in segs:
        degree[s["from"]] += 1
        degree[s["to"]] += 1
    ends = {n: np.array(nodes_mm[n]) for n in nodes_mm if degree[n] == 1}
    labelled = any("label" in s for s in segs)
    tol = tol_mm if tol_mm is not None else 1.0
    node_id = {n: n for n in nodes_mm}
    source_of_end = _sources(paths[0], sources, ends, tol, segs, node_id, labelled)
    orient(segs, source_of_end)
    sink_of_end, warnings = _sinks(paths[0], sinks, ends, tol, segs, source_of_end, labelled)
    prov = {"imported_from": [os.path.basename(p) for p in paths], "format": "CSV pair",
            "units": units, "inflow": "generated aortic coupling (Alastruey 2007)",
            "outlets": "CAM bed of each outlet's territory (Table A2), split by r^3"}
    base = os.path.splitext(os.path.basename(paths[0]))[0]
    return _finish(paths[0], name or base, nodes_mm, segs, source_of_end, sink_of_end, prov,
                   inflow, warnings)


def _default_tolerance(radii, scale):
    """Points of --sources/--sinks match an end within 2 median radii (at least 1 mm)."""
    return max(1.0, 2.0 * float(np.median(radii)) * scale * 1e3)


def _sources(path, sources, ends, tol, segs, node_id, labelled):
    if sources:
        return _match(sources, read_points(sources, "sources"), ends, tol, "source")
    if not labelled:
        raise ImportFailed(f"{path}: no sources: give --sources FILE (x_mm,y_mm,z_mm,label) "
                           f"or a label array naming {', '.join(SOURCES)}")
    out = {}
    for s in segs:
        base = s.get("label", "").split("_")[0]
        if base in SOURCES and s.get("label") == base:
            end = next((n for n in (s["from"], s["to"]) if n in ends), None)
            if end is None:
                raise ImportFailed(f"{path}: source segment {base} has no free end (its inlet)")
            if len([n for n in (s["from"], s["to"]) if n in ends]) > 1:
                raise ImportFailed(f"{path}: source segment {base} is not connected to the "
                                   f"rest of the network")
            out[end] = base
    if not out:
        raise ImportFailed(f"{path}: no segment is labelled as a source "
                           f"({', '.join(SOURCES)}); give --sources FILE")
    return out


#: vessels a territory search never crosses: a communicating artery joins two territories'
#: supplies, and the outlets beyond it belong to neither side's label by way of it
COMMUNICATING_BASE = ("ACoA", "RPCoA", "LPCoA")
#: a side's outlet count against the other side's beyond which the import warns
SIDE_RATIO = 3.0


def _sinks(path, sinks, ends, tol, segs, source_of_end, labelled):
    """(end node → territory, warnings): from the --sinks file, or from the labels: the
    territory of the nearest labelled vessel upstream of each outlet (:func:`label_territory`)."""
    free = {n: e for n, e in ends.items() if n not in source_of_end}
    if sinks:
        out = _match(sinks, read_points(sinks, "sinks"), free, tol, "sink")
        rest = [n for n in free if n not in out]
        if rest:
            e = free[rest[0]]
            raise ImportFailed(f"{sinks}: end point at ({e[0]:.2f}, {e[1]:.2f}, {e[2]:.2f}) mm "
                               f"is neither a source nor a sink ({len(rest)} such ends)")
        return out, []
    if not labelled:
        raise ImportFailed(f"{path}: no sinks: give --sinks FILE (x_mm,y_mm,z_mm,territory) "
                           f"or a label array of the vessels")
    into = defaultdict(list)                      # node → the segments that end there
    for s in segs:
        into[s["to"]].append(s)
    out, warnings = {}, []
    for end in free:
        e = free[end]
        where = f"outlet at ({e[0]:.2f}, {e[1]:.2f}, {e[2]:.2f}) mm"
        found = label_territory(end, into)
        if not found:                 # beyond a communicating artery only: either side's
            found = label_territory(end, into, across=True)
            if found:
                pick = max(found, key=lambda t: found[t][1])
                warnings.append(f"{where}: only reached across a communicating artery (its "
                                f"territory is either side's); assigned {pick} "
                                f"({found[pick][0]}) — give --sinks FILE to set it")
                out[end] = pick
                continue
        if not found:
            raise ImportFailed(f"{path}: {where} has no labelled vessel upstream that names "
                               f"its territory; give --sinks FILE")
        if len(found) > 1:
            names = " or ".join(f"{t} ({lab})" for t, (lab, _) in found.items())
            pick = max(found, key=lambda t: found[t][1])
            warnings.append(f"{where}: the labels leave its territory ambiguous ({names} at "
                            f"the same distance upstream); assigned {pick}, the larger vessel's "
                            f"— give --sinks FILE to set it")
            out[end] = pick
        else:
            out[end] = next(iter(found))
    return out, warnings + territory_warnings(segs, out)


def label_territory(end, into, across=False):
    """Territory → (label, radius mm) of the nearest labelled vessels upstream of the outlet
    ``end``: breadth first against the flow over the oriented segments (``into``: node → the
    segments that end there), not across a communicating artery unless ``across``; all those
    found at the smallest number of segments upstream (one territory, unless the labels leave
    it open)."""
    frontier, seen = [end], {end}
    while frontier:
        found, nxt = {}, []
        for node in frontier:
            for s in into.get(node, ()):
                lab = base_label(s.get("label"))
                if lab in COMMUNICATING_BASE and not across:
                    continue
                t = TERRITORY_OF_LABEL.get(lab)
                if t:
                    r = max([float(s.get("radius", 0.0)), float(s.get("radius_to", 0.0))]
                            + [float(x) for _, x in s.get("radii", [])])
                    if t not in found or r > found[t][1]:
                        found[t] = (s["label"], r)
                elif s["from"] not in seen:
                    seen.add(s["from"])
                    nxt.append(s["from"])
        if found:
            return found
        frontier = nxt
    return {}


def territory_warnings(segs, sink_of_end):
    """What a labels-only import should say about the territories it assigned: a territory the
    labels name (a vessel labelled for it) that got no outlet, and sides whose outlet counts
    differ more than :data:`SIDE_RATIO`-fold."""
    named = defaultdict(list)
    for s in segs:
        t = TERRITORY_OF_LABEL.get(base_label(s.get("label")))
        if t:
            named[t].append(s["label"])
    count = defaultdict(int)
    for t in sink_of_end.values():
        count[t] += 1
    out = []
    for t, labs in named.items():
        if not count[t]:
            out.append(f"territory {t}: vessels are labelled for it ({', '.join(labs)}) but "
                       f"no outlet was assigned to it — the outlets beyond them went to another "
                       f"territory; give --sinks FILE (x_mm,y_mm,z_mm,territory)")
    for t in sorted(named):
        if t[0] != "R" or "L" + t[1:] not in named:
            continue
        r, l_ = count[t], count["L" + t[1:]]
        if min(r, l_) and max(r, l_) > SIDE_RATIO * min(r, l_):
            out.append(f"territories {t} and L{t[1:]}: {r} and {l_} outlets, unbalanced "
                       f"beyond {SIDE_RATIO:g}-fold between the sides; check the labels or "
                       f"give --sinks FILE")
    return out


def inflow_option(text: str):
    """``--inflow LABEL=FILE[:R_PROXIMAL]`` → (label, inflow mapping with the samples inline):
    a flow waveform (header t_s,q_ml_s or q_ml_min), or a pressure waveform (p_mmhg, p_kpa)
    behind R_PROXIMAL mmHg·s/mL."""
    label, eq, spec = text.partition("=")
    if not eq or not label or not spec:
        raise ImportFailed(f"--inflow {text!r}: expected LABEL=FILE[:R_PROXIMAL]")
    path, _, r_p = spec.partition(":")
    try:
        cond = {"kind": waveform_kind(path), "waveform": path}
        if r_p:
            cond["R_proximal"] = float(r_p)
        return label, parse_inflow(cond).to_document()
    except (InflowError, ValueError) as exc:
        raise ImportFailed(f"--inflow {label}: {exc}") from None


def _finish(path, name, nodes_mm, segs, source_of_end, sink_of_end, prov, inflow=None,
            warnings=()):
    unknown = set(inflow or {}) - set(source_of_end.values())
    if unknown:
        raise ImportFailed(f"--inflow: {', '.join(sorted(unknown))} is not a source of the "
                           f"network ({', '.join(source_of_end.values())})")
    if inflow:
        given = ", ".join(f"{k} ({v['kind']})" for k, v in inflow.items())
        prov["inflow"] = (f"prescribed at {given}; the others: {prov['inflow']}"
                          if len(inflow) < len(source_of_end)
                          else f"prescribed at every source: {given}")
    if warnings:
        prov["import_warnings"] = list(warnings)
    doc = build_document(name, nodes_mm, segs, source_of_end, sink_of_end, prov,
                         f"imported from {prov['imported_from']}", inflow)
    try:
        parse_network(doc, f"{path} (imported)")
    except ConfigError as exc:
        raise ImportFailed(str(exc)) from None
    return doc
