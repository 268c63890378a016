"""Calibrate and write the default network (src/cow_network/cow_network/data/default_network.json)
— a call of `cow calibrate` (cow_studies.calibrate) on the builder's network.

The geometry is cow_network.anatomy.build_default_network (Alastruey 2007 circle, Padmos 2022
M1/A2/SCA, the seeded Murray distal trees with the length/radius ratios of DEFAULT_TREE). The
calibration uses the baseline only (complete circle, no stenosis), as the shipped baseline
scenario runs it but with the 0D network alone (the closed-loop heart, the Table A2 beds; the
1D correction changes the flows by < 1 %): weighted least squares of each territory's demand
(its bed conductance against Table A2; one for both sides) and the vertebral radius (both
sides) against Zarrinkoob et al.
2015 — the ten relative rows of the complete circle (% of the inlets' and of the outlet
vessels' sums) and the absolute flows (tCBF, ICA, VA, BA, M1, A1, P2; mL/min), each with its
SD. The variants are not looked at. The plateau of autoregulation is a constraint (every
territory within ±15 % of its baseline at mean aortic pressure 60 and 120 mmHg with CAM): the
anterior cerebral trees, the longest (λ = 80) and so the first to lose it when the beds draw
more, are shortened by a factor from a short list, longest first, until the calibrated network
keeps the plateau.

    .venv/bin/python tools/calibrate_default_network.py [--out DIR]
"""
import argparse
import json
import os
import sys
import tempfile

import cowsim
from cow_coordinator import zarrinkoob
from cow_network.anatomy import DEFAULT_SEED, DEFAULT_TREE, DEFAULT_VA_RADIUS_MM, \
    build_default_network
from cow_network.build import default_network_path
from cow_network.loader import parse_network, to_document
from cow_studies import calibrate as C
from cow_studies.autoregulation import BAND, autoregulation_curve

PARAMS = ["territory_demand:RACA+LACA", "territory_demand:RMCA+LMCA",
          "territory_demand:RPCA+LPCA", "radius:RVA+LVA"]
ACA_TREE_FACTORS = (1.0, 0.85, 0.7, 0.55, 0.4)


def targets_csv(path):
    """The Zarrinkoob 2015 targets: the complete circle's relative rows and the absolute
    flows, each with its SD."""
    ref = zarrinkoob.absolute_reference()
    labels = zarrinkoob.vessel_labels("complete", "R")
    with open(path, "w") as f:
        f.write("# Zarrinkoob et al. 2015 (cow_coordinator/data): relative rows of the complete "
                "circle, absolute flows\ntarget,value,sd,unit\n")
        for row, (mean, sd) in zarrinkoob.reference()["complete"].items():
            f.write(f"{labels[row]},{mean},{sd},%\n")
        for name, (_, quantity) in zarrinkoob.ABSOLUTE_ROWS.items():
            mean, sd, _ = ref[quantity]
            f.write(f"{name},{mean},{sd},mL/min\n")
    return path


def _calibrate(doc):
    """(calibration, plateau deviation, relative block, absolute block) of a network."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "built.json")
        with open(path, "w") as f:
            json.dump(doc, f)
        scen = cowsim.load_scenario("baseline", network=path, oned={"enabled": False},
                                    inversion={"enabled": False})
        cal = C.calibrate(scen, targets_csv(os.path.join(tmp, "targets.csv")), PARAMS)
    curve = autoregulation_curve(cal.scenario, pressures=(60, 120))
    worst = max(abs(v - 1.0) for row in curve.rows for k, v in row.items()
                if k.endswith("_cam"))
    res = cowsim.simulate(cal.scenario).raise_for_status()
    return cal, worst, res.summary["zarrinkoob"], res.summary["zarrinkoob_absolute"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None, help="also write the calibration's files here")
    args = ap.parse_args()
    net = build_default_network(DEFAULT_TREE, va_radius_mm=DEFAULT_VA_RADIUS_MM)
    built = to_document(net)
    tree = C.parameters(["distal_length_ratio:RACA", "distal_length_ratio:LACA"], built)
    for factor in ACA_TREE_FACTORS:
        cal, worst, rel, absolute = _calibrate(C.apply(built, tree, [factor, factor]))
        print(f"ACA trees x{factor}: relative rows {rel['passed']}/10, absolute rows "
              f"{absolute['passed']}/{absolute['total']} within mean ± SD; plateau deviation "
              f"at 60/120 mmHg {worst:.3f} (limit {BAND})", flush=True)
        if worst <= BAND and rel["passed"] == 10:
            break
    else:
        sys.exit("no ACA tree length keeps the plateau and the relative rows")
    if args.out:
        C.write(cal, args.out)
    print(cal.table()[["value", "se", "unit"]].to_string())
    doc = cal.network
    doc["name"] = net.name
    doc["provenance"] = dict(net.provenance)
    doc["provenance"]["calibration"] = {
        "tool": "tools/calibrate_default_network.py (cow calibrate)",
        "objective": "weighted least squares: Zarrinkoob 2015 relative rows (complete) and "
                     "absolute flows, baseline only",
        "aca_tree_length_factor": factor,
        "parameters": {p.name: round(float(v), 6) for p, v in zip(cal.parameters, cal.values)},
        "result": {"cost": round(cal.cost, 4), "relative_within": rel["passed"],
                   "absolute_within": absolute["passed"], "absolute_rows": absolute["total"],
                   "plateau_max_deviation_60_120": round(worst, 4),
                   "condition_number": round(cal.condition_number, 2)}}
    parse_network(doc, "calibrated")       # must load
    path = default_network_path()
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"-> {os.path.relpath(path)} (seed {DEFAULT_SEED}, {len(doc['segments'])} segments, "
          f"{len(doc['sinks'])} outlets)")


if __name__ == "__main__":
    main()
