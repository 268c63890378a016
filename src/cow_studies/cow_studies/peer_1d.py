"""Side by side with a peer 1D solver: the coupled 1D network of cowsim (cow_network.openbf, the
kernel of ``oned.mode: network``) and SimVascular's svOneDSolver on the same inputs — an openBF
case (the Alastruey 2007 Circle of Willis, ADAN56) written as svOneDSolver's input file.

    python -m cow_studies.peer_1d --build SRC            # patch (PATCHES) and build SRC/build
    python -m cow_studies.peer_1d --svonedsolver SRC/build/bin/OneDSolver [--case cow adan56]
        [--extrapolate] [--refine] [--cycles N] [--dt S] [--sv-dx M] [--save-every N]

``--case`` takes the vendored cases (the Circle of Willis ``cow``, ``adan56``, and the single
common carotid ``cca`` and aortic bifurcation ``ibif`` that separate a vessel with its
Windkessel and one junction from a network) or openBF case files. It writes ``peer_1d.json``
(a run of some cases keeps the others' earlier results) and ``peer_1d.md`` in ``--out``
(docs/validation.md quotes them): per case and named vessel, the cycle-mean, maximum and
minimum pressure and flow at the vessel's middle in both solvers, the largest pressure
difference over the cycle (mmHg, and as a share of the pulse pressure) and the largest flow
difference (mL/s, and as a share of the flow's range), and both solvers' wall times to the
periodic state.

What is matched (svOneDSolver's input, CGS units):

* the tube law: svOneDSolver's LINEAR material P = P_ref + EHR (√(S/S₀) − 1) with EHR =
  (4/3) E h/r₀ per segment is cowsim's √A law (cow_network.tube_law, β = 4√π E h/3) with h/r
  constant along the segment, P_ref the case's P_ext;
* friction: profile exponent γ = 2, N = −2πν(γ + 2) = −8πν, the paper's. svOneDSolver's
  linear material has no friction at all as released (its GetN returns 0; the Olufsen
  material's returns N): the first of :data:`PATCHES` gives it N;
* the convective term: svOneDSolver takes δ = 1/(γ + 1) = 1/3 (a momentum-flux coefficient
  α = 4/3), cowsim α = 1; the second patch sets δ = 0 (``--alpha-as-built`` leaves it);
* geometry: every vessel one segment of elements at most ``--sv-dx`` long (2 mm: its own
  error at 2 mm against 0.5 mm is 0.04 % of the pulse pressure in the common carotid case, but
  on the Circle of Willis 1 mm moves it by 0.3–0.7 % downstream of the aorta, docs/validation.md);
  both taper the radius linearly along a segment (svOneDSolver's LINEAR material takes its
  reference area S₁(z) = πr(z)² with r linear between the segment's end areas,
  cvOneDMaterialLinear::Getr1; only its initial state is linear in the area);
* the junctions: one static pressure and conservation of mass in both;
* the inflow table at the root (periodic), the Windkessels (svOneDSolver's RCR: R_p, C, R_d to
  0), the initial state A = A₀, Q = 0.

svOneDSolver runs a fixed number of cycles (``--cycles``) at a fixed step (``--dt``, 0.5 ms: 1 ms
is 0.7 % of the pulse pressure from 0.25 ms, 0.5 ms 0.25 %; on the Circle of Willis with 2 mm
elements 0.25 ms diverges with its stabilisation, with 1 mm it runs); its last cycle is compared, and its change from the one
before is reported. cowsim runs until its estimated distance from the periodic state is below
10⁻⁶.

svOneDSolver's own step error is of the size of the differences: its time stepping is first
order (the common carotid's differences from 0.25 ms: 0.7 % at 1 ms, 0.25 % at 0.5 ms, ratio
2.8 against 3 for first order and 5 for second). ``--extrapolate`` runs it a second time at
2Δt and also compares cowsim with the first-order (Richardson) extrapolation to Δt → 0,
P₀ ≈ 2 P(Δt) − P(2Δt), the same for Q; the peer's own change from 2Δt to Δt is reported. A run
whose directory already holds the same input file and its outputs (``wall_s`` beside them) is
reused, not run again: the peer takes 10–40 minutes a case.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.units import MMHG_PA
from cow_network.openbf import (case_path, load_case, radii, root_and_outlets, run_case,
                                thickness, windkessels, characteristic_impedance)

#: SI → CGS: m → cm, m² → cm², m³/s → mL/s, Pa → dyn/cm², Pa·s/m³ → dyn·s/cm⁵, m³/Pa → cm⁵/dyn
CM, CM2, ML, DYN = 1e2, 1e4, 1e6, 10.0
RES_CGS, CMP_CGS = 1e-5, 1e5
#: the vessels compared in each case (labels of the case files)
SITES = {
    "cow": ("1-Ascendingaorta", "6-R-commoncarotid", "12-R-int-carotidI", "14-R-vertebral",
            "22-Basilar", "24-R-MCA", "26-R-ACAA1", "28-R-PCA-P1", "20-R-PCoA", "31-ACoA"),
    "adan56": ("aortic_arch_I", "thoracic_aorta_III", "common_carotid_R",
               "internal_carotid_R", "vertebral_R", "brachial_R", "renal_R",
               "abdominal_aorta_V", "common_iliac_R", "femoral_R_II", "anterior_tibial_R"),
}


#: the changes of svOneDSolver's source that make its equations cowsim's (file, old, new)
PATCHES = (
    # the linear material's friction: GetN returned 0 (no viscous loss at all); the Olufsen
    # material's returns N = −2πν(γ + 2), as the theory documentation has it for both
    (os.path.join("Code", "Source", "cvOneDMaterialLinear.h"),
     "double GetN(double S) const{return 0.0;};",
     "double GetN(double S) const{return N;}; /* cowsim peer_1d: friction */"),
    # the convective term of a flat profile (α = 1, δ = 0), keeping the friction of γ
    (os.path.join("Code", "Source", "cvOneDMaterial.h"),
     "delta = 1.0/(1.0+profile_exponent);",
     "delta = 0.0; /* cowsim peer_1d: alpha = 1 */"),
)
#: a fix of svOneDSolver's csparse solver, applied with either patch set: every linear solve
#: leaked its triplet and compressed matrices (the Circle of Willis case grew past 19 GB in
#: six minutes)
LEAK_FIX = (os.path.join("Code", "Source", "sparse", "csparse", "csparseSolve.cxx"),
            "  int ok = cs_lusol(A,b,sparseOrdering,tol);\n",
            "  int ok = cs_lusol(A,b,sparseOrdering,tol);\n"
            "  delete[] T->p; delete[] T->i; delete[] T->x; delete T; cs_spfree(A);"
            " /* cowsim peer_1d: no leak */\n")


def patch_source(source_dir: str, alpha=True) -> list:
    """Apply :data:`PATCHES` (without the second when not ``alpha``) and :data:`LEAK_FIX` to an
    svOneDSolver source tree; the files changed (a file already patched is left as it is)."""
    done = []
    for rel, old, new in (*(PATCHES if alpha else PATCHES[:1]), LEAK_FIX):
        path = os.path.join(source_dir, rel)
        with open(path) as f:
            text = f.read()
        if new in text:                         # already patched (a patch may keep the old
            continue                            # line: the leak fix adds after it)
        if old in text:
            with open(path, "w") as f:
                f.write(text.replace(old, new))
            done.append(rel)
        else:
            raise ConfigError(f"{path}: the line to patch ({old}) is not there: another "
                              f"svOneDSolver version")
    return done


def _elements(length_m, dx):
    """An even number of elements of at most dx (the middle is a node)."""
    n = max(2, math.ceil(length_m / dx))
    return n + (n % 2)


def sv_input(case, dt, cycles, save_every, dx=1e-3, exponent=2.0) -> tuple:
    """(svOneDSolver's input file of an openBF case (module docstring), its segment number of
    each of the case's vessels)."""
    root, outlets = root_and_outlets(case)
    z_c = {i: characteristic_impedance(case, i) for i in outlets}
    wk = windkessels(case, z_c)
    order = [root] + [i for i in range(len(case.vessels)) if i != root]
    seg_id = {i: k for k, i in enumerate(order)}
    node_ids = {}
    for i in order:
        for key in ("sn", "tn"):
            node_ids.setdefault(case.vessels[i][key], len(node_ids))
    # node coordinates for svOneDSolver's geometry output only: each vessel along x
    xyz = {node_ids[case.vessels[root]["sn"]]: (0.0, 0.0, 0.0)}
    for k, i in enumerate(order):
        v = case.vessels[i]
        a, b = node_ids[v["sn"]], node_ids[v["tn"]]
        x, y, z = xyz.setdefault(a, (0.0, float(k), 0.0))
        xyz.setdefault(b, (x + float(v["L"]) * CM, y + 0.1 * k, z))
    lines = [f"MODEL {case.name}_", ""]
    lines += [f"NODE {n} {x:.6g} {y:.6g} {z:.6g}" for n, (x, y, z) in sorted(xyz.items())]
    lines.append("")
    # joints: every node with segments on both sides
    into, out = {}, {}
    for i in order:
        v = case.vessels[i]
        into.setdefault(node_ids[v["tn"]], []).append(seg_id[i])
        out.setdefault(node_ids[v["sn"]], []).append(seg_id[i])
    for n in sorted(set(into) & set(out)):
        lines += [f"JOINT J{n} {n} IN{n} OUT{n}",
                  f"JOINTINLET IN{n} {len(into[n])} {' '.join(map(str, into[n]))}",
                  f"JOINTOUTLET OUT{n} {len(out[n])} {' '.join(map(str, out[n]))}"]
    lines.append("")
    for i in order:
        v = case.vessels[i]
        rp, rd = radii(v)
        ehr = 4.0 / 3.0 * float(v["E"]) * thickness(v) / (0.5 * (rp + rd))
        lines.append(f"MATERIAL MAT{seg_id[i]} LINEAR {case.rho * 1e-3:.6g} {case.mu * 10:.6g} "
                     f"{case.p_ext * DYN:.8g} {exponent:g} {ehr * DYN:.10g}")
    lines.append("")
    for i in order:
        v = case.vessels[i]
        rp, rd = radii(v)
        bc, table = ("RCR", f"RCR{seg_id[i]}") if i in wk else ("NOBOUND", "NONE")
        lines.append(f"SEGMENT S{seg_id[i]} {seg_id[i]} {float(v['L']) * CM:.10g} "
                     f"{_elements(float(v['L']), dx)} {node_ids[v['sn']]} {node_ids[v['tn']]} "
                     f"{math.pi * rp ** 2 * CM2:.10g} {math.pi * rd ** 2 * CM2:.10g} 0.0 "
                     f"MAT{seg_id[i]} NONE 0.0 0 0 {bc} {table}")
    lines.append("")
    for i, (r1, c, r2) in wk.items():
        lines += [f"DATATABLE RCR{seg_id[i]} LIST", f"0.0 {r1 * RES_CGS:.10g}",
                  f"0.0 {c * CMP_CGS:.10g}", f"0.0 {r2 * RES_CGS:.10g}", "ENDDATATABLE"]
    lines += ["", "DATATABLE INFLOW LIST"]
    t = np.append(case.t, case.period)
    q = np.append(case.q, case.q[0])
    lines += [f"{a:.10g} {b * ML:.10g}" for a, b in zip(t, q)]
    lines += ["ENDDATATABLE", ""]
    steps = int(round(cycles * case.period / dt))
    lines += [f"SOLVEROPTIONS {dt:.10g} {save_every} {steps} 2 INFLOW FLOW 1.0e-8 1 1",
              "OUTPUT TEXT", ""]
    return "\n".join(lines), seg_id


def _reusable(out_dir, path, text, case) -> float | None:
    """The recorded wall time of an earlier run in ``out_dir`` of the same input file whose
    outputs are all there, else None."""
    try:
        with open(path) as f:
            same = f.read() == text
        with open(os.path.join(out_dir, "wall_s")) as f:
            wall = float(f.read())
    except (OSError, ValueError):
        return None
    n_seg = len(case.vessels)
    done = all(os.path.exists(os.path.join(out_dir, f"{case.name}_S{k}_{kind}.dat"))
               for k in range(n_seg) for kind in ("pressure", "flow"))
    return wall if same and done else None


def run_sv(binary, case, out_dir, dt, cycles, save_every, dx=1e-3):
    """Write the input, run svOneDSolver in ``out_dir`` (or reuse an earlier run of the same
    input there), return (its seg ids, wall s)."""
    os.makedirs(out_dir, exist_ok=True)
    text, seg_id = sv_input(case, dt, cycles, save_every, dx)
    path = os.path.join(out_dir, f"{case.name}.in")
    wall = _reusable(out_dir, path, text, case)
    if wall is not None:
        sys.stderr.write(f"[peer_1d] {out_dir}: the same input was run already; reused\n")
        return seg_id, wall
    stamp = os.path.join(out_dir, "wall_s")
    if os.path.exists(stamp):                   # written again when this run completes
        os.remove(stamp)
    with open(path, "w") as f:
        f.write(text)
    t0 = time.perf_counter()
    proc = subprocess.run([os.path.abspath(binary), os.path.basename(path)], cwd=out_dir,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    with open(os.path.join(out_dir, "svonedsolver.log"), "w") as f:
        f.write(proc.stdout)
    if proc.returncode != 0:
        tail = proc.stdout.strip().splitlines()[-1:] or ["(no output)"]
        raise ConfigError(f"svOneDSolver {binary}: exit {proc.returncode} on {path}: "
                          f"{tail[0]}")
    with open(stamp, "w") as f:
        f.write(f"{wall!r}\n")
    return seg_id, wall


def read_sv_site(out_dir, case, seg, x_frac, per_cycle, cache=None):
    """(P mmHg, Q mL/s) over svOneDSolver's last cycle at the fraction x_frac of segment
    ``seg``'s length (linear between its element nodes), at the phases i/per_cycle of the
    cycle, and the relative change of P from the cycle before.

    svOneDSolver's text output has one row per element node and one column per saved step,
    the initial state first: column k is t = k·(save interval) (cvOneDBFSolver: TotalSolution[0]
    is the initial solution, TotalSolution[q] step q·stepSize). The last cycle at phases 0 …
    (per_cycle − 1)/per_cycle is therefore the per_cycle columns before the last one; taking the
    last per_cycle columns instead put the peer one save interval early (1 ms here: on the common
    carotid alone, a difference of 0.72 % of the pulse against the peer's Δt → 0 extrapolation;
    read at the right phases, 0.03 %). ``cache``: a dict of the files already loaded (by path),
    so that a second grid's sites (``--refine``) do not parse the peer's text again."""
    def load(kind):
        path = os.path.join(out_dir, f"{case.name}_S{seg}_{kind}.dat")
        a = cache.get(path) if cache is not None else None
        if a is None:
            a = np.loadtxt(path, ndmin=2)
            if cache is not None:
                cache[path] = a
        pos = x_frac * (a.shape[0] - 1)
        k = min(int(pos), a.shape[0] - 2)
        w = pos - k
        return (1.0 - w) * a[k] + w * a[k + 1]
    p = load("pressure") / DYN / MMHG_PA
    q = load("flow")
    if p.shape[0] < 2 * per_cycle + 1:
        raise ConfigError(f"peer_1d: {out_dir}: {p.shape[0]} saved steps, fewer than two "
                          f"cycles of {per_cycle} after the initial state")
    last, before = p[-per_cycle - 1:-1], p[-2 * per_cycle - 1:-per_cycle - 1]
    change = float(np.max(np.abs(last - before)) / np.max(np.abs(last)))
    return last, q[-per_cycle - 1:-1], change


def resample(y, n):
    """A periodic waveform of len(y) samples at n phases (linear)."""
    m = len(y)
    x = np.arange(n) * m / n
    return np.interp(x, np.arange(m + 1), np.append(y, y[0]))


def _pct(a, b, scale) -> float:
    """max |a − b| as a percentage of scale."""
    return 100.0 * float(np.max(np.abs(a - b))) / scale


def _site_rows(ours, case, seg_id, runs, sites, nt, extrapolate, cache=None):
    """Per named site: cowsim's result ``ours`` against the peer's ``runs`` (at Δt, and at 2Δt
    with ``extrapolate``), the peer read at the same fraction of the segment as cowsim's middle
    node (``cache``: :func:`read_sv_site`). Returns (rows, the peer's last-cycle changes)."""
    labels = [str(v["label"]) for v in case.vessels]
    rows, changes = [], []
    for site in sites:
        if site not in labels:
            raise ConfigError(f"peer_1d: case {case.name}: no vessel {site!r}")
        i = labels.index(site)
        j = ours.segments.index(site)
        sv = []
        for run_dir, step, every in runs:
            p_sv, q_sv, change = read_sv_site(run_dir, case, seg_id[i],
                                              float(ours.mid_fraction[j]),
                                              int(round(case.period / step / every)), cache)
            if not sv:
                changes.append(change)
            sv.append((resample(p_sv, nt), resample(q_sv, nt)))
        (p_sv, q_sv) = sv[0]
        p, q = ours.mid_pressure_mmhg[j], ours.mid_flow_ml_s[j]
        pulse, span = float(np.ptp(p_sv)), float(np.ptp(q_sv))
        dp, dq = float(np.max(np.abs(p - p_sv))), float(np.max(np.abs(q - q_sv)))
        row = {"vessel": site, "P_mean": [float(p.mean()), float(p_sv.mean())],
               "P_max": [float(p.max()), float(p_sv.max())],
               "P_min": [float(p.min()), float(p_sv.min())],
               "Q_mean": [float(q.mean()), float(q_sv.mean())],
               "Q_max": [float(q.max()), float(q_sv.max())],
               "dP_max_mmHg": dp, "dP_pct_pulse": 100.0 * dp / pulse,
               "dQ_max_ml_s": dq, "dQ_pct_range": 100.0 * dq / span}
        if extrapolate:
            (p2, q2) = sv[1]
            row.update({"sv_step_dP_pct_pulse": _pct(p_sv, p2, pulse),
                        "sv_step_dQ_pct_range": _pct(q_sv, q2, span),
                        "dP_pct_pulse_extrapolated": _pct(p, 2.0 * p_sv - p2, pulse),
                        "dQ_pct_range_extrapolated": _pct(q, 2.0 * q_sv - q2, span)})
        rows.append(row)
    return rows, changes


def compare(name, binary, out_dir, dt=5e-4, cycles=12, save_every=2, dx=1e-3, sv_dx=2e-3,
            nt=1000, progress=None, extrapolate=False, refine=False):
    """Run one case in both solvers (svOneDSolver again at 2Δt with ``extrapolate``, cowsim
    again at Δx/2 with ``refine``: its differences in the ``refined_`` columns, the peer read
    at the refined grid's middle nodes); the rows of the table (module docstring)."""
    path = name if name.endswith((".yaml", ".yml")) else case_path(name)
    case = load_case(path)
    name = name if path != name else case.name
    t0 = time.perf_counter()
    ours = run_case(path, nt=nt, dx_max=dx, progress=progress)
    ours_wall = time.perf_counter() - t0
    runs = [(os.path.join(out_dir, name), dt, save_every)]
    if extrapolate:                   # twice the step; the same output interval (even save_every)
        runs.append((os.path.join(out_dir, f"{name}_2dt"), 2.0 * dt, max(1, save_every // 2)))
    walls = []
    for run_dir, step, every in runs:
        seg_id, wall = run_sv(binary, case, run_dir, step, cycles, every, sv_dx)
        walls.append(wall)
    labels = [str(v["label"]) for v in case.vessels]
    sites = SITES.get(name, labels[:5])
    cache = {}                                   # the peer's files, parsed once
    rows, changes = _site_rows(ours, case, seg_id, runs, sites, nt, extrapolate, cache)
    out = {"case": name, "cells": ours.cells, "cowsim_cycles": ours.cycles,
           "cowsim_wall_s": ours_wall, "cowsim_kernel_s": ours.wall_s,
           "svonedsolver_cycles": cycles, "svonedsolver_wall_s": walls[0],
           "svonedsolver_dt_s": dt, "svonedsolver_dx_m": sv_dx,
           "svonedsolver_last_change": max(changes),
           "svonedsolver_2dt_wall_s": walls[1] if extrapolate else None,
           "speedup": walls[0] / ours_wall, "rows": rows}
    if refine:
        t0 = time.perf_counter()
        fine = run_case(path, nt=nt, dx_max=0.5 * dx, progress=progress)
        out.update({"refined_cells": fine.cells, "refined_cowsim_wall_s":
                    time.perf_counter() - t0})
        for row, other in zip(rows, _site_rows(fine, case, seg_id, runs, sites, nt,
                                               extrapolate, cache)[0]):
            row.update({REFINED + k: other[k] for k in _DIFFS if k in other})
    return out


#: the prefix of the columns of cowsim at Δx/2 (``--refine``)
REFINED = "refined_"


#: the columns of an extrapolated comparison (``--extrapolate``)
_EXTRA = ("sv_step_dP_pct_pulse", "sv_step_dQ_pct_range", "dP_pct_pulse_extrapolated",
          "dQ_pct_range_extrapolated")
_EXTRA_HEAD = (" svOneDSolver Δt vs 2Δt: ΔP | ΔQ | against its Δt → 0 extrapolation: ΔP | "
               "ΔQ |")
#: the differences of a row that cowsim at Δx/2 (``--refine``) has too, under REFINED + name,
#: and their heads
_DIFFS = {"dP_pct_pulse": " cowsim Δx/2: ΔP |", "dQ_pct_range": " ΔQ |",
          "dP_pct_pulse_extrapolated": " against the Δt → 0 extrapolation: ΔP |",
          "dQ_pct_range_extrapolated": " ΔQ |"}
_REFINED_HEAD = {REFINED + k: head for k, head in _DIFFS.items()}
_REFINED = tuple(_REFINED_HEAD)


def table(results, alpha) -> str:
    """peer_1d.md: one table per case."""
    out = ["# cowsim's coupled 1D network beside svOneDSolver", "",
           f"svOneDSolver with friction −8πν (patched), momentum-flux coefficient α = {alpha}; "
           "cowsim α = 1. Pressures mmHg, flows mL/s, at each vessel's middle; "
           "'cowsim / svOneDSolver'.", ""]
    for r in results:
        first = r["rows"][0] if r["rows"] else {}
        extra = _EXTRA[0] in first
        fine = [k for k in _REFINED if k in first]
        out += [f"## {r['case']}: {r['cells']} cells; cowsim {r['cowsim_cycles']} cycles in "
                f"{r['cowsim_wall_s']:.1f} s, svOneDSolver {r['svonedsolver_cycles']} cycles "
                + (f"(elements ≤ {1e3 * r['svonedsolver_dx_m']:g} mm, "
                   if "svonedsolver_dx_m" in r else "(")      # not recorded before 12-25
                + f"dt {r['svonedsolver_dt_s']:g} s, last-cycle change "
                f"{r['svonedsolver_last_change']:.1e}) in {r['svonedsolver_wall_s']:.0f} s: "
                f"{r['speedup']:.0f}× ", ""]
        if fine:
            out += [f"cowsim at Δx/2 ({r['refined_cells']} cells, "
                    f"{r['refined_cowsim_wall_s']:.1f} s): its differences in the last "
                    f"columns, the peer read at that grid's middle nodes.", ""]
        out += ["| vessel | P mean | P max | P min | Q mean | Q max | max ΔP (% of pulse) | "
                "max ΔQ (% of range) |" + (_EXTRA_HEAD if extra else "")
                + "".join(_REFINED_HEAD[k] for k in fine),
                "|---|---|---|---|---|---|---|---|" + ("---|" * 4 if extra else "")
                + "---|" * len(fine)]
        for row in r["rows"]:
            pair = lambda k: f"{row[k][0]:.2f} / {row[k][1]:.2f}"  # noqa: E731
            out.append(f"| {row['vessel']} | {pair('P_mean')} | {pair('P_max')} | "
                       f"{pair('P_min')} | {pair('Q_mean')} | {pair('Q_max')} | "
                       f"{row['dP_max_mmHg']:.2f} ({row['dP_pct_pulse']:.1f} %) | "
                       f"{row['dQ_max_ml_s']:.2f} ({row['dQ_pct_range']:.1f} %) |"
                       + ("".join(f" {row[k]:.2f} % |" for k in _EXTRA) if extra else "")
                       + "".join(f" {row[k]:.2f} % |" for k in fine))
        out.append("")
    return "\n".join(out)


def merged(path, results, alpha) -> list:
    """``results`` after the earlier ones in ``path`` (peer_1d.json) of the cases not run
    this time, when that file compared with the same α (a run of one case keeps the others'
    record; each result carries the machine and date it was measured on)."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError):
        return results
    if doc.get("svonedsolver_alpha") != alpha:
        return results
    run = {r["case"] for r in results}
    kept = []
    for r in doc.get("results", []):
        if r.get("case") not in run:
            r.setdefault("measured", doc.get("measured"))
            kept.append(r)
    return kept + results


def build(source_dir, alpha=True, sparse="csparse") -> str:
    """Patch an svOneDSolver source tree (:func:`patch_source`) and build it with cmake into
    SRC/build with its ``sparse`` solver (csparse: ADAN56 ran 3× faster than with the default
    skyline, the same numbers); the binary's path."""
    patch_source(source_dir, alpha)
    out = os.path.join(source_dir, "build")
    for cmd in (["cmake", "-S", source_dir, "-B", out, "-DCMAKE_BUILD_TYPE=Release",
                 f"-DsparseSolverType={sparse}"],
                ["cmake", "--build", out, "-j", str(os.cpu_count() or 1)]):
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if proc.returncode != 0:
            raise ConfigError(f"{' '.join(cmd)}: exit {proc.returncode}: "
                              f"{(proc.stdout.strip().splitlines() or ['?'])[-1]}")
    return os.path.join(out, "bin", "OneDSolver")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m cow_studies.peer_1d",
                                 description="cowsim's coupled 1D network beside svOneDSolver")
    ap.add_argument("--build", metavar="SRC", help="patch and build an svOneDSolver source tree")
    ap.add_argument("--svonedsolver", metavar="BIN", help="svOneDSolver's OneDSolver binary")
    ap.add_argument("--alpha-as-built", action="store_true",
                    help="--build: leave svOneDSolver's α = 4/3; run: the binary has it")
    ap.add_argument("--sparse", default="csparse", choices=("skyline", "superlu", "csparse"),
                    help="--build: svOneDSolver's sparse solver")
    ap.add_argument("--case", nargs="+", default=["cow", "adan56"],
                    help="vendored cases (cow, adan56, cca, ibif) or openBF case files (.yaml)")
    ap.add_argument("--out", default="benchmarks/results/peer_1d")
    ap.add_argument("--dt", type=float, default=5e-4, help="svOneDSolver's time step, s")
    ap.add_argument("--sv-dx", type=float, default=2e-3, help="svOneDSolver's element, m")
    ap.add_argument("--cycles", type=int, default=12, help="svOneDSolver's cycles")
    ap.add_argument("--save-every", type=int, default=2,
                    help="svOneDSolver writes every this many steps (even with --extrapolate: "
                         "its 2 dt run writes every half as many, at the same times)")
    ap.add_argument("--extrapolate", action="store_true",
                    help="run svOneDSolver at 2 dt too and compare with its dt → 0 "
                         "extrapolation (first order)")
    ap.add_argument("--refine", action="store_true",
                    help="run cowsim at Δx/2 too and compare it with the same peer runs")
    a = ap.parse_args(argv)
    if a.save_every < 1 or (a.extrapolate and a.save_every % 2):
        sys.stderr.write(f"cow: error: --save-every {a.save_every}: must be a positive "
                         f"integer, even with --extrapolate\n")
        return 2
    try:
        if a.build:
            print(build(a.build, not a.alpha_as_built, a.sparse))
            return 0
        if not a.svonedsolver or not os.access(a.svonedsolver, os.X_OK):
            raise ConfigError(f"--svonedsolver {a.svonedsolver}: not an executable (build one "
                              f"with --build SRC)")
        results = []
        for name in a.case:
            sys.stderr.write(f"[peer_1d] {name} …\n")
            results.append(compare(name, a.svonedsolver, a.out, a.dt, a.cycles,
                                   save_every=a.save_every, sv_dx=a.sv_dx, extrapolate=a.extrapolate,
                                   refine=a.refine))
    except ConfigError as exc:
        sys.stderr.write(f"cow: error: {exc}\n")
        return 2
    os.makedirs(a.out, exist_ok=True)
    alpha = "4/3 (as built)" if a.alpha_as_built else "1 (patched)"
    from cow_studies.bench import machine
    stamp = machine()
    for r in results:
        r["measured"] = stamp
    results = merged(os.path.join(a.out, "peer_1d.json"), results, alpha)
    with open(os.path.join(a.out, "peer_1d.json"), "w") as f:
        json.dump({"svonedsolver_alpha": alpha, "measured": stamp, "results": results}, f,
                  indent=1)
    text = table(results, alpha)
    with open(os.path.join(a.out, "peer_1d.md"), "w") as f:
        f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
