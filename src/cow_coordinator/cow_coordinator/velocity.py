"""The waveforms clinicians measure with transcranial Doppler, PC-MRI and tonometry, from a run's
converged cycle (summary.json ``waveforms``; docs/model.md, "Waveforms as outputs").

For each vessel of :data:`VESSELS` present, the cross-sectional mean velocity v(t) and the
pressure p(t) at its middle over the cycle, and from them

    v_mean = (1/T)∫v dt,  v_sys = max v (peak systolic),  v_dia = min v (end-diastolic: the foot
    of the next systolic upstroke of a periodic waveform),
    PI = (v_sys − v_dia)/v_mean  (Gosling & King 1974),  RI = (v_sys − v_dia)/v_sys  (Pourcelot),
    pulse pressure = max p − min p,
    transit time = the foot of p(t) there minus the foot of the root's (the aortic node's)
    P_ao(t), each foot by the intersecting-tangent method (the tangent at the steepest upstroke
    meets the minimum before it; :func:`foot_time`),

and, for a segment resolved in 1D, its wave speed c₀ (the tube law at the reference area).

Where the waveforms come from (``waveform`` in the block):

* a segment resolved in 1D: v(t) = Q(t)/A(t) and p(t) at its middle node over the last 1D cycle
  of the run (/cow/network/oned_waveforms; Eq 8 with the wall's compliance, so its own shape);
* another segment (or a run with 1D off): Q(t) of the converged cycle over the reference area
  πr² (the equivalent radius of a taper) and the mean of its end nodes' pressures. In the
  per-segment mode the 0D network is resistive from the aortic node to the beds, so this is
  the shape of P_ao(t) − P_v: no waveform of its own, no transit time.

TCD measures the velocity of the fastest blood (the spectral envelope): between the
cross-sectional mean (a flat profile) and twice it (a parabolic one); :func:`tcd_comparison`
compares with published normal values on that interval. PI and RI are ratios and compare
directly. Velocities in cm/s, flows in mL/s, areas in mm², pressures in mmHg, times in s."""
from __future__ import annotations

import math

import numpy as np

#: the vessels clinicians insonate or measure (TCD windows, PC-MRI planes, the neck)
VESSELS = ("RCCA", "LCCA", "RICA", "LICA", "RVA", "LVA", "BA", "RMCA", "LMCA", "RA1", "LA1",
           "RP1", "LP1")
#: the places along a 1D segment (/cow/network/oned_waveforms) and its fields
INLET, MIDDLE, OUTLET = 0, 1, 2
P_, Q_, A_, U_ = 0, 1, 2, 3


def indices(v) -> dict:
    """v_mean, v_sys, v_dia (cm/s), PI, RI of one period of a velocity waveform (cm/s,
    uniform samples)."""
    v = np.asarray(v, float)
    mean, vs, vd = float(np.mean(v)), float(np.max(v)), float(np.min(v))
    return {"v_mean_cm_s": mean, "v_sys_cm_s": vs, "v_dia_cm_s": vd,
            "pi": (vs - vd) / mean if mean != 0 else math.nan,
            "ri": (vs - vd) / vs if vs != 0 else math.nan}


def velocity_cm_s(flow_ml_s, radius_m):
    """Q/A: mL/s over πr² (r in m) → cm/s."""
    area_cm2 = math.pi * (radius_m * 100.0) ** 2
    return np.asarray(flow_ml_s, float) / area_cm2


def foot_time(p, period) -> float:
    """The foot of a periodic pressure waveform (uniform samples over ``period``) by the
    intersecting-tangent method: the tangent at the steepest upstroke (its time and slope to a
    fraction of a sample by a parabola through the three largest central slopes) meets the
    horizontal through the minimum of the half cycle before it. s, in [0, period)."""
    p = np.asarray(p, float)
    nt = p.shape[0]
    dt = period / nt
    dp = (np.roll(p, -1) - np.roll(p, 1)) / (2.0 * dt)
    i = int(np.argmax(dp))
    ym, y0, yp = dp[(i - 1) % nt], dp[i], dp[(i + 1) % nt]
    den = ym - 2.0 * y0 + yp
    off = 0.5 * (ym - yp) / den if den < 0 else 0.0
    off = min(max(off, -0.5), 0.5)
    slope = y0 - 0.25 * (ym - yp) * off
    t_tan = (i + off) * dt
    p_tan = np.interp(t_tan, np.arange(nt + 1) * dt, np.append(p, p[0]), period=period)
    before = p[[(i - k) % nt for k in range(nt // 2 + 1)]]
    if not slope > 0:
        return math.nan
    return float((t_tan - (p_tan - before.min()) / slope) % period)


def transit_time(p, p_root, period) -> float:
    """The foot of ``p`` after the foot of ``p_root`` (s, in [−T/2, T/2))."""
    d = foot_time(p, period) - foot_time(p_root, period)
    return float((d + 0.5 * period) % period - 0.5 * period)


#: what a vessel's waveform is (summary.json ``waveform``) → its short name in figure legends
MIDPOINT = "1D middle node Q(t)/A(t) and P(t), last 1D cycle"
CYCLE_0D = "0D cycle flow over the reference area (the shape of P_ao - P_v)"
SHORT = {MIDPOINT: "1D middle node", CYCLE_0D: "0D cycle"}


def oned_rows(topology) -> dict:
    """Segment index → its row in /cow/network/oned_waveforms (the topology's segments marked
    ``oned``, in order)."""
    return {i: k for k, i in enumerate(i for i, s in enumerate(topology["segments"])
                                       if s.get("oned"))}


def vessel_waveforms(topology, segment_flow, node_pressure, oned_waveforms=None) -> dict:
    """Per vessel of :data:`VESSELS` present: (v(t) cm/s, forward; p(t) mmHg at its middle;
    what the waveform is). ``oned_waveforms``: /cow/network/oned_waveforms (None: every vessel
    from the cycle's segment flows and node pressures)."""
    out = {}
    segs = topology["segments"]
    nidx = {n["id"]: k for k, n in enumerate(topology["nodes"])}
    where = {s.get("label"): i for i, s in enumerate(segs) if s.get("label")}
    row = oned_rows(topology)
    for lab in VESSELS:
        if lab not in where:
            continue
        i = where[lab]
        if oned_waveforms is not None and i in row:
            v = oned_waveforms[row[i], MIDDLE, U_]
            p = oned_waveforms[row[i], MIDDLE, P_]
            what = MIDPOINT
        else:
            v = velocity_cm_s(segment_flow[i], segs[i]["radius_mm"] * 1e-3)
            p = 0.5 * (node_pressure[nidx[segs[i]["from"]]] + node_pressure[nidx[segs[i]["to"]]])
            what = CYCLE_0D
        out[lab] = (-v if np.mean(v) < 0 else v), np.asarray(p, float), what
    return out


#: the path a pulse wave is drawn along (docs/validation.md): aortic root → CCA → ICA → MCA
PULSE_PATH = ("RCCA", "RICA", "RMCA")


def distance_from_root(topology) -> dict:
    """Node id → its distance along the segments from the aortic node (mm; shortest path, the
    segments' lengths), or {} without an aortic node."""
    import heapq

    root = topology.get("aortic_node")
    if root is None:
        return {}
    adj = {}
    for s in topology["segments"]:
        adj.setdefault(s["from"], []).append((s["to"], s["length_mm"]))
        adj.setdefault(s["to"], []).append((s["from"], s["length_mm"]))
    dist, heap = {root: 0.0}, [(0.0, root)]
    while heap:
        d, n = heapq.heappop(heap)
        if d > dist.get(n, np.inf):
            continue
        for m, length in adj.get(n, ()):
            if d + length < dist.get(m, np.inf):
                dist[m] = d + length
                heapq.heappush(heap, (d + length, m))
    return dist


def pulse_sites(topology, node_pressure, oned_waveforms, path=PULSE_PATH) -> list:
    """The sites of a pulse wave from the aortic root along ``path`` (labels of 1D segments):
    [(name, distance from the root mm, P(t) mmHg, v(t) cm/s or None)] — the root's P_ao, then
    each 1D vessel's inlet, middle and outlet node in the flow's direction. [] without the
    1D waveforms or an aortic node."""
    root = root_pressure(topology, node_pressure)
    if oned_waveforms is None or root is None:
        return []
    segs = topology["segments"]
    row = oned_rows(topology)
    dist = distance_from_root(topology)
    out = [("aortic root", 0.0, np.asarray(root, float), None)]
    for lab in path:
        i = next((k for k, s in enumerate(segs) if s.get("label") == lab), None)
        if i is None or i not in row:
            continue
        s = segs[i]
        a, b = dist.get(s["from"], np.nan), dist.get(s["to"], np.nan)
        places = [(INLET, "inlet", a), (MIDDLE, "middle", 0.5 * (a + b)), (OUTLET, "outlet", b)]
        if b < a:                               # the centerline runs against the flow
            places = places[::-1]
        for place, name, x in places:
            if abs(x - out[-1][1]) < 1e-6:      # the previous vessel's outlet: the same node
                continue
            u = oned_waveforms[row[i], place, U_]
            out.append((f"{lab} {name}", float(x), oned_waveforms[row[i], place, P_],
                        -u if np.mean(u) < 0 else u))
    return out


def root_pressure(topology, node_pressure):
    """P_ao(t) of the run (its aortic node's), or None without one."""
    ao = topology.get("aortic_node")
    if ao is None:
        return None
    nidx = {n["id"]: k for k, n in enumerate(topology["nodes"])}
    return np.asarray(node_pressure[nidx[ao]], float)


def waveform_block(topology, segment_flow, node_pressure, period, oned_waveforms=None) -> dict:
    """summary.json ``waveforms``: per vessel of :data:`VESSELS` present, its velocity indices,
    pulse pressure, transit time from the root (None without an aortic node), wave speed (a 1D
    segment), the segment's model in the run (1d: resolved in 1D — in ``oned.mode: network``
    also a segment of ``network_model: 1d``) and what the waveform is (:func:`vessel_waveforms`)."""
    segs = topology["segments"]
    by_label = {s.get("label"): s for s in segs}
    root = root_pressure(topology, node_pressure)
    out = {}
    for lab, (v, p, what) in vessel_waveforms(topology, segment_flow, node_pressure,
                                              oned_waveforms).items():
        s = by_label[lab]
        out[lab] = {**indices(v), "pulse_pressure_mmHg": float(np.max(p) - np.min(p)),
                    "transit_time_s": None if root is None else transit_time(p, root, period),
                    "wave_speed_m_s": s.get("wave_speed_m_s"),
                    "model": "1d" if s.get("oned") else s["model"],
                    "waveform": what}
    return out


def tcd_normals() -> list:
    """Rows of data/tcd_normals.csv: (labels, mean cm/s, sd cm/s, source id)."""
    import csv
    from importlib import resources

    path = resources.files("cow_coordinator").joinpath("data", "tcd_normals.csv")
    with open(str(path), encoding="utf-8") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return [(r["vessel"].split("+"), float(r["mean_cm_s"]), float(r["sd_cm_s"]),
             r["source_id"]) for r in rows]


def tcd_comparison(waveforms: dict) -> list:
    """The summary's ``waveforms`` against published normal TCD: per vessel and source, the
    model's cross-sectional mean v and its envelope band [v, 2v] (flat to parabolic profile),
    the normal mean ± SD, ``overlaps`` (the band meets mean ± SD), ``ratio`` = normal mean / v
    (the envelope-to-mean ratio the normal value implies: 1 flat … 2 parabolic) and the PI."""
    out = []
    for labels, mean, sd, src in tcd_normals():
        for lab in labels:
            w = waveforms.get(lab)
            if w is None:
                continue
            v = w["v_mean_cm_s"]
            out.append({"vessel": lab, "source": src, "model_v_mean_cm_s": v,
                        "model_envelope_cm_s": [v, 2.0 * v], "normal_mean_cm_s": mean,
                        "normal_sd_cm_s": sd, "overlaps": v <= mean + sd and 2 * v >= mean - sd,
                        "ratio": mean / v if v > 0 else math.nan, "pi": w["pi"],
                        "model": w["model"]})
    return out
