"""The figures written with a cohort (DIR/figures/): per variant the distribution of the
communicating and territory flows; the reversal probability against stenosis severity; the
reversal thresholds by variant; the variant mix drawn against the spec's."""
from __future__ import annotations

import os

from cow_interfaces.labels import COMMUNICATING, TERRITORIES


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _box_by_variant(ax, frame, col, variants, title, fliers, failed=None):
    """One box per variant of column ``col`` of ``frame``, every subject's value a point on
    it (jittered sideways), n under each variant's name — and, for a variant whose subjects
    all failed (``failed``: variant → failed subjects), no box but 'n = 0 (k failed)'."""
    import numpy as np

    failed = failed or {}
    data = [frame.loc[frame["variant"] == v, col].dropna().values for v in variants]
    ax.boxplot([d if len(d) else [np.nan] for d in data], showfliers=fliers, widths=0.55)
    rng = np.random.default_rng(0)
    for i, d in enumerate(data, 1):
        if len(d):
            ax.plot(i + rng.uniform(-0.16, 0.16, len(d)), d, "o", ms=2.5, color="tab:blue",
                    alpha=0.6, zorder=3)
    ticks = []
    for v, d in zip(variants, data):
        f = failed.get(v, 0)
        ticks.append(f"{v}\nn = {len(d)}" + (f" ({f} failed)" if f else ""))
    ax.set_xticks(range(1, len(variants) + 1), ticks, rotation=60, fontsize=6.5)
    ax.set_title(title, fontsize=9)
    return {v: len(d) for v, d in zip(variants, data)}


def _save(plt, fig, path):
    """Write and close ``fig``; returns what it shows (cow_coordinator.figures.describe)."""
    from cow_coordinator.figures import describe

    fig.tight_layout()
    d = describe(fig)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return d


def _reference_rows(df):
    """One row per subject: its baseline run, or the unstenosed level, or CAM on."""
    d = df[df["status"] != "failed"]
    base = d[d["study"] == "baseline"]
    if len(base):
        return base
    st = d[d["study"].str.startswith("stenosis") & (d["level"] == 0)]
    if len(st):
        return st.drop_duplicates("subject")
    return d[(d["study"] == "cam") & (d["cam"] == True)]  # noqa: E712 — a pandas mask


def _failed_subjects(df):
    """Variant → the subjects none of whose rows converged or ran (their flows are missing)."""
    if "status" not in df:
        return {}
    ok = df[df["status"] != "failed"]["subject"].unique()
    bad = df[~df["subject"].isin(ok)].drop_duplicates("subject")
    return bad["variant"].value_counts().to_dict()


def flows_by_variant(df, path):
    plt = _plt()
    ref = _reference_rows(df)
    cols = [c for c in [f"q_{c}_ml_s" for c in COMMUNICATING] +
            [f"t_{t}_ml_s" for t in TERRITORIES] if c in ref and ref[c].notna().any()]
    failed = _failed_subjects(df)
    variants = sorted(set(ref["variant"].unique()) | set(failed))
    n = len(cols)
    ncol = 3
    nrow = max(1, -(-n // ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
    counts = {}
    for ax, c in zip(axes.flat, cols):
        counts = _box_by_variant(ax, ref, c, variants, c.replace("q_", "").replace("t_", "")
                                 .replace("_ml_s", "") + " (mL/s)", fliers=False,
                                 failed=failed)
        ax.axhline(0, color="0.7", lw=0.6)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"Flows by CoW variant: a box per variant, a point per subject "
                 f"({len(ref)} subjects; n per variant under its name)")
    d = _save(plt, fig, path)
    d["n"] = counts
    d["failed"] = failed
    return d


def reversal_probability(df, path):
    """Per communicating artery the fraction of subjects whose flow is reversed against 0 %:
    markers at the severities run (each over the subjects whose run converged there, n
    written by it), and — where the study bisected the reversals — the fraction at every
    severity from the subjects' thresholds (a step line: at s a subject is reversed when its
    threshold is ≤ s), no line through levels that were not run."""
    import numpy as np

    plt = _plt()
    st = df[df["study"].str.startswith("stenosis") & (df["status"] != "failed")]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    drawn, lines = 0, 0
    colours = dict(zip(COMMUNICATING, ("tab:purple", "tab:red", "tab:blue")))
    for c in COMMUNICATING:
        col = f"rev_{c}"
        if col not in st or st[col].isna().all():
            continue
        g = st.dropna(subset=[col]).groupby("level")[col]
        p, n = g.apply(lambda s: s.astype(float).mean()), g.size()
        ax.plot(p.index, p.values, "o", color=colours[c], label=f"{c} (runs)")
        for x, y, k in zip(p.index, p.values, n.values):
            ax.annotate(f"n={k}", (x, y), textcoords="offset points", xytext=(3, 4),
                        fontsize=6, color=colours[c])
        thr = f"thr_{c}_pct"
        if thr in st:
            subj = st.drop_duplicates("subject")
            t = subj[thr].to_numpy(dtype=float)
            lv = np.arange(0.0, float(st["level"].max()) + 1.0)
            if np.isfinite(t).any():
                frac = [(np.nan_to_num(t, nan=np.inf) <= s).mean() for s in lv]
                ax.step(lv, frac, where="post", color=colours[c], lw=1.0, alpha=0.8,
                        label=f"{c} (bisected thresholds, {len(t)} subjects)")
                lines += 1
        drawn += 1
    if not drawn:                            # a network without communicating arteries
        ax.text(0.5, 0.5, "no communicating artery in this network", ha="center",
                va="center", transform=ax.transAxes)
    ax.set_xlabel(f"stenosis severity of {st['study'].iloc[0].split(':')[1]} (%)"
                  if len(st) else "stenosis severity (%)")
    ax.set_ylabel("fraction of subjects reversed\n(of the n converged at that severity)",
                  fontsize=8)
    ax.set_ylim(-0.02, 1.08)
    if drawn:
        ax.legend(fontsize=7)
    ax.set_title("Reversal probability against stenosis severity", fontsize=10)
    d = _save(plt, fig, path)
    d["step_lines"] = lines
    return d


def thresholds_by_variant(df, path):
    plt = _plt()
    cols = [f"thr_{c}_pct" for c in COMMUNICATING if f"thr_{c}_pct" in df]
    d = df.drop_duplicates("subject")
    variants = sorted(d["variant"].unique())
    fig, axes = plt.subplots(1, len(cols), figsize=(4.5 * len(cols), 3.9), squeeze=False)
    for ax, c in zip(axes.flat, cols):
        _box_by_variant(ax, d, c, variants, f"{c[4:-4]}: reversal threshold (%)", fliers=False,
                        failed=_failed_subjects(df))
    return _save(plt, fig, path)


def variant_mix(df, spec, path):
    plt = _plt()
    drawn = df.drop_duplicates("subject")["variant"].value_counts(normalize=True)
    names = list(spec.variants)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], [spec.variants[n] for n in names], 0.4, label="spec")
    ax.bar([i + 0.2 for i in x], [drawn.get(n, 0.0) for n in names], 0.4, label="drawn")
    ax.set_xticks(list(x), names, rotation=60, fontsize=7)
    ax.set_ylabel("fraction of subjects")
    ax.legend()
    ax.set_title(f"Variant mix ({df['subject'].nunique()} subjects)")
    return _save(plt, fig, path)


def cohort_figures(df, spec, outdir):
    """Every figure that the table supports; returns their paths."""
    os.makedirs(outdir, exist_ok=True)
    made = []
    jobs = [("flows_by_variant.png", lambda p: flows_by_variant(df, p)),
            ("variant_mix.png", lambda p: variant_mix(df, spec, p))]
    if df["study"].str.startswith("stenosis").any():
        jobs.append(("reversal_probability.png", lambda p: reversal_probability(df, p)))
    if any(c.startswith("thr_") for c in df.columns):
        jobs.append(("reversal_thresholds.png", lambda p: thresholds_by_variant(df, p)))
    for name, fn in jobs:
        path = os.path.join(outdir, name)
        fn(path)
        made.append(path)
    return made
