"""Figures of a run (PNG, matplotlib Agg), part of its outputs: the network coloured by flow
with CoW arrows (Fig 3a counterpart), the Zarrinkoob comparison (Fig 3b), the attribution heat
map, the Appendix B ensemble, the heart loops and, with collaterals or an occlusion, the
collateral-status map. The figures of studies (sweeps,
autoregulation curves, the reproduction report) are cow_studies.figures."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from cow_interfaces.labels import SEGMENTS  # noqa: E402


#: the orientation every map states: seen from above, anterior up, the patient's right on the
#: right of the page (the neurological convention; x, positive to the patient's left, runs
#: right to left)
ORIENTATION = "neurological convention: seen from above, anterior ↑, patient's right → right"


def describe(fig) -> dict:
    """What a figure shows, for its tests: per axes its title, x and y labels and legend
    entries, and the figure's suptitle."""
    sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
    axes = []
    for ax in fig.axes:
        leg = ax.get_legend()
        axes.append({"title": ax.get_title(), "xlabel": ax.get_xlabel(),
                     "ylabel": ax.get_ylabel(),
                     "legend": [t.get_text() for t in leg.get_texts()] if leg else []})
    return {"suptitle": sup, "axes": axes}


def _save(fig, path) -> dict:
    """Write ``fig`` (130 dpi), close it and return :func:`describe` of it."""
    d = describe(fig)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return d


def _map_axes(ax, title):
    ax.autoscale()
    ax.set_aspect("equal")
    ax.invert_xaxis()
    ax.set_xlabel("x (mm; patient's left ← · → patient's right)")
    ax.set_ylabel("y (mm; anterior ↑)")
    ax.set_title(title, fontsize=10)


#: the ring of the Circle of Willis: the extent of these segments (with a margin for the first
#: branches, the ICA termini and the basilar tip) is the enlarged panel's, whatever the inflow
#: arteries' length (an imported network's ICAs and vertebrals run down to the neck)
CIRCLE = ("ACoA", "RA1", "LA1", "RPCoA", "LPCoA", "RP1", "LP1")
CIRCLE_MARGIN = 0.45        # of the ring's larger extent, on every side


def circle_box(topology):
    """(lo, hi) corners (x, y mm) of the Circle of Willis panel: the ring's segments' extent
    (:data:`CIRCLE`) plus :data:`CIRCLE_MARGIN`; without two ring nodes, every canonical
    segment's extent. None when the network has no canonical segment."""
    xyz = {n["id"]: n["xyz"] for n in topology["nodes"]}
    canon = [s for s in topology["segments"] if s.get("label") in SEGMENTS]
    ring = [s for s in canon if s.get("label") in CIRCLE]
    use = ring if len({n for s in ring for n in (s["from"], s["to"])}) >= 2 else canon
    if not use:
        return None
    pts = np.array([xyz[n][:2] for s in use for n in (s["from"], s["to"])], dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = CIRCLE_MARGIN * max(float(np.max(hi - lo)), 1.0) + 2.0
    return lo - pad, hi + pad


def _clip(a, b, lo, hi):
    """The part of the line a–b inside the box lo–hi (Liang–Barsky), or None."""
    t0, t1 = 0.0, 1.0
    d = b - a
    for k in range(2):
        for p, q in ((-d[k], a[k] - lo[k]), (d[k], hi[k] - a[k])):
            if p == 0:
                if q < 0:
                    return None
                continue
            t = q / p
            if p < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    if t0 > t1:
        return None
    return a + t0 * d, a + t1 * d


def _arrow_boxes(ax, arrows, pad=4.0):
    """Display boxes (pixels) around the flow arrows, for the labels to keep clear of."""
    out = []
    for a, b in arrows:
        (x0, y0), (x1, y1) = ax.transData.transform([a, b])
        out.append((min(x0, x1) - pad, min(y0, y1) - pad, max(x0, x1) + pad,
                    max(y0, y1) + pad))
    return out


def network_map(topology, values, path, title, cmap="viridis", label="mean flow (mL/s)",
                reversed_ids=(), symmetric=False, unit="mL/s", texts=None, limits=None,
                flow=None):
    """The network coloured by ``values`` in two panels: the whole network (as the file's
    coordinates place it) with the Circle of Willis boxed, and the Circle of Willis enlarged
    (the ring's own extent, :func:`circle_box`) — every canonical segment thick, labelled with
    its value (or ``texts[segment id]``), an arrow along its flow (the sign of ``flow``, by
    default of ``values``) and
    ↻ (red) where the flow reversed (the paper's Fig. 4–6). Labels never overprint each other
    (:mod:`cow_coordinator.label_layout`: leader lines where a label sits away from its
    segment). ``limits`` (lo, hi): the colour scale, saturating beyond (the labels keep the real
    values). Both panels seen from above in the neurological convention (:data:`ORIENTATION`).
    Returns what it drew: the labels and their boxes (display pixels), the panels' x and y
    labels and the enlarged panel's limits."""
    from cow_coordinator.label_layout import freeze_layout, label_boxes, place_labels

    xyz = {n["id"]: n["xyz"] for n in topology["nodes"]}
    flow = values if flow is None else flow
    sign = {s["id"]: 1.0 if f >= 0 else -1.0 for s, f in zip(topology["segments"], flow)}
    segs = [(s, v) for s, v in zip(topology["segments"], values) if s["model"] == "1d"]
    vals = np.array([v for _, v in segs], dtype=float)
    if limits is not None:
        norm = matplotlib.colors.Normalize(*limits, clip=True)
    elif symmetric:
        lim = max(np.max(np.abs(vals)), 1e-12)
        norm = matplotlib.colors.Normalize(-lim, lim)
    else:
        norm = matplotlib.colors.Normalize(np.min(vals), np.max(vals))
    fig, (whole, cow) = plt.subplots(1, 2, figsize=(13.0, 6.4), layout="constrained",
                                     gridspec_kw={"width_ratios": [1.0, 1.35]})
    lines = [[tuple(xyz[s["from"]][:2]), tuple(xyz[s["to"]][:2])] for s, _ in segs]
    lc = LineCollection(lines, cmap=cmap, norm=norm,
                        linewidths=[0.5 + 1.0 * s["radius_mm"] for s, _ in segs])
    lc.set_array(vals)
    whole.add_collection(lc)
    circle = [(s, v) for s, v in segs if s.get("label") in SEGMENTS]
    box = circle_box(topology) if circle else None
    pending = []                                 # (anchor, text, normal, style)
    arrows = []                                  # (tail, head) of the flow arrows, data
    if box is not None:
        lo, hi = box
        whole.add_patch(matplotlib.patches.Rectangle(tuple(lo), *(hi - lo), fill=False,
                                                     ls="--", lw=1.0, ec="0.3"))
        cl = LineCollection([[tuple(xyz[s["from"]][:2]), tuple(xyz[s["to"]][:2])]
                             for s, _ in circle], cmap=cmap, norm=norm,
                            linewidths=[2.0 + 3.0 * s["radius_mm"] for s, _ in circle])
        cl.set_array(np.array([v for _, v in circle], dtype=float))
        cow.add_collection(cl)
        # the rest of the network, thin and grey, for context
        cow.add_collection(LineCollection(lines, colors="0.85", linewidths=0.6, zorder=0))
        for s, v in circle:
            part = _clip(np.array(xyz[s["from"]][:2], float), np.array(xyz[s["to"]][:2], float),
                         lo, hi)
            if part is None:
                continue                         # wholly outside the enlarged panel
            a, b = part
            mid, d = (a + b) / 2.0, b - a
            n = np.hypot(*d) or 1.0
            u = d / n
            sgn = sign[s["id"]]
            rev = s["id"] in reversed_ids
            h = 0.35 * min(n, 8.0)
            cow.annotate("", xy=tuple(mid + sgn * u * h), xytext=tuple(mid - sgn * u * h),
                         arrowprops=dict(arrowstyle="-|>", color="red" if rev else "black",
                                         lw=1.3, mutation_scale=12), zorder=4)
            arrows.append((mid - u * h, mid + u * h))
            # the value under the label's canonical direction (cow_network.orientation)
            body = texts[s["id"]] if texts and s["id"] in texts else \
                f"{s.get('canonical_sign', 1) * v:+.2f}"
            text = f"{s['label']} {body}{' ↻' if rev else ''}"
            pending.append((tuple(mid), text, (-u[1], u[0]),
                            dict(color="red" if rev else "0.1", zorder=5,
                                 bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none",
                                           alpha=0.8))))
        for s in topology["segments"]:           # occluded (variant edit): dashed, marked
            if s["model"] == "occluded" and s.get("label") in SEGMENTS:
                a, b = np.array(xyz[s["from"]][:2]), np.array(xyz[s["to"]][:2])
                for ax in (whole, cow):
                    ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=2.0, zorder=3)
                cow.plot(*((a + b) / 2.0), "kx", ms=10, mew=2.5, zorder=4)
                pending.append((tuple((a + b) / 2.0), f"{s['label']} occluded", None,
                                dict(zorder=5)))
        cow.set_xlim(hi[0], lo[0])               # inverted: the patient's right on the right
        cow.set_ylim(lo[1], hi[1])
    _map_axes(whole, "whole network (dashed box: enlarged →)")
    cow.set_aspect("equal")
    cow.set_xlabel(whole.get_xlabel())
    cow.set_ylabel(whole.get_ylabel())
    cow.set_title(f"Circle of Willis ({unit}; arrows: flow direction, ↻ red: reversed)",
                  fontsize=10)
    if box is None:
        cow.set_axis_off()
    fig.colorbar(lc, ax=[whole, cow], label=label, shrink=0.8,
                 extend="both" if limits is not None else "neither")
    fig.suptitle(f"{title}\n{ORIENTATION}", fontsize=11)
    freeze_layout(fig)
    placed = place_labels(cow, pending, avoid=_arrow_boxes(cow, arrows))
    boxes = label_boxes(fig, [t for t, _ in placed])
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return {"title": title, "labels": [t.get_text() for t, _ in placed], "boxes": boxes,
            "xlabels": [whole.get_xlabel(), cow.get_xlabel()],
            "ylabels": [whole.get_ylabel(), cow.get_ylabel()],
            "circle_box": None if box is None else [list(map(float, box[0])),
                                                    list(map(float, box[1]))]}


def zarrinkoob_bars(block, path, title, extra=None):
    rows = list(block["rows"].items())
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(9, 4))
    mean = [r["mean_pct"] for _, r in rows]
    sd = [r["sd_pct"] for _, r in rows]
    ax.bar(x, mean, yerr=sd, color="0.8", capsize=3, label="Zarrinkoob 2015 mean ± SD")
    ax.plot(x, [r["model_pct"] for _, r in rows], "o", color="tab:red", label="model (CAM)"
            if extra else "model")
    if extra:
        ax.plot(x, [extra["rows"][k]["model_pct"] for k, _ in rows], "^", color="tab:green",
                label="model (no CAM)")
    for i, (_, r) in enumerate(rows):
        ax.text(i, max(r["model_pct"], r["mean_pct"] + r["sd_pct"]) + 1.0,
                "✓" if r["within"] else "✗", ha="center", color="green" if r["within"] else "red")
    ax.set_xticks(x, [f"{k}\n{r['row'].replace('_', ' ')}" for k, r in rows], fontsize=7)
    ax.set_ylabel("% of inlet / outlet total")
    ax.set_title(f"{title}: {block['passed']}/{block['total']} within mean ± SD")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def heart_figures(waveforms, fig_dir, title):
    """P–V loops of both ventricles; aortic, LV and LA pressures over a cycle."""
    w = {k: np.asarray(v) for k, v in waveforms.items()}
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for v, p, lab, col in ((w["V_lv"], w["P_lv"], "left ventricle", "tab:red"),
                           (w["V_rv"], w["P_rv"], "right ventricle", "tab:blue")):
        ax[0].plot(np.append(v, v[0]), np.append(p, p[0]), color=col, label=lab)
    ax[0].set_xlabel("volume (mL)")
    ax[0].set_ylabel("pressure (mmHg)")
    ax[0].set_title("pressure–volume loops")
    ax[0].legend(fontsize=8)
    for key, lab in (("P_ao", "aorta"), ("P_lv", "left ventricle"), ("P_la", "left atrium")):
        ax[1].plot(w["t_s"], w[key], label=lab)
    ax[1].set_xlabel("time in cycle (s)")
    ax[1].set_ylabel("pressure (mmHg)")
    ax[1].set_title("pressures over one cycle")
    ax[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, os.path.join(fig_dir, "heart.png"))


def attribution_heatmap(topology, theta, path, title, sources, cmap="viridis",
                        label="θ (fraction of the sink's flow)", center=False):
    """Fig 3c / 8 counterpart: θ per terminal node × source, one labelled row per outlet
    (its label or node id), grouped by territory (every territory of the network, the six first),
    the colour scale fitted to the data (symmetric about 0 with ``center``). ``sources``: the
    names of θ's columns, in its order (the data's own: the topology's sources for a run's θ,
    never an assumed order). Returns what it drew (column and row labels, territory groups,
    colour limits)."""
    from cow_interfaces.labels import ALL_TERRITORIES, EXTRACRANIAL_TERRITORIES

    sinks = topology["sinks"]
    known = list(ALL_TERRITORIES) + sorted({k["territory"] for k in sinks} -
                                           set(ALL_TERRITORIES))
    order = [i for t in known for i, k in enumerate(sinks) if k["territory"] == t]
    mat = np.asarray(theta)[order]
    sources = list(sources)
    if mat.shape[1] != len(sources):
        raise ValueError(f"attribution heat map: {mat.shape[1]} columns, {len(sources)} "
                         f"source names")
    fig, ax = plt.subplots(figsize=(6.0, 0.2 * len(order) + 2.0))
    if center:
        lim = max(np.max(np.abs(mat)), 1e-12)
        vmin, vmax, cm = -lim, lim, "RdBu_r"
    else:
        vmin, vmax, cm = float(min(0.0, mat.min())), float(max(mat.max(), 1e-12)), cmap
    im = ax.imshow(mat, aspect="auto", cmap=cm, vmin=vmin, vmax=vmax)
    ax.set_xticks(range(len(sources)), sources)
    rows = [sinks[i].get("label") or sinks[i]["node"] for i in order]
    ax.set_yticks(range(len(order)), rows, fontsize=7)
    terr = [sinks[i]["territory"] for i in order]
    extra = sorted({t for t in terr if t in EXTRACRANIAL_TERRITORIES})
    if extra and not np.any(mat[[j for j, t in enumerate(terr) if t in extra]]):
        fig.text(0.01, 0.005, f"{', '.join(extra)}: the external carotids' beds are not brain "
                 f"territories; the inversion does not attribute them (rows 0)", fontsize=7,
                 va="bottom")
    groups = []
    for t in known:
        r = [j for j, tt in enumerate(terr) if tt == t]
        if r:
            groups.append(t)
            ax.axhline(r[-1] + 0.5, color="white", lw=1)
            ax.text(len(sources) - 0.6, r[0] - 0.4, t, va="top", ha="right", fontsize=7,
                    color="white", fontweight="bold")
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, label=label, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return {"columns": [t.get_text() for t in ax.get_xticklabels()], "rows": rows,
            "groups": groups, "vmin": vmin, "vmax": vmax}


def path_name(path, topology):
    """A path as readers name it: the canonical vessels it runs through, source first, then
    its outlet — 'RVA→BA→RP1→RPCoA→RMCA ⇒ RMaab' — instead of its id."""
    label = {s["id"]: s.get("label") for s in topology["segments"]}
    via = [label[i] for i in path["segments"] if label.get(i) in SEGMENTS]
    return "→".join(via or [path["source"]]) + f" ⇒ {path['sink']}"


def ensemble_figure(stats, path_ids, path, title):
    """Fig B1 counterpart: box plots of the 20 dominant path flows and their stability scores."""
    stats = np.asarray(stats)
    mean = stats[:, 5]
    top = np.argsort(-mean)[:20]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [3, 2]})
    for k, i in enumerate(top):
        med, q1, q3, lo, hi = stats[i, :5]
        ax[0].add_patch(matplotlib.patches.Rectangle((k - 0.3, q1), 0.6, max(q3 - q1, 1e-9),
                                                     fill=False, color="tab:blue"))
        ax[0].plot([k - 0.3, k + 0.3], [med, med], color="tab:red")
        ax[0].plot([k, k], [lo, q1], color="tab:blue", lw=0.8)
        ax[0].plot([k, k], [q3, hi], color="tab:blue", lw=0.8)
    ax[0].set_xlim(-0.8, len(top) - 0.2)
    ax[0].set_ylim(0, 1.1 * max(stats[top, 4].max(), 1e-9))
    ax[0].set_xticks(range(len(top)), [path_ids[i] for i in top], rotation=90, fontsize=6)
    ax[0].set_ylabel("path flow x_p (mL/s)")
    ax[0].set_title("top-20 paths over the ensemble (median, IQR, whiskers)", fontsize=9)
    ax[1].bar(range(len(top)), stats[top, 7], color="tab:green")
    ax[1].set_ylim(0, 1)
    ax[1].axhline(0.9, color="0.5", ls="--", lw=0.8)
    ax[1].set_xticks(range(len(top)), [path_ids[i] for i in top], rotation=90, fontsize=6)
    ax[1].set_title("stability score 1/(1 + σ_p/μ_p)", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def velocity_waveforms(rec, summ, path, title):
    """v(t) over the cycle of the vessels clinicians measure (cow_coordinator.velocity: the 1D
    midpoint Q/A of a 1D segment, the 0D cycle's Q over πr² of a 0D one), each with its PI and
    RI."""
    from cow_coordinator.velocity import SHORT, vessel_waveforms

    vel = vessel_waveforms(rec.topology, rec.segment_flow, rec.node_pressure,
                           rec.oned_waveforms)
    labs = [lab for lab in summ.get("waveforms", {}) if lab in vel]
    if not labs:
        return
    fig, ax = plt.subplots(figsize=(8.0, 6.0))
    for lab in labs:
        v = vel[lab][0]
        t = np.arange(len(v)) * rec.period / len(v)
        w = summ["waveforms"][lab]
        ax.plot(t, v, lw=1.3,
                label=f"{lab} ({SHORT[vel[lab][2]]})  PI {w['pi']:.2f}  RI {w['ri']:.2f}")
    ax.set_xlabel("time in the cycle (s)")
    ax.set_ylabel("cross-sectional mean velocity Q/A (cm/s)")
    ax.set_title(title, fontsize=10)
    # below the axes, where it covers no peak
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.13),
              frameon=False)
    fig.tight_layout()
    return _save(fig, path)


def pulse_wave(rec, path, title):
    """Pressure and velocity along aortic root → CCA → ICA → MCA over the cycle (the 1D
    inlet, middle and outlet of each; cow_coordinator.velocity.pulse_sites), coloured by the
    distance from the root, with the upstroke magnified: the foot of each site's pressure
    after the root's (the transit time) is marked. None unless those vessels are 1D."""
    from cow_coordinator.velocity import foot_time, pulse_sites, transit_time

    sites = pulse_sites(rec.topology, rec.node_pressure, rec.oned_waveforms)
    if len(sites) < 4:
        return None
    period = rec.period
    nt = len(sites[0][2])
    t = np.arange(nt) * period / nt
    cmap = plt.get_cmap("viridis")
    fig = plt.figure(figsize=(11.0, 7.0))
    grid = fig.add_gridspec(2, 2, width_ratios=(2.2, 1.0))
    ax_p, ax_v = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0])
    ax_z = fig.add_subplot(grid[:, 1])
    t0 = foot_time(sites[0][2], period)
    for k, (name, x, p, v) in enumerate(sites):
        colour = cmap(0.92 * k / (len(sites) - 1))
        tt = transit_time(p, sites[0][2], period)
        label = f"{name} ({x:.0f} mm" + ("" if v is None else f", foot +{1e3 * tt:.0f} ms") + ")"
        ax_p.plot(t, p, color=colour, lw=1.2, label=label)
        if v is not None:
            ax_v.plot(t, v, color=colour, lw=1.2)
        # the upstroke, relative to the root's foot
        shift = ((t - t0 + 0.25 * period) % period) - 0.25 * period
        order = np.argsort(shift)
        keep = (shift[order] > -0.015) & (shift[order] < 0.06)
        ax_z.plot(1e3 * shift[order][keep], p[order][keep], color=colour, lw=1.2)
        ax_z.plot(1e3 * tt, np.interp((t0 + tt) % period, t, p, period=period), "o",
                  color=colour, ms=4)
    ax_p.set_ylabel("pressure (mmHg)")
    ax_v.set_ylabel("mean velocity Q/A (cm/s)")
    ax_v.set_xlabel("time in the cycle (s)")
    ax_p.legend(fontsize=7, loc="upper right", frameon=False)
    ax_z.set_xlabel("time after the root's foot (ms)")
    ax_z.set_ylabel("pressure (mmHg)")
    ax_z.set_title("the upstroke (dots: each foot)", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def collateral_map(topology, block, path, title):
    """A collateral-status map: each territory's outlets coloured by the perfusion it retains
    against the baseline anatomy (red 0 % … green ≥ 100 %), labelled with that percentage;
    the pial anastomoses dotted, with an arrow along their flow; occluded segments black and
    dashed. Same view as :func:`network_map` (from above, anterior up). Returns what it
    drew."""
    xyz = {n["id"]: n["xyz"] for n in topology["nodes"]}
    terr = block["territories"]
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    lines = [[tuple(xyz[s["from"]][:2]), tuple(xyz[s["to"]][:2])]
             for s in topology["segments"] if s["model"] == "1d"]
    ax.add_collection(LineCollection(lines, colors="0.75", linewidths=1.0))
    for s in topology["segments"]:
        a, b = xyz[s["from"]], xyz[s["to"]]
        if s["model"] == "occluded":
            ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=2.5)
            ax.plot((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, "kx", ms=12, mew=3)
    flows = {ln["label"]: ln["mean_flow_ml_s"] for ln in block["links"]}
    for s in topology["segments"]:
        if s["model"] != "collateral":
            continue
        a, b = xyz[s["from"]], xyz[s["to"]]
        q = flows.get(s["label"], 0.0)
        ax.plot([a[0], b[0]], [a[1], b[1]], ":", color="tab:blue", lw=1.2)
        if abs(q) > 1e-9:
            tail, head = (a, b) if q > 0 else (b, a)
            ax.annotate("", xy=(0.4 * tail[0] + 0.6 * head[0], 0.4 * tail[1] + 0.6 * head[1]),
                        xytext=(0.6 * tail[0] + 0.4 * head[0], 0.6 * tail[1] + 0.4 * head[1]),
                        arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.0))
    cmap, norm = plt.get_cmap("RdYlGn"), matplotlib.colors.Normalize(0.0, 1.0)
    at, drawn = {}, {}
    for k in topology["sinks"]:
        kept = terr.get(k["territory"], {}).get("retained")
        p = xyz[k["node"]]
        ax.scatter([p[0]], [p[1]], s=70, color="0.6" if kept is None else cmap(norm(kept)),
                   edgecolors="k", linewidths=0.5, zorder=3)
        at.setdefault(k["territory"], []).append(p)
    for t, pts in at.items():
        kept = terr.get(t, {}).get("retained")
        cx, cy = np.mean([p[0] for p in pts]), np.mean([p[1] for p in pts])
        drawn[t] = f"{t} {'—' if kept is None else f'{100 * kept:.0f} %'}"
        ax.text(cx, cy + 4, drawn[t], fontsize=8, ha="center", weight="bold")
    grade = block.get("grade")
    _map_axes(ax, f"{title} (collateral grade {'none' if grade is None else grade})\n"
                  f"dotted: pial anastomoses, dashed ×: occluded; {ORIENTATION}")
    fig.colorbar(matplotlib.cm.ScalarMappable(norm, cmap), ax=ax, shrink=0.7,
                 label="perfusion retained vs baseline anatomy (1 = 100 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return {"territories": drawn, "xlabel": ax.get_xlabel(), "title": ax.get_title()}


def run_title(scen) -> str:
    """A run's name in its figures' titles: the scenario, and its stenoses if it has any
    ('baseline, RP1 50 % stenosis': the levels of a sweep are told apart)."""
    sten = ", ".join(f"{st['segment']} {st['severity_pct']:g} % stenosis"
                     for st in scen.data.get("stenosis") or [])
    return f"{scen.name}, {sten}" if sten else scen.name


def run_figures(rec, summ, fig_dir) -> dict:
    """Every figure of a run into ``fig_dir``; returns {file name: what it drew}."""
    drawn = {}
    summ = {**summ, "scenario": run_title(rec.scenario)}
    rev = set()
    if rec.baseline_flow:
        q = rec.mean_flow
        rev = {s["id"] for i, s in enumerate(rec.topology["segments"])
               if rec.baseline_flow.get(s["id"], 0.0) * q[i] < 0}
    drawn["network_flow.png"] = network_map(
        rec.topology, rec.mean_flow, os.path.join(fig_dir, "network_flow.png"),
        f"{summ['scenario']}: mean segment flow", reversed_ids=rev)
    drawn["zarrinkoob.png"] = zarrinkoob_bars(
        summ["zarrinkoob"], os.path.join(fig_dir, "zarrinkoob.png"),
        f"{summ['scenario']} vs Zarrinkoob 2015 ({summ['condition']})")
    if rec.inversion is not None:
        drawn["attribution.png"] = attribution_heatmap(
            rec.topology, rec.inversion["attribution"], os.path.join(fig_dir, "attribution.png"),
            f"{summ['scenario']}: source → sink contributions (Eq 16)",
            [s["label"] for s in rec.topology["sources"]])
        if rec.inversion.get("ensemble_stats") is not None:
            drawn["ensemble.png"] = ensemble_figure(
                rec.inversion["ensemble_stats"],
                [path_name(p, rec.topology) for p in rec.inversion["path_list"]],
                os.path.join(fig_dir, "ensemble.png"),
                f"{summ['scenario']}: Appendix B ensemble "
                f"({rec.inversion['ensemble']['members']} members)")
    drawn["velocity_waveforms.png"] = velocity_waveforms(
        rec, summ, os.path.join(fig_dir, "velocity_waveforms.png"),
        f"{summ['scenario']}: velocity waveforms (Q/A; TCD reports about twice the mean "
        f"velocity)")
    drawn["pulse_wave.png"] = pulse_wave(
        rec, os.path.join(fig_dir, "pulse_wave.png"),
        f"{summ['scenario']}: the pulse wave from the aortic root to the MCA (1D)")
    if rec.heart and rec.heart.get("waveforms"):
        drawn["heart.png"] = heart_figures(rec.heart["waveforms"], fig_dir,
                                           f"{summ['scenario']}: closed-loop heart")
    if "collaterals" in summ:
        drawn["collateral_status.png"] = collateral_map(
            rec.topology, summ["collaterals"], os.path.join(fig_dir, "collateral_status.png"),
            f"{summ['scenario']}: perfusion retained")
    return {k: v for k, v in drawn.items() if v is not None}
