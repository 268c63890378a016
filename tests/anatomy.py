"""A synthetic segmented Circle of Willis written as vmtk-style VTK centerlines (vtk), for the
import tests: polyline cells sharing their points at bifurcations, a MaximumInscribedSphereRadius
point array that tapers along each vessel, and a cell-data string array of canonical labels.
Some vessels are two cells that continue each other (the importer merges them), and the MCA
and ACA end in small distal trees of unlabelled branches."""
import numpy as np

# node id → (x, y, z) mm; +x patient left, +y anterior, +z superior
NODES = {
    "rica0": (-20, -10, -60), "lica0": (20, -10, -60), "rva0": (-12, -40, -70),
    "lva0": (12, -40, -70), "ricat": (-14, 0, 0), "licat": (14, 0, 0), "vb": (0, -28, -25),
    "bt": (0, -22, 0), "rp1e": (-8, -20, 2), "lp1e": (8, -20, 2), "ra1e": (-3, 16, 4),
    "la1e": (3, 16, 4), "ra2e": (-3, 45, 25), "la2e": (3, 45, 25), "rm1e": (-34, 4, 6),
    "lm1e": (34, 4, 6), "rp2e": (-22, -50, 8), "lp2e": (22, -50, 8), "rmid": (-14, -4, -30),
    "lmid": (14, -4, -30),
}
#: (label, node path, radius at start mm, radius at end mm, cells: 1 or 2)
VESSELS = [
    ("RICA", ["rica0", "rmid", "ricat"], 2.2, 2.0, 2), ("LICA", ["lica0", "lmid", "licat"], 2.2, 2.0, 2),
    ("RVA", ["rva0", "vb"], 1.6, 1.5, 1), ("LVA", ["lva0", "vb"], 1.6, 1.5, 1),
    ("BA", ["vb", "bt"], 1.6, 1.5, 1),
    ("RP1", ["bt", "rp1e"], 1.1, 1.05, 1), ("LP1", ["bt", "lp1e"], 1.1, 1.05, 1),
    ("RPCoA", ["ricat", "rp1e"], 0.7, 0.7, 1), ("LPCoA", ["licat", "lp1e"], 0.7, 0.7, 1),
    ("RA1", ["ricat", "ra1e"], 1.2, 1.15, 1), ("LA1", ["licat", "la1e"], 1.2, 1.15, 1),
    ("ACoA", ["la1e", "ra1e"], 0.7, 0.7, 1),
    ("RA2", ["ra1e", "ra2e"], 1.1, 1.0, 1), ("LA2", ["la1e", "la2e"], 1.1, 1.0, 1),
    ("RMCA", ["ricat", "rm1e"], 1.5, 1.4, 1), ("LMCA", ["licat", "lm1e"], 1.5, 1.4, 1),
    ("RP2", ["rp1e", "rp2e"], 1.05, 0.95, 1), ("LP2", ["lp1e", "lp2e"], 1.05, 0.95, 1),
]
#: distal trees: (parent end node, direction, radius, generations) → unlabelled branches
TREES = [("rm1e", (-1, 0.2, 0.3), 1.4, 2), ("lm1e", (1, 0.2, 0.3), 1.4, 2),
         ("ra2e", (0, 0.6, 1), 1.0, 1), ("la2e", (0, 0.6, 1), 1.0, 1)]


def _polyline(a, b, n=8):
    a, b = np.asarray(a, float), np.asarray(b, float)
    # a gently curved line: a bow of 5 % of the length, off the straight chord
    t = np.linspace(0, 1, n)[:, None]
    bow = np.cross(b - a, [0.0, 0.0, 1.0])
    bow = bow / (np.linalg.norm(bow) or 1.0) * 0.05 * np.linalg.norm(b - a)
    return a + t * (b - a) + (4 * t * (1 - t)) * bow


#: small labelled branches off the left ICA (ophthalmic-like: territory LOPH), splitting it
#: into several segments — more segments from the left inlet to the ICA terminus than from the
#: right one through the ACoA (what a segmentation of another group gave)
ICA_BRANCHES = [("lica0", "lmid", 2, (24, -2, -48), "LOA"),
                ("lica0", "lmid", 4, (22, 0, -40), "LOA"),
                ("lmid", "licat", 2, (20, 2, -22), "LOA"),
                ("lmid", "licat", 4, (19, 4, -12), "LOA")]
#: an unlabelled median artery off the middle of the ACoA (its territory: either side's)
MEDIAN_BRANCH = [("la1e", "ra1e", 3, (0, 30, 10), "")]


def geometry(trees=True, branches=(), unlabelled=()):
    """(points (n × 3) mm, cells [[point ids]], radius per point mm, label per cell);
    ``branches``: extra vessels [(node pair, point of its polyline, end of the branch, label)],
    e.g. :data:`ICA_BRANCHES`; ``unlabelled``:
    vessels whose cells carry no label."""
    pts, radius, cells, labels = [], [], [], []
    node_pt = {}
    line_pt = {}                        # (node, node, k) → the k-th point of their polyline

    def point(xyz, r, key=None):
        if key is not None and key in node_pt:
            return node_pt[key]
        pts.append(np.asarray(xyz, float))
        radius.append(r)
        if key is not None:
            node_pt[key] = len(pts) - 1
        return len(pts) - 1

    def vessel(label, path, r0, r1, ncells):
        pieces = []
        total = sum(np.linalg.norm(np.subtract(NODES[b], NODES[a])) for a, b in
                    zip(path, path[1:]))
        done = 0.0
        ids = [point(NODES[path[0]], r0, path[0])]
        for a, b in zip(path, path[1:]):
            seg = _polyline(NODES[a], NODES[b])
            seglen = np.linalg.norm(np.subtract(NODES[b], NODES[a]))
            for k, xyz in enumerate(seg[1:], 1):
                frac = (done + seglen * k / (len(seg) - 1)) / total
                r = r0 + (r1 - r0) * frac
                ids.append(point(xyz, r, b if k == len(seg) - 1 else None))
                line_pt[(a, b, k)] = ids[-1]
            done += seglen
        if ncells == 1:
            pieces = [ids]
        else:
            mid = len(ids) // 2
            pieces = [ids[:mid + 1], ids[mid:]]
        for p in pieces:
            cells.append(p)
            labels.append("" if label in unlabelled else label)

    for v in VESSELS:
        vessel(*v)
    for a, b, k, end, label in branches:
        start = line_pt[(a, b, k)]
        line = _polyline(pts[start], end, 4)
        cells.append([start] + [point(p, 0.4) for p in line[1:]])
        labels.append(label)
    if trees:
        for parent, d, r, gens in TREES:
            frontier = [(parent, np.asarray(NODES[parent], float), np.asarray(d, float), r)]
            for g in range(gens):
                nxt = []
                for key, xyz, direc, rr in frontier:
                    for k, turn in enumerate((-0.5, 0.5)):
                        rc = rr * 0.5 ** (1 / 3)
                        dd = direc / np.linalg.norm(direc) + turn * np.cross(direc, [0, 0, 1])
                        end = xyz + 12.0 * rr * dd / np.linalg.norm(dd)
                        name = f"{key}.{k}"
                        NODES_T = (tuple(end))
                        a = point(xyz, rr, key)
                        line = _polyline(xyz, NODES_T, 6)
                        ids = [a] + [point(p, rr + (rc - rr) * (j + 1) / 5)
                                     for j, p in enumerate(line[1:-1])] + [
                            point(line[-1], rc, name)]
                        cells.append(ids)
                        labels.append("")
                        nxt.append((name, end, dd, rc))
                frontier = nxt
    return np.array(pts), cells, np.array(radius), labels


def write_vtp(path, pts, cells, radius, labels=None, radius_name="MaximumInscribedSphereRadius",
              legacy=False):
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk

    poly = vtk.vtkPolyData()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(np.ascontiguousarray(pts, dtype=float), deep=True))
    poly.SetPoints(p)
    lines = vtk.vtkCellArray()
    for c in cells:
        pl = vtk.vtkPolyLine()
        pl.GetPointIds().SetNumberOfIds(len(c))
        for k, i in enumerate(c):
            pl.GetPointIds().SetId(k, int(i))
        lines.InsertNextCell(pl)
    poly.SetLines(lines)
    if radius is not None:
        arr = numpy_to_vtk(np.ascontiguousarray(radius, dtype=float), deep=True)
        arr.SetName(radius_name)
        poly.GetPointData().AddArray(arr)
    if labels is not None:
        la = vtk.vtkStringArray()
        la.SetName("CanonicalLabel")
        for lab in labels:
            la.InsertNextValue(lab)
        poly.GetCellData().AddArray(la)
    w = vtk.vtkPolyDataWriter() if legacy else vtk.vtkXMLPolyDataWriter()
    w.SetFileName(path)
    w.SetInputData(poly)
    w.Write()
    return path
