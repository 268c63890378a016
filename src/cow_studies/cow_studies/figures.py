"""Figures of studies (PNG, matplotlib Agg): communicating-artery flows against stenosis
severity, per condition, and the autoregulation curves. A run's own figures are
cow_coordinator.figures."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cow_interfaces.labels import COMMUNICATING, TERRITORIES  # noqa: E402


def sweep_figure(entries, segment, path, title, requested=None, thresholds=None):
    """Communicating-artery mean flows at each computed stenosis severity — markers only, no
    line through levels that were not run: filled at the requested levels, open at the
    bisection's — ↻ where an artery is reversed against 0 %, and a dotted vertical line at each
    bisected reversal severity; a level whose run failed is a grey × on the zero line. Returns
    what it drew (title, axis labels, legend, and the data lines joining points: none)."""
    entries = sorted(entries, key=lambda e: float(e["level"]))
    failed = [float(e["level"]) for e in entries if not e["communicating"]]
    entries = [e for e in entries if e["communicating"]]
    lv = [float(e["level"]) for e in entries]
    req = set(lv) if requested is None else {float(x) for x in requested} | {0.0}
    fig, ax = plt.subplots(figsize=(7, 4))
    reversed_any = False
    for art, col in zip(COMMUNICATING, ("tab:purple", "tab:red", "tab:blue")):
        q = [e["communicating"].get(art, {}).get("mean_flow_ml_s", np.nan) for e in entries]
        for x, y in zip(lv, q):
            ax.plot([x], [y], "o", color=col, ms=5, mfc=col if x in req else "white")
        ax.plot([], [], "o", color=col, label=art)
        for x, y, e in zip(lv, q, entries):
            if e["reversed"].get(art):
                reversed_any = True
                ax.annotate("↻", (x, y), textcoords="offset points", xytext=(4, 4), color=col)
        b = (thresholds or {}).get(art) or {}
        if b.get("reverses"):
            ax.axvline(b["level_pct"], color=col, ls=":", lw=1.0)
            ax.annotate(f"{art} {b['level_pct']:g} %", (b["level_pct"], 1.0),
                        xycoords=("data", "axes fraction"), rotation=90, va="top",
                        ha="right", fontsize=7, color=col)
    if any(x not in req for x in lv):
        ax.plot([], [], "o", color="0.4", mfc="white", label="bisection run")
    if reversed_any:
        ax.plot([], [], ls="none", marker="$↻$", color="0.2", ms=8,
                label="↻ reversed against 0 %")
    if failed:
        ax.plot(failed, [0.0] * len(failed), "x", color="0.5", ms=8, mew=2, label="run failed")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(f"stenosis severity R_s of {segment} (%)")
    ax.set_ylabel("mean flow (mL/s)\nACoA +: left→right, PCoA +: anterior→posterior", fontsize=8)
    shown = ", ".join(f"{x:g}" for x in sorted(req & set(lv)))
    ax.set_title(f"{title}: {segment} stenosis at {shown} %", fontsize=10)
    legend = ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    drawn = {"title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
             "legend": [t.get_text() for t in legend.get_texts()],
             "data_lines": [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1
                            and len(set(ln.get_xdata())) > 1 and len(set(ln.get_ydata())) > 1]}
    plt.close(fig)
    return drawn


def communicating_bars(conditions, path, title):
    """Fig 6b / Fig 7 table counterpart: mean flow of each communicating artery per condition
    (grouped bars), with ↻ where the direction is reversed relative to the first condition.

    ``conditions`` is a list of (name, {artery: mean flow mL/s}); the first is the reference."""
    names = [n for n, _ in conditions]
    ref = conditions[0][1]
    x = np.arange(len(COMMUNICATING))
    w = 0.8 / len(conditions)
    fig, ax = plt.subplots(figsize=(9, 4))
    cmap = plt.get_cmap("tab10")
    for j, (name, q) in enumerate(conditions):
        vals = [q.get(a, np.nan) for a in COMMUNICATING]
        xs = x - 0.4 + w * (j + 0.5)
        ax.bar(xs, vals, w, color=cmap(j % 10), label=name)
        for xi, a, v in zip(xs, COMMUNICATING, vals):
            if j and np.isfinite(v) and ref.get(a, 0.0) * v < 0:
                ax.annotate("↻", (xi, v), ha="center", va="bottom" if v >= 0 else "top",
                            fontsize=9)
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_xticks(x, COMMUNICATING)
    ax.set_ylabel("mean flow (mL/s)\nACoA +: left→right, PCoA +: anterior→posterior", fontsize=8)
    ax.set_title(title + f"  (↻ reversed vs {names[0]})")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    from cow_coordinator.figures import describe
    d = describe(fig)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return d


def autoregulation_figure(rows, band, plateau_cam, path, title, breakthrough_mmHg=None):
    """Territory flow / baseline against mean aortic pressure: with CAM (solid) and without
    (dotted), one colour per territory, right filled circles, left open squares (right and
    left coincide in a symmetric network), the ±band around baseline shaded, the classic
    60–120 mmHg range marked, and from ``breakthrough_mmHg`` on the breakthrough (CAM flow
    above the passive bed's). Returns what it drew (legend, the curves per territory)."""
    p = [r["p_mmHg"] for r in rows]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    colours = dict(zip(("ACA", "MCA", "PCA"), ("tab:orange", "tab:red", "tab:blue")))
    curves = []
    for t in TERRITORIES:
        if f"{t}_cam" not in rows[0]:
            continue
        col, right = colours.get(t[1:], "0.3"), t.startswith("R")
        mk = dict(marker="o" if right else "s", ms=4 if right else 5,
                  mfc=col if right else "none", color=col)
        ax.plot(p, [r[f"{t}_cam"] for r in rows], "-", lw=1.4 if right else 1.0,
                label=f"{t} CAM", **mk)
        ax.plot(p, [r[f"{t}_nocam"] for r in rows], ":", lw=1.0, color=col, alpha=0.7)
        curves.append(t)
    ax.plot([], [], ":", color="0.3", label="no CAM (passive beds)")
    ax.axhspan(1 - band, 1 + band, color="0.9", zorder=0)
    ax.axvspan(60, 120, color="tab:green", alpha=0.06, zorder=0)
    if breakthrough_mmHg is not None:
        ax.axvspan(breakthrough_mmHg, max(p), color="tab:red", alpha=0.07, zorder=0)
        ax.text(breakthrough_mmHg, ax.get_ylim()[1], " breakthrough:\n forced dilatation",
                va="top", fontsize=7, color="tab:red")
    ax.set_xlabel("mean aortic pressure (mmHg)")
    ax.set_ylabel("territory flow / baseline")
    ax.set_title(f"autoregulation ({title}); plateau with CAM {plateau_cam} mmHg", fontsize=10)
    legend = ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return {"legend": [t.get_text() for t in legend.get_texts()], "curves": curves}


def collateral_figure(rows, doc, path, title):
    """Perfusion retained (fraction of the baseline anatomy's territory flow) against the
    collateral grade: the territories the occlusion takes flow from as bars, the others as
    markers, the 30 % ischaemic threshold dashed. Returns what it drew."""
    grades = [r["grade"] for r in rows]
    affected = doc["affected_territories"]
    others = [t for t in rows[0] if not t.endswith("_via") and t != "grade"
              and t not in affected]
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    width = 0.8 / max(len(affected), 1)
    for i, t in enumerate(affected):
        x = [g - 0.4 + width * (i + 0.5) for g in grades]
        ax.bar(x, [r[t] for r in rows], width=width * 0.9, label=f"{t} (occluded side)")
    for t in others:
        ax.plot(grades, [r[t] for r in rows], "o-", ms=3, lw=0.8, alpha=0.6, label=t)
    thr = doc["ischaemic_threshold"]
    ax.axhline(thr, ls="--", color="k", lw=1)
    ax.text(grades[0] - 0.45, thr + 0.02, f"ischaemic threshold {100 * thr:.0f} % "
            "(Phan 2014; CT-perfusion core)", fontsize=7)
    ax.set_xticks(grades)
    ax.set_xticklabels([f"{g}\nnone" if not doc["grade_table"][g]["anastomoses_per_zone"] else
                        f"{g}\n{doc['grade_table'][g]['anastomoses_per_zone']}×"
                        f"{doc['grade_table'][g]['diameter_mm']:g} mm" for g in grades],
                       fontsize=8)
    ax.set_xlabel("collateral grade (anastomoses per border zone × diameter)")
    ax.set_ylabel("perfusion retained / baseline")
    ax.set_ylim(0, max(1.1, max(r[t] for r in rows for t in affected + others) + 0.05))
    ax.set_title(f"{', '.join(doc['occluded'])} occluded ({title}): perfusion retained "
                 f"against collateral grade", fontsize=10)
    legend = ax.legend(fontsize=7, ncol=2, loc="center left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return {"legend": [t.get_text() for t in legend.get_texts()], "bars": affected}


def dynamic_figure(doc, cuff, spec, path):
    """Dynamic autoregulation: the thigh-cuff response (MAP and MCA velocity, each relative to
    rest, with the fitted Tiecks curve) and the transfer function of the spontaneous
    fluctuations (gain, phase, coherence against frequency, the CARNet bands shaded). Returns
    what it drew."""
    from cow_coordinator.figures import describe
    from cow_studies.dynamic_indices import BANDS

    t, p, v, fit = cuff
    rest = t < doc["thigh_cuff"]["rest_s"]
    fig, ax = plt.subplots(1, 4, figsize=(15, 3.8))
    ax[0].plot(t, p / p[rest].mean(), color="0.3", label="MAP")
    ax[0].plot(t, v / v[rest].mean(), color="tab:red", label="MCA velocity")
    ax[0].plot(t, fit / v[rest].mean(), "--", color="tab:blue",
               label=f"Tiecks fit, ARI {doc['ari']:.1f}")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("relative to rest")
    ax[0].set_title(f"thigh cuff ({'impaired' if doc['impaired'] else 'healthy'})", fontsize=9)
    ax[0].legend(fontsize=7)
    f = spec["f_hz"]
    keep = (f >= 0.01) & (f <= 0.5)
    for a, key, lab in ((ax[1], "gain", "gain (% per %)"), (ax[2], "phase_deg", "phase (°)"),
                        (ax[3], "coherence", "coherence")):
        a.plot(f[keep], spec[key][keep], color="tab:purple")
        for name, (lo, hi) in BANDS.items():
            a.axvspan(lo, hi, color={"VLF": "0.93", "LF": "0.86", "HF": "0.93"}[name], zorder=0)
            a.text((lo * hi) ** 0.5, 1.0, name, transform=a.get_xaxis_transform(), fontsize=7,
                    ha="center", va="bottom")
        a.set_xscale("log")
        a.set_xlabel("frequency (Hz)")
        a.set_ylabel(lab)
    ax[3].set_ylim(0, 1.05)
    ax[2].axhline(0, color="0.5", lw=0.6)
    fig.suptitle(f"dynamic autoregulation, {doc['scenario']} (τ = {doc['tau_s']:g} s): "
                 f"ARI {doc['ari']:.1f}, LF phase {doc['tfa']['LF']['phase_deg']:.0f}°",
                 fontsize=10)
    fig.tight_layout()
    d = describe(fig)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return d
