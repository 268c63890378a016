"""Perfusion retained against collateral grade (`cow collaterals`, ``cowsim.collateral_curve``):
the scenario's occlusion run at every grade 0–4 of the pial collaterals, each a run of the same
Fig. 2 loop (:func:`cow_coordinator.api.simulate`), compared with the literature.

Defaults: the right M1 occlusion (m1_occlusion_grade3, its grade replaced), the 0D + CAM model
with the closed-loop heart and the inversion (``oned=True`` couples the 1D segments too; the
shipped scenarios run with them), in process.

What it is compared with (docs/validation.md, "Collaterals"):

* the ischaemic threshold of 30 % of baseline flow — the critical level of Phan et al. 2014
  (Front Neurol 5:176, computer model of MCA occlusion), the same cut as the CT-perfusion
  ischaemic core (relative CBF < 30 %): a grade whose occluded territory keeps less is a core,
  more a penumbra that collaterals hold;
* Phan et al. 2014's finding that inter-territorial anastomoses had to exceed ~1.0 mm diameter
  to bring the occluded MCA territory above 30 %: each grade's anastomoses into the territory as
  one Poiseuille-equivalent vessel, d_eq = (Σ n d⁴)^¼ over its border zones.

Writes collaterals.csv, collaterals.json and figures/collaterals.png (retained perfusion per
territory against grade, the 30 % threshold drawn), plus each grade's collateral-status map."""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from cow_coordinator.api import simulate
from cow_coordinator.scenario import load_scenario
from cow_interfaces.errors import ConfigError
from cow_studies.study_files import write_rows_and_doc
from cow_network.collaterals import BORDER_ZONES, GRADES

ISCHAEMIC_THRESHOLD = 0.30
PHAN_2014_DIAMETER_MM = 1.0


def equivalent_diameter_mm(grade: int, zones: int) -> float:
    """The grade's anastomoses of ``zones`` border zones as one Poiseuille-equivalent vessel of
    the same length: d_eq = (zones · n · d⁴)^¼ (mm)."""
    n, d = GRADES[grade]
    return (zones * n * d ** 4) ** 0.25


@dataclass
class CollateralCurve:
    """``rows``: per grade, each territory's retained perfusion (``<T>``, a fraction of the
    baseline anatomy's flow) and the share of it arriving through collaterals
    (``<T>_via``); ``doc``: what collaterals.json holds."""

    rows: list
    doc: dict

    @property
    def table(self):
        import pandas as pd

        return pd.DataFrame(self.rows).set_index("grade")


def collateral_curve(scenario="m1_occlusion_grade3", grades=tuple(sorted(GRADES)), out=None,
                     oned=False, transport="inprocess", stream=None, quiet=True
                     ) -> CollateralCurve:
    """The curve of ``scenario`` (a Scenario, name or path with an occlusion); see the module
    docstring."""
    stream = stream or sys.stderr
    scen = load_scenario(scenario)
    occluded = [e["occlude"] for e in scen.variant if isinstance(e, dict) and "occlude" in e]
    if not occluded:
        raise ConfigError(f"collaterals: scenario '{scen.name}' occludes nothing (add "
                          f"variant: [{{occlude: SEGMENT}}])")
    if not grades or any(g not in GRADES for g in grades):
        raise ConfigError(f"collaterals: grades must be among {sorted(GRADES)}")
    given = {} if scen.collaterals is None else scen.data["collaterals"]
    base = scen.replace(oned={"enabled": bool(oned)})
    rows, maps, affected = [], {}, None
    for g in grades:
        name = f"grade{g}"
        d = None if out is None else os.path.join(out, "runs", name)
        r = simulate(base.replace(collaterals={**given, "grade": int(g)}), transport=transport,
                     out=d, figures=d is not None)
        if not r.ok:
            raise ConfigError(f"collaterals: grade {g}: the run {r.status}: {r.message}")
        terr = r.summary["collaterals"]["territories"]
        if affected is None:          # the territories the occlusion takes flow from
            affected = [t for t, v in terr.items() if v["retained"] is not None
                        and v["retained"] < 1.0 - 0.05]
        rows.append({"grade": int(g), **{t: v["retained"] for t, v in terr.items()},
                     **{f"{t}_via": v["via_collaterals"] for t, v in terr.items()}})
        maps[g] = r.summary["collaterals"]
        if not quiet:
            stream.write(f"  grade {g}: " + ", ".join(
                f"{t} {100 * terr[t]['retained']:.0f} %" for t in affected) + "\n")
            stream.flush()
    zones = len(BORDER_ZONES)
    verdicts = {}
    for t in affected:
        kept = {row["grade"]: row[t] for row in rows}
        above = [g for g in grades if kept[g] >= ISCHAEMIC_THRESHOLD]
        first = min(above) if above else None
        verdicts[t] = {"retained": kept, "first_grade_above_threshold": first,
                       "equivalent_diameter_mm_at_first": (
                           None if first is None or first == 0
                           else equivalent_diameter_mm(first, zones))}
    doc = {"scenario": scen.name, "occluded": occluded, "oned": bool(oned),
           "transport": transport, "grades": list(grades),
           "grade_table": {g: {"anastomoses_per_zone": GRADES[g][0],
                               "diameter_mm": GRADES[g][1],
                               "equivalent_diameter_mm_two_zones":
                                   equivalent_diameter_mm(g, zones)} for g in grades},
           "ischaemic_threshold": ISCHAEMIC_THRESHOLD,
           "phan_2014_diameter_mm": PHAN_2014_DIAMETER_MM,
           "affected_territories": affected, "verdicts": verdicts, "points": rows,
           "flows_by_grade": {g: m["links"] for g, m in maps.items()}}
    if out is not None:
        write(rows, doc, out, scen.name)
    return CollateralCurve(rows, doc)


def write(rows, doc, out_dir, title):
    from cow_studies.figures import collateral_figure

    figures = write_rows_and_doc(out_dir, "collaterals", rows, doc)
    collateral_figure(rows, doc, os.path.join(figures, "collaterals.png"), title)


def add_args(p):
    p.add_argument("scenario", nargs="?", default="m1_occlusion_grade3",
                   help="a scenario with an occlusion (its collateral grade is replaced)")
    p.add_argument("--out", required=True)
    p.add_argument("--grades", type=int, nargs="+", default=sorted(GRADES))
    p.add_argument("--oned", action="store_true", help="couple the 1D segments at every grade")
    p.add_argument("--transport", choices=("inprocess", "ros"), default="inprocess")
    p.add_argument("--quiet", action="store_true")


def cmd(args):
    curve = collateral_curve(args.scenario, tuple(args.grades), out=args.out, oned=args.oned,
                             transport=args.transport, quiet=args.quiet)
    doc = curve.doc
    for t, v in doc["verdicts"].items():
        kept = ", ".join(f"{g}: {100 * k:.0f} %" for g, k in v["retained"].items())
        first = v["first_grade_above_threshold"]
        print(f"{t} retained by grade ({kept}); above the {100 * ISCHAEMIC_THRESHOLD:.0f} % "
              f"ischaemic threshold from grade {first if first is not None else '— (never)'}"
              + ("" if v["equivalent_diameter_mm_at_first"] is None else
                 f" (anastomoses as one vessel: {v['equivalent_diameter_mm_at_first']:.2f} mm; "
                 f"Phan 2014: > {PHAN_2014_DIAMETER_MM:g} mm)"))
    print(f"outputs: {os.path.abspath(args.out)}/ (collaterals.csv, collaterals.json, "
          f"figures/collaterals.png, runs/grade*/figures/collateral_status.png)")
    return 0
