"""The paper's comparison with Zarrinkoob et al. 2015 (Fig 3b, 4b, 5b).

Reference: data/zarrinkoob2015_variants_pct.csv (% of tCBF by CoW configuration, as used by the
paper's authors; provenance in its header). Normalisation (docs/validation.md): the 4 inlets are
divided by their sum, the 6 outlet vessels (ACA, MCA, PCA each side) by theirs; ACA is read at
A2, or at A1 in the hypoplastic-A1 condition; PCA at P2; MCA at M1. 'ipsi' is the side of the
variant (the right side for the complete circle)."""
from __future__ import annotations

import csv
from importlib import resources

ROWS = ("ipsi_ICA", "contra_ICA", "ipsi_VA", "contra_VA", "ipsi_ACA", "contra_ACA",
        "ipsi_MCA", "contra_MCA", "ipsi_PCA", "contra_PCA")
INLET_ROWS = ROWS[:4]


def reference():
    """{condition: {row: (mean_pct, sd_pct)}} of the renormalised columns."""
    out = {}
    path = resources.files("cow_coordinator").joinpath("data", "zarrinkoob2015_variants_pct.csv")
    with open(str(path), encoding="utf-8") as f:
        lines = [line for line in f if not line.startswith("#")]
    for row in csv.DictReader(lines):
        cfg = row["config"]
        key = row["vessel"].split("(")[0]
        out.setdefault(cfg, {})[key] = (float(row["mean_renorm_pct"]), float(row["sd_renorm_pct"]))
    return out


def vessel_labels(condition: str, ipsi: str = "R") -> dict:
    """row → canonical segment label read for it."""
    contra = "L" if ipsi == "R" else "R"
    aca = "A1" if condition == "hypoplastic_A1" else "A2"
    return {"ipsi_ICA": f"{ipsi}ICA", "contra_ICA": f"{contra}ICA",
            "ipsi_VA": f"{ipsi}VA", "contra_VA": f"{contra}VA",
            "ipsi_ACA": f"{ipsi}{aca}", "contra_ACA": f"{contra}{aca}",
            "ipsi_MCA": f"{ipsi}MCA", "contra_MCA": f"{contra}MCA",
            "ipsi_PCA": f"{ipsi}P2", "contra_PCA": f"{contra}P2"}


def compare(mean_flow: dict, condition: str, ipsi: str = "R") -> dict:
    """The summary's ``zarrinkoob`` block from {label: mean flow mL/s} (absent vessels → 0)."""
    ref = reference()[condition]
    labels = vessel_labels(condition, ipsi)
    flow = {row: max(float(mean_flow.get(lab, 0.0)), 0.0) for row, lab in labels.items()}
    inlet_sum = sum(flow[r] for r in INLET_ROWS)
    outlet_sum = sum(flow[r] for r in ROWS[4:])
    rows = {}
    for r in ROWS:
        denom = inlet_sum if r in INLET_ROWS else outlet_sum
        pct = 100.0 * flow[r] / denom if denom > 0 else 0.0
        mean, sd = ref[r]
        rows[labels[r]] = {"row": r, "model_pct": pct, "mean_pct": mean, "sd_pct": sd,
                           "within": bool(abs(pct - mean) <= sd + 1e-9)}
    return {"condition": condition, "ipsilateral": ipsi, "rows": rows,
            "passed": sum(v["within"] for v in rows.values()), "total": len(rows)}


#: the absolute rows (Zarrinkoob et al. 2015, data/zarrinkoob2015.csv; per side where the
#: paper gives one value for each side): summary row → (label(s) read, csv quantity)
ABSOLUTE_ROWS = {
    "tCBF": (("RICA", "LICA", "RVA", "LVA"), "tCBF (sum ICA+VA)"),
    "RICA": (("RICA",), "ICA (per side)"), "LICA": (("LICA",), "ICA (per side)"),
    "RVA": (("RVA",), "VA (per side)"), "LVA": (("LVA",), "VA (per side)"),
    "BA": (("BA",), "BA"),
    "RMCA": (("RMCA",), "MCA (per side; M1)"), "LMCA": (("LMCA",), "MCA (per side; M1)"),
    "RA1": (("RA1",), "ACA (per side; A1)"), "LA1": (("LA1",), "ACA (per side; A1)"),
    "RP2": (("RP2",), "PCA (per side; P2)"), "LP2": (("LP2",), "PCA (per side; P2)"),
}


def absolute_reference():
    """{quantity: (mean, sd, confidence)} of the absolute flows (mL/min, group 'all')."""
    path = resources.files("cow_coordinator").joinpath("data", "zarrinkoob2015.csv")
    with open(str(path), encoding="utf-8") as f:
        lines = [line for line in f if not line.startswith("#")]
    out = {}
    for row in csv.DictReader(lines):
        if row["group"] == "all" and row["unit"] == "mL/min" and row["mean"] and row["sd"]:
            out[row["quantity"]] = (float(row["mean"]), float(row["sd"]),
                                    row["confidence"].split()[0])
    return out


def compare_absolute(mean_flow: dict) -> dict:
    """The summary's ``zarrinkoob_absolute`` block from {label: mean flow mL/s}: per row the
    model's flow in mL/min against the population mean ± SD, and the literature value's
    confidence (A stated, B two sources agree, C back-derived: data/zarrinkoob2015.csv)."""
    ref = absolute_reference()
    rows = {}
    for name, (labels, quantity) in ABSOLUTE_ROWS.items():
        if not all(lab in mean_flow for lab in labels):
            continue
        q = 60.0 * sum(float(mean_flow[lab]) for lab in labels)
        mean, sd, conf = ref[quantity]
        rows[name] = {"row": quantity, "model_ml_min": q, "mean_ml_min": mean,
                      "sd_ml_min": sd, "within": bool(abs(q - mean) <= sd + 1e-9),
                      "confidence": conf}
    return {"rows": rows, "passed": sum(r["within"] for r in rows.values()),
            "total": len(rows)}
