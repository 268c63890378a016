"""`cow bench --out DIR`: benchmarks of the models and the whole system, measured side by side
in one invocation, medians of repeated runs, with the machine described. Results go to
DIR/*.json and DIR/README.md (the committed copy lives in benchmarks/results/)."""
from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np


def machine() -> dict:
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "cores": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numba
    import numpy
    info.update(numpy=numpy.__version__, numba=numba.__version__,
                date=time.strftime("%Y-%m-%d %H:%M:%S %Z"))
    return info


def _median(fn, repeats):
    vals = [fn() for _ in range(repeats)]
    return statistics.median(vals), vals


# ---------------------------------------------------------------------------- heart (issue 3)
def bench_heart(repeats=5, cycles=20):
    from cow_heart.closed_loop import ClosedLoopHeart
    from cow_heart.parameters import heart_parameters

    h = ClosedLoopHeart(heart_parameters(), 1.0, 100)
    q = np.full(100, 8.0)
    h.run_cycle(q)                                   # compile / warm up

    def once():
        t0 = time.perf_counter()
        for _ in range(cycles):
            h.run_cycle(q)
        return (time.perf_counter() - t0) / cycles

    med, vals = _median(once, repeats)
    return {"wall_s_per_cycle": med, "repeats_s_per_cycle": vals, "steps_per_cycle": h.nsteps,
            "cycles_per_repeat": cycles}


# ---------------------------------------------------------------------------- 1D (issue 9)
def _coupled_setup(net, period=1.0):
    from cow_cam.territories import outlet_beds
    from cow_heart.prescribed import PrescribedHeart
    from cow_network.coupling import OneDCoupling
    from cow_network.model import BedLaw, NetworkModel

    model = NetworkModel(net)
    b = outlet_beds([k.territory for k in net.sinks],
                    [net.terminal_segment(k.node).radius for k in net.sinks])
    law = BedLaw.fixed(b.P_v, b.R_bed0)
    p = PrescribedHeart(None, period, 100).p_ao
    mean = model.solve_mean(float(p.mean()), law)
    cyc = model.solve_cycle(p, law, mean)
    return model, cyc.pressure, OneDCoupling(model, {"gamma": 0.5})


def bench_oned_default(repeats=3):
    import numba

    from cow_network.build import default_network_path
    from cow_network.loader import load_network

    net = load_network(default_network_path())
    out = {}
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        model, pressure, coupling = _coupled_setup(net)
        coupling.run_cycle(model, pressure, 1.0)     # warm up (compile, initial transient)
        walls, cs = [], 0
        for _ in range(repeats):
            res = coupling.run_cycle(model, pressure, 1.0)
            walls.append(res.wall_s)
            cs = res.cell_steps
        w = statistics.median(walls)
        out[f"{threads}_core"] = {"wall_s_per_cycle": w, "simulated_s_per_wall_s": 1.0 / w,
                                  "cell_steps_per_cycle": cs, "cell_steps_per_s": cs / w,
                                  "repeats_s": walls}
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    out["cells"] = coupling.solver.total_cells
    out["segments"] = coupling.solver.n_seg
    out["dx_max_mm"] = 1.0
    return out


def _scaling_fit(rows):
    """Growth exponents of wall time per simulated second against cells (all sizes, the three
    largest) and against cell-steps; ns per cell-step and cells per segment per row; and the
    least-squares split of a cell-step's cost, ns = per cell + (per segment step)/(cells per
    segment). With the repeats recorded, also the exponent of the fastest repeat of each size
    (on a shared VM a slow spell only adds time: the fastest repeat is the cost of the code)."""
    x = np.log([r["cells"] for r in rows])
    y = np.log([r["wall_s_per_simulated_s"] for r in rows])
    fastest = {}
    if all("repeats_wall_s" in r for r in rows):
        yf = np.log([r["wall_s_per_simulated_s"] * min(r["repeats_wall_s"])
                     / statistics.median(r["repeats_wall_s"]) for r in rows])
        fastest = {"growth_exponent_fastest_repeat": float(np.polyfit(x, yf, 1)[0])}
    for r in rows:
        r["cells_per_segment"] = r["cells"] / r["segments"]
        r["ns_per_cell_step"] = 1e9 * r["wall_s_per_simulated_s"] / r["cell_steps_per_simulated_s"]
    xw = np.log([r["cell_steps_per_simulated_s"] for r in rows])
    big = slice(-3, None) if len(rows) >= 3 else slice(None)
    per_segment, per_cell = np.polyfit([1.0 / r["cells_per_segment"] for r in rows],
                                       [r["ns_per_cell_step"] for r in rows], 1)
    return {"rows": rows, "growth_exponent": float(np.polyfit(x, y, 1)[0]),
            "growth_exponent_largest3": float(np.polyfit(x[big], y[big], 1)[0]),
            "growth_exponent_vs_cell_steps": float(np.polyfit(xw, y, 1)[0]),
            "ns_per_segment_step_fixed": float(per_segment),
            "ns_per_cell_step_interior": float(per_cell), **fastest}


def bench_oned_scaling(outlets=(10, 100, 1000, 10000, 40000), period=0.05, repeats=5,
                       min_wall=0.5):
    """Cost per simulated second vs cells on generated networks (segments ≥ 10 mm), on one
    core (the algorithm's scaling: the goal is judged here) and on all cores (small networks
    leave the second core partly idle, which flattens that curve). The repeats are interleaved
    over the sizes (a slow spell of the machine hits every size, not one), median per size;
    each repeat of a size runs whole cycles for at least ``min_wall`` seconds (a small network's
    cycle takes milliseconds: one cycle alone after a large network's would time its cold
    start)."""
    import math

    import numba

    from cow_network.generate import generate_network

    out = {"simulated_window_s": period, "repeats": repeats}
    setups = []
    for n in outlets:
        model, pressure, coupling = _coupled_setup(generate_network(n, 1, min_length_mm=10.0),
                                                   period)
        setups.append((n, model, pressure, coupling))
    for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        numba.set_num_threads(threads)
        cycles = {}
        for n, model, pressure, coupling in setups:          # warm (compile, transient)
            w = coupling.run_cycle(model, pressure, period).wall_s
            cycles[n] = max(1, math.ceil(min_wall / max(w, 1e-6)))
        walls = {n: [] for n in outlets}
        cell_steps = {}
        for _ in range(repeats):
            for n, model, pressure, coupling in setups:
                runs = [coupling.run_cycle(model, pressure, period) for _ in range(cycles[n])]
                walls[n].append(sum(r.wall_s for r in runs) / len(runs))
                cell_steps[n] = runs[-1].cell_steps
        rows = [{"outlets": n, "cells": coupling.solver.total_cells,
                 "segments": coupling.solver.n_seg,
                 "wall_s_per_simulated_s": statistics.median(walls[n]) / period,
                 "repeats_wall_s": walls[n], "cycles_per_repeat": cycles[n],
                 "cell_steps_per_simulated_s": cell_steps[n] / period}
                for n, _, _, coupling in setups]
        out[f"{threads}_core"] = _scaling_fit(rows)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    out["note"] = ("generated networks with tree segments >= 10 mm (Δx = 1 mm); the time "
                   "steps per cell stay about constant, the cost per cell-step grows as the "
                   "mean cells per segment falls toward the 10-cell minimum: each segment's "
                   "two end nodes (characteristic trace + tube-law inversion) cost a fixed "
                   "amount per step, the sweep over a group's nodes a fixed amount per cell")
    return out


def _network_setup(net, period, nt=100, dx_mm=1.0):
    """A coupled network (oned.mode network, Δx ≤ dx_mm) at rest at 90 mmHg with the root at a
    prescribed P_ao(t) and every outlet a Windkessel (R₁ its Z₀, C 0.01 mL/mmHg, R₂ the rest of
    its bed): (network, a function running one period)."""
    from cow_cam.territories import outlet_beds
    from cow_heart.prescribed import PrescribedHeart
    from cow_network.model import NetworkModel
    from cow_network.oned_network import OneDNetwork
    from cow_network.options import oned_options

    nw = OneDNetwork(NetworkModel(net, []), oned_options({"mode": "network",
                                                           "dx_max_mm": dx_mm}))
    b = outlet_beds([k.territory for k in net.sinks],
                    [net.terminal_segment(k.node).radius for k in net.sinks])
    p = PrescribedHeart(None, 1.0, nt).p_ao
    nw.at_rest(90.0)
    c = np.full(len(net.sinks), 0.01)
    r2 = np.maximum(b.R_bed0 - nw.z_c, 0.1 * b.R_bed0)
    return nw, lambda: nw.run_cycle(period, p, nw.z_c, c, r2, b.P_v)


def bench_network(repeats=3, outlets=(10, 100, 1000, 10000, 40000), period=0.05,
                  pairs=9):
    """The coupled 1D network (``oned.mode: network``, issue 30) on one core: the default
    network at Δx ≤ 1 mm against the per-segment mode in the same run (wall time per simulated
    cycle, ``pairs`` interleaved repeats: this VM's speed drifts by tens of per cent within
    minutes, so the ratio is the median of the pairs' ratios); the full baseline's network
    cycles per outer iteration (warm started); cost growth with cells on generated networks
    (segments ≥ 10 mm, ``period`` windows)."""
    import numba

    from cow_coordinator.api import simulate
    from cow_network import network_coupling
    from cow_network.build import default_network_path
    from cow_network.generate import generate_network
    from cow_network.loader import load_network

    numba.set_num_threads(1)
    net = load_network(default_network_path())
    nw, network_cycle = _network_setup(net, 1.0)
    model, pressure, coupling = _coupled_setup(net)
    network_cycle(), coupling.run_cycle(model, pressure, 1.0)     # compile, transient
    w_net, w_seg = [], []
    for _ in range(pairs):
        cyc = network_cycle()
        w_net.append(cyc.wall_s)
        w_seg.append(coupling.run_cycle(model, pressure, 1.0).wall_s)
    out = {"default": {
        "cells_network": nw.total_cells, "cells_segments": coupling.solver.total_cells,
        "segments_1d_network": len(nw.seg_1d), "segments_1d_segments": coupling.solver.n_seg,
        "network_wall_s_per_cycle": statistics.median(w_net),
        "segments_wall_s_per_cycle": statistics.median(w_seg),
        "network_simulated_s_per_wall_s": 1.0 / statistics.median(w_net),
        "ratio_network_to_segments": statistics.median([a / b for a, b in zip(w_net, w_seg)]),
        "ratio_of_medians": statistics.median(w_net) / statistics.median(w_seg),
        "network_steps_per_cycle": cyc.steps, "repeats_network_s": w_net,
        "repeats_segments_s": w_seg, "dx_max_mm": 1.0}}
    # cycles per outer iteration of the full model (heart, CAM, 1D network), warm started
    counts = []
    couple = network_coupling.NetworkCoupling.couple

    def counting(self, *a, **k):
        res = couple(self, *a, **k)
        counts.append(res.cycles)
        return res
    network_coupling.NetworkCoupling.couple = counting
    try:
        res = simulate("baseline", oned={"mode": "network"}, inversion={"enabled": False})
    finally:
        network_coupling.NetworkCoupling.couple = couple
    out["baseline"] = {"status": res.status, "outer_iterations":
                       res.summary["outer_iterations"], "cycles_per_outer_iteration": counts,
                       "cycles_after_the_first": max(counts[1:]) if len(counts) > 1 else None,
                       "timing_s": res.summary["timing_s"]}
    # growth with cells
    setups = [(n, *_network_setup(generate_network(n, 1, min_length_mm=10.0), period))
              for n in outlets]
    for _, _, run in setups:
        run()
    walls = {n: [] for n in outlets}
    steps = {}
    for _ in range(repeats):
        for n, _, run in setups:
            c = run()
            walls[n].append(c.wall_s)
            steps[n] = c.cell_steps
    rows = [{"outlets": n, "cells": w.total_cells, "segments": len(w.seg_1d),
             "wall_s_per_simulated_s": statistics.median(walls[n]) / period,
             "repeats_wall_s": walls[n], "cell_steps_per_simulated_s": steps[n] / period}
            for n, w, _ in setups]
    out["scaling_1_core"] = _scaling_fit(rows)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def bench_boileau():
    """The two vendored Boileau 2015 cases run to their periodic state (estimated distance
    < 10⁻⁶); timed warm: the kernels are loaded (compiled on a first install) by an untimed
    run of each case first."""
    from cow_network.openbf import case_path, run_case

    out = {}
    for case in ("cca", "ibif"):
        path = case_path(case)
        run_case(path, max_cycles=2)                  # load the compiled kernels, untimed
        t0 = time.perf_counter()
        res = run_case(path)
        out[case] = {"cycles_to_periodic": res.cycles, "periodic_change": res.periodic_change,
                     "periodic_error": res.periodic_error, "mass_error": res.mass_error,
                     "junction_balance": res.junction_balance,
                     "wall_s": time.perf_counter() - t0, "midpoint": res.table()}
    return out


# ---------------------------------------------------------------------------- inversion (4)
def zerod_run(net):
    """A network's baseline flows from the 0D model: the in-process loop with the shipped
    aortic waveform, fixed beds (the baseline anatomy is CAM's set-point), no 1D, no
    inversion. Returns the cowsim Result."""
    from cow_coordinator.api import simulate
    from cow_coordinator.scenario import Scenario
    from cow_network.loader import to_document

    scen = Scenario(name=net.name).replace(network=to_document(net),
                                            heart={"mode": "prescribed"},
                                            oned={"enabled": False},
                                            inversion={"enabled": False})
    return simulate(scen).raise_for_status()


def _inversion_system(net):
    from cow_inversion.paths import enumerate_paths
    from cow_inversion.system import build_system

    rec = zerod_run(net).record
    q = rec.mean_flow
    t0 = time.perf_counter()
    paths = enumerate_paths(rec.topology, q, max_paths=10 ** 7)
    t_enum = time.perf_counter() - t0
    system = build_system(paths, rec.topology, q, rec.segment_resistance, rec.outlet_flow)
    return paths, system, t_enum


def bench_inversion(members=500, rebuild_members=50, sizes=(100, 1000, 10000), repeats=5):
    from cow_inversion.ensemble import pool, run_ensemble
    from cow_inversion.options import EnsembleOptions
    from cow_inversion.solve import PathFlowProblem
    from cow_network.build import default_network_path
    from cow_network.generate import generate_network
    from cow_network.loader import load_network

    from cow_inversion.solve import warm_up

    warm_up()               # cvxpy's import and first use: a once-per-process cost, not this
    paths, system, t_enum = _inversion_system(load_network(default_network_path()))
    t0 = time.perf_counter()
    prob = PathFlowProblem(system)
    res = prob.solve()
    t_first = time.perf_counter() - t0
    out = {"default": {"paths": paths.n_paths, "enumeration_s": t_enum,
                       "build_and_first_solve_s": t_first, "residual_rel": res.residual_rel}}
    spec = EnsembleOptions(members)
    run_ensemble(system, EnsembleOptions(4), workers=2)          # spawn the pool (warm)
    times = {"dpp": [], "rebuild": [], "const": [], "par": []}
    # interleaved, so a slow spell of this VM hits all of them; the serial DPP run sits between
    # its two comparisons, and each speed-up is the median of the ratios within a repeat
    for _ in range(repeats):
        times["rebuild"].append(run_ensemble(system, EnsembleOptions(rebuild_members),
                                             rebuild="parametric")[1] / rebuild_members)
        times["dpp"].append(run_ensemble(system, spec, workers=1)[1] / members)
        times["par"].append(run_ensemble(system, spec, workers=2)[1] / members)
        times["const"].append(run_ensemble(system, EnsembleOptions(rebuild_members),
                                           rebuild="constant")[1] / rebuild_members)

    def paired(num, den):
        return statistics.median(x / y for x, y in zip(times[num], times[den]))

    per_dpp, per_rebuild, per_const, per_par = (statistics.median(times[k]) for k in
                                                ("dpp", "rebuild", "const", "par"))
    out["ensemble"] = {"members": members, "repeats": repeats,
                       "serial_dpp_s": per_dpp * members,
                       "per_member_dpp_ms": 1e3 * per_dpp,
                       "per_member_rebuild_ms": 1e3 * per_rebuild,
                       "rebuild_members_measured": rebuild_members,
                       "dpp_speedup_vs_rebuild": paired("rebuild", "dpp"),
                       "dpp_speedup_vs_rebuild_of_medians": per_rebuild / per_dpp,
                       "per_member_rebuild_constant_ms": 1e3 * per_const,
                       "dpp_speedup_vs_rebuild_constant": paired("const", "dpp"),
                       "two_process_s": per_par * members,
                       "two_process_speedup": paired("dpp", "par"),
                       "two_process_speedup_of_medians": per_dpp / per_par,
                       "repeats_s_per_member": times}
    pool(2).shutdown()
    rows = []
    for n in sizes:
        paths, system, t_enum = _inversion_system(generate_network(n, 1))
        t0 = time.perf_counter()
        r = PathFlowProblem(system).solve()
        rows.append({"outlets": n, "paths": paths.n_paths, "enumeration_s": t_enum,
                     "build_and_solve_s": time.perf_counter() - t0,
                     "residual_rel": r.residual_rel})
    out["scaling"] = rows
    return out


# ---------------------------------------------------------------------------- system (6)
COW = os.path.join(os.path.dirname(sys.executable), "cow")


def _cow(*args):
    t0 = time.perf_counter()
    proc = subprocess.run([COW, *args], capture_output=True, text=True)
    if proc.returncode not in (0, 3):
        raise RuntimeError(f"cow {' '.join(args)}: {proc.stderr.strip()[-300:]}")
    return time.perf_counter() - t0


def _write_scenario(path, base, name, **overrides):
    """A scenario file: ``base`` (a name or path) with ``overrides``, every option written."""
    import yaml

    from cow_coordinator.scenario import load_scenario

    scen = load_scenario(base, **overrides)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        yaml.safe_dump({"name": name, **scen.data}, f, sort_keys=False)
    return path


def bench_transports(out_dir, repeats=5):
    """The baseline over the three transports in one bench run — in-process, `cow run
    --single-process` and `cow run` (every node in its own process) — interleaved, with the
    physics of each compared bit for bit; and the 0D-only in-process run (CAM on, 1D off).
    In-process times are of `cowsim.simulate` in this process after one warm-up run (the
    compiled kernels loaded, cvxpy imported); `cow run` times are whole commands."""
    from cow_coordinator.api import simulate

    keys = ("vessels", "zarrinkoob", "communicating", "territories", "attribution", "J")
    runs = os.path.join(out_dir, "runs")
    simulate("baseline")                                   # warm-up: kernels, cvxpy
    simulate("baseline", oned={"enabled": False})
    wall = {"inprocess": [], "single_process": [], "processes": [], "zerod_inprocess": []}
    same = True
    for k in range(repeats):
        t0 = time.perf_counter()
        ref = simulate("baseline").summary
        wall["inprocess"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        simulate("baseline", oned={"enabled": False}).raise_for_status()
        wall["zerod_inprocess"].append(time.perf_counter() - t0)
        for mode, extra in (("single_process", ("--single-process",)), ("processes", ())):
            d = os.path.join(runs, f"transport-{mode}-{k}")
            wall[mode].append(_cow("run", "baseline", "--out", d, "--quiet", *extra))
            with open(os.path.join(d, "summary.json")) as f:
                other = json.load(f)
            same &= all(ref.get(key) == other.get(key) for key in keys)
    med = {m: statistics.median(v) for m, v in wall.items()}
    return {"repeats": repeats, "wall_s": wall, "wall_s_median": med,
            "inprocess_vs_processes": med["inprocess"] / med["processes"],
            "identical_numbers": bool(same)}


def bench_system(out_dir, repeats=3, scenarios=("baseline", "fetal_pca", "hypoplastic_a1",
                                                "baseline_nocam", "fetal_pca_nocam",
                                                "hypoplastic_a1_nocam")):
    runs = os.path.join(out_dir, "runs")
    rows = {}
    for name in scenarios:
        walls, splits = [], []
        for k in range(repeats):
            d = os.path.join(runs, f"{name}-{k}")
            walls.append(_cow("run", name, "--out", d, "--quiet"))
            with open(os.path.join(d, "summary.json")) as f:
                splits.append(json.load(f)["timing_s"])
        med = {key: statistics.median(s[key] for s in splits) for key in splits[0]}
        rows[name] = {"wall_s_median": statistics.median(walls), "wall_s": walls,
                      "timing_s_median": med}
    # all processes vs one process, same scenario, interleaved repeats: the baseline as it
    # ships, and the baseline with the 500-member ensemble of the paper (a longer run, which
    # shows how much of the difference is the fixed start-up of the node processes)
    ens = _write_scenario(os.path.join(runs, "baseline_ensemble500.yaml"), "baseline",
                          name="baseline_ensemble500",
                          inversion={"ensemble": {"members": 500}})
    comparisons = {}
    for label, scen in (("baseline", "baseline"), ("baseline_ensemble500", ens)):
        multi, single, same = [], [], True
        for k in range(repeats):
            dm, ds = os.path.join(runs, f"{label}-mp-{k}"), os.path.join(runs, f"{label}-sp-{k}")
            multi.append(_cow("run", scen, "--out", dm, "--quiet"))
            single.append(_cow("run", scen, "--out", ds, "--quiet", "--single-process"))
            with open(os.path.join(dm, "summary.json")) as f1, \
                    open(os.path.join(ds, "summary.json")) as f2:
                a, b = json.load(f1), json.load(f2)
            same &= all(a.get(key) == b.get(key) for key in
                        ("vessels", "zarrinkoob", "communicating", "J", "attribution"))
        comparisons[label] = {"multi_s": multi, "single_s": single,
                              "ratio_median": statistics.median(multi) /
                              statistics.median(single),
                              "difference_s": statistics.median(multi) -
                              statistics.median(single),
                              "identical_numbers": bool(same)}
    return {"scenarios": rows, "processes_vs_single": comparisons}


# ---------------------------------------------------------------------------- replay (issue 5)
def bench_replay(out_dir, repeats=5):
    """`cow bag play` of a baseline run's MCAP at the recorded rate while `cow bag record`
    listens on the same (reserved) domain: timing error p50 / p99 (publish time − due time),
    the player's own p99 (from the end of the last scheduler stall; goal < 5 ms), the stalls,
    and the messages the recorder lost (goal 0)."""
    import io
    import signal

    from domain_coordinator import domain_id

    from cow_bag import bagtools
    from cow_bag.mcap_io import bag_info

    src = os.path.join(out_dir, "runs", "replay-source")
    _cow("run", "baseline", "--out", src, "--quiet")
    mcap = os.path.join(src, "run.mcap")
    original = {t: c.count for t, c in bag_info(mcap).channels.items()}
    rows = []
    with domain_id() as did:
        for k in range(repeats):
            out = os.path.join(out_dir, "runs", f"replay-{k}.mcap")
            rec = subprocess.Popen([COW, "bag", "record", "--out", out, "--domain", str(did)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(2.0)
            timing = bagtools.play(mcap, domain=did, rate=1.0, stream=io.StringIO())
            time.sleep(1.0)
            rec.send_signal(signal.SIGINT)
            rec.wait(timeout=30)
            got = {t: c.count for t, c in bag_info(out).channels.items()}
            e, o = np.array(timing.error) * 1e3, np.array(timing.own) * 1e3
            rows.append({"messages": timing.size, "p50_ms": float(np.percentile(e, 50)),
                         "p99_ms": float(np.percentile(e, 99)),
                         "own_p99_ms": float(np.percentile(o, 99)),
                         "stalls": len(timing.stalls),
                         "longest_stall_ms": 1e3 * max(timing.stalls, default=0.0),
                         "slow_publishes": len(timing.slow_publishes),
                         "lost": sum(max(n - got.get(t, 0), 0) for t, n in original.items())})
    med = {key: statistics.median(r[key] for r in rows)
           for key in ("p50_ms", "p99_ms", "own_p99_ms", "stalls", "longest_stall_ms")}
    return {"rows": rows, "median": med, "lost": sum(r["lost"] for r in rows),
            "messages": rows[0]["messages"]}


# ---------------------------------------------------------------------------- report
# ---------------------------------------------------------------------------- cohorts (issue 17)
COHORT_MODELS = {"0d_cam": {"oned": {"enabled": False}, "inversion": {"enabled": False},
                            "heart": {"mode": "prescribed"}},
                 "full": {}}


def _noop(x):
    return x


def _plain_init(task, sample):
    """A plain worker process (no Dask): the cohort worker's warm-up and one subject."""
    from cow_studies.cohort.run import warm_worker
    from cow_studies.cohort.subject import run_subject

    warm_worker()
    run_subject(task, sample)


def _plain_subjects(task, samples):
    from cow_studies.cohort.subject import run_subject
    return [run_subject(task, s)[1] for s in samples]


def _plain_processes_rate(task, samples, batch, processes=2):
    """Subjects per second of ``processes`` plain Python processes (spawned, one numba thread
    each, warm) running the cohort's subjects in batches: what the machine's cores give
    without Dask, the ceiling of a cluster of that many workers."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    env = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        with ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn"),
                                 initializer=_plain_init, initargs=(task, samples[0])) as ex:
            list(ex.map(_noop, range(processes)))          # every process started and warm
            chunks = [samples[k:k + batch] for k in range(0, len(samples), batch)]
            t0 = time.perf_counter()
            list(ex.map(_plain_subjects, [task] * len(chunks), chunks))
            return len(samples) / (time.perf_counter() - t0)
    finally:
        if env is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = env


def _serial_s_per_subject(task, samples):
    """The mean wall time of the subjects run one after another in this process, warm, on
    one numba thread (a worker's setting)."""
    import numba

    from cow_studies.cohort.subject import run_subject

    numba.set_num_threads(1)
    try:
        walls = []
        for s in samples:
            t0 = time.perf_counter()
            run_subject(task, s)
            walls.append(time.perf_counter() - t0)
        return float(np.mean(walls))
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def bench_cohort(out_dir, subjects=None, repeats=1):
    """Subjects per second of a cohort (default variant mix and radius variability, no
    studies) for the 0D + CAM model (4 subjects per task) and the full model (the baseline
    scenario: closed-loop heart, 1D, inversion; 1 per task) on 1 and 2 workers of the embedded
    cluster — the steady rate, between the first tasks' completion and the last (the cluster's
    start-up is in the overall wall time, also recorded); the per-subject cost against the same
    subjects run one after another in this process, warm, on one numba thread (a worker's
    setting); the same subjects on two plain processes without Dask (what the two cores give:
    the ceiling of a 2-worker cluster); Dask's per-task overhead (no-op tasks); and the wall
    time of 10,000 subjects extrapolated from these.

    ``repeats`` rounds, each taking every measurement once, back to back: this VM's speed
    drifts by tens of per cent over minutes, so the two goals' ratios (2 workers against 1,
    a worker against in process) are taken within each round and their medians reported; the
    rates are the medians over the rounds."""
    import tempfile

    import yaml

    from cow_studies.cohort.engine import open_engine, run_tasks
    from cow_studies.cohort.run import prepare, run_cohort
    from cow_studies.cohort.sampling import sample_subject
    from cow_studies.cohort.spec import parse_spec
    from cow_studies.cohort.subject import run_subject

    subjects = subjects or {"0d_cam": 160, "full": 12}
    batch = {"0d_cam": 4, "full": 1}
    out = {"models": {}, "batch": batch}
    with tempfile.TemporaryDirectory(prefix="cowsim-bench-cohort-") as tmp:
        for model, over in COHORT_MODELS.items():
            base = os.path.join(tmp, f"{model}.yaml")
            with open(base, "w") as f:
                yaml.safe_dump(over, f)
            spec = parse_spec({"subjects": subjects[model], "seed": 7, "scenario": base},
                              os.path.join(tmp, "spec.yaml"))
            task = prepare(spec)
            samples = [sample_subject(spec, i, task["varied"]) for i in range(spec.subjects)]
            run_subject(task, samples[0])                                     # warm up
            serial, plain, speedup, cost = [], [], [], []
            runs = {w: {"walls": [], "steady": [], "inside": []} for w in (1, 2)}
            for r in range(repeats):
                serial.append(_serial_s_per_subject(task, samples))
                plain.append(_plain_processes_rate(task, samples, batch[model]))
                for workers in (1, 2):
                    meta = run_cohort(spec, os.path.join(tmp, f"{model}-{workers}-{r}"),
                                      workers=workers, quiet=True, dashboard=None,
                                      batch=batch[model])
                    done = sorted(meta["timing"]["completed_at_s"])
                    k0 = min(workers * batch[model], len(done) - 2)
                    runs[workers]["walls"].append(meta["timing"]["wall_s"])
                    runs[workers]["steady"].append((len(done) - 1 - k0) / (done[-1] - done[k0]))
                    runs[workers]["inside"].append(meta["timing"]["subject_s_median"])
                speedup.append(runs[2]["steady"][-1] / runs[1]["steady"][-1])
                cost.append(1.0 / runs[1]["steady"][-1] / serial[-1])
            row = {"subjects": spec.subjects, "repeats": repeats,
                   "in_process_s_per_subject": statistics.median(serial),
                   "repeats_in_process_s_per_subject": serial}
            row["plain_2_processes"] = {
                "subjects_per_s": statistics.median(plain),
                "speedup_vs_1_in_process": statistics.median(
                    [p * s for p, s in zip(plain, serial)]),
                "repeats_subjects_per_s": plain}
            for workers in (1, 2):
                m = runs[workers]
                w, rate = statistics.median(m["walls"]), statistics.median(m["steady"])
                row[f"{workers}_worker"] = {
                    "wall_s": w, "subjects_per_s_overall": spec.subjects / w,
                    "subjects_per_s": rate, "s_per_subject_per_worker": workers / rate,
                    # a subject's own wall time on the worker (median): the compute part of
                    # the per-subject cost, the rest is the engine's
                    "subject_s_on_worker": statistics.median(m["inside"]),
                    "repeats_wall_s": m["walls"], "repeats_steady_subjects_per_s": m["steady"]}
            row["speedup_2_vs_1"] = statistics.median(speedup)
            row["cost_vs_in_process_1_worker"] = statistics.median(cost)
            row["repeats_speedup_2_vs_1"] = speedup
            row["repeats_cost_vs_in_process_1_worker"] = cost
            out["models"][model] = row
        engine = open_engine(workers=2, dashboard=None)
        try:
            n = 2000
            engine.client.submit(_noop, 0).result()
            t0 = time.perf_counter()
            run_tasks(engine, _noop, [(i,) for i in range(n)],
                      [f"noop-{i}" for i in range(n)], lambda k, r: None)
            out["dask_task_overhead_s"] = (time.perf_counter() - t0) / n
        finally:
            engine.close()
    ov = out["dask_task_overhead_s"]
    ext = {}
    for model, row in out["models"].items():
        per = row["in_process_s_per_subject"]
        ext[model] = {"this_machine_2_workers_s": 10000 / row["2_worker"]["subjects_per_s"],
                      "cluster_64_cores_s": 10000 * per / 64 + 10000 * ov}
    out["extrapolation_10000"] = ext
    out["assumptions"] = (
        "10,000 subjects without studies. This machine: the measured 2-worker rate. A 64-core "
        "cluster: one single-threaded worker per core, each subject costing what it costs in "
        "process here (same cores), the scheduler's per-task overhead as measured here with "
        "no-op tasks, paid serially (an upper bound: the scheduler overlaps it with work), "
        "cluster start-up and data transfer not included.")
    return out


def _rounds(row, key):
    """' (median of the rounds 1.71, 1.93, 1.80)' when a row has per-round ratios."""
    vals = row.get(key)
    return f" (median of the rounds {', '.join(f'{v:.2f}' for v in vals)})" if vals else ""


def write(results: dict, out_dir: str):
    os.makedirs(out_dir, exist_ok=True)
    for key, val in results.items():
        with open(os.path.join(out_dir, f"{key}.json"), "w") as f:
            json.dump(val, f, indent=2)
    m = results["machine"]
    here = (m.get("cpu", "?"), m["date"])
    earlier = {}                   # sections kept from an earlier `--only` run, by its machine
    for key, val in results.items():
        stamp = val.get("measured") if key != "machine" else None
        if stamp and (stamp["cpu"], stamp["date"]) != here:
            earlier.setdefault((stamp["cpu"], stamp["date"]), []).append(key)
    lines = ["# Benchmark results", "",
             f"Measured by `cow bench` on {here[0]} ({m['cores']} cores), {here[1]}"
             + "".join(f"; {', '.join(keys)} on {cpu}, {date}"
                       for (cpu, date), keys in earlier.items())
             + "; medians of repeated runs. Raw numbers: the JSON files beside this one.", "",
             "| what | value | goal |", "|---|---|---|"]
    h = results.get("heart")
    if h:
        lines.append(f"| heart model, wall time per simulated cycle | "
                     f"{1e3 * h['wall_s_per_cycle']:.1f} ms | — |")
    o = results.get("oned")
    if o:
        one = o["1_core"]
        lines.append(f"| 1D, default network ({o['cells']} cells, Δx ≤ 1 mm), 1 core | "
                     f"{one['simulated_s_per_wall_s']:.2f} simulated s per wall s | ≥ 2 |")
        lines.append(f"| 1D cell-steps per second, 1 core | {one['cell_steps_per_s']:.3g} | "
                     f"≥ 1e8 |")
        if "2_core" in o:
            two = o["2_core"]
            lines.append(f"| 1D, 2 cores | {two['simulated_s_per_wall_s']:.2f} simulated s per "
                         f"wall s, {two['cell_steps_per_s']:.3g} cell-steps/s | — |")
    s = results.get("oned_scaling")
    for key in sorted(k for k in (s or {}) if k.endswith("_core")):
        f = s[key]
        cells = ", ".join(f"{r['cells']:.0f}" for r in f["rows"])
        ns = ", ".join(f"{r['ns_per_cell_step']:.1f}" for r in f["rows"])
        goal = "≤ 1.1" if key == "1_core" else "—"
        n = int(key.split("_")[0])
        fastest = (f" ({f['growth_exponent_fastest_repeat']:.3f} from the fastest repeat of "
                   "each size)" if "growth_exponent_fastest_repeat" in f else "")
        lines.append(f"| 1D cost growth with cells, {n} core{'s' if n > 1 else ''} ({cells}; "
                     f"ns per cell-step {ns}; fit: {f['ns_per_cell_step_interior']:.1f} ns per "
                     f"cell + {f['ns_per_segment_step_fixed']:.0f} ns per segment step) | "
                     f"exponent {f['growth_exponent']:.3f} overall{fastest}, "
                     f"{f['growth_exponent_largest3']:.3f} over the 3 largest, "
                     f"{f['growth_exponent_vs_cell_steps']:.3f} against cell-steps | {goal} |")
    b = results.get("boileau")
    if b:
        for case, v in b.items():
            if "midpoint" in v:
                m = v["midpoint"][0]
                jb = (f", junction balance {v['junction_balance']:.1e}"
                      if len(v["midpoint"]) > 1 else "")
                lines.append(f"| Boileau {case}: {m['segment']} midpoint P mean/peak, Q mean/peak "
                             f"| {m['P_mean_mmHg']:.2f}/{m['P_max_mmHg']:.2f} mmHg, "
                             f"{m['Q_mean_ml_s']:.3f}/{m['Q_max_ml_s']:.2f} mL/s; periodic to "
                             f"{v['periodic_error']:.0e} in {v['cycles_to_periodic']} cycles, "
                             f"{1e3 * v['wall_s']:.0f} ms warm; segment mass defect "
                             f"{v['mass_error']:.1e}{jb} | — |")
    nwk = results.get("network")
    if nwk:
        d, b_ = nwk["default"], nwk["baseline"]
        pairs = [a / b for a, b in zip(d["repeats_network_s"], d["repeats_segments_s"])]
        how = (f"the median of {len(pairs)} interleaved pairs' ratios, "
               f"{min(pairs):.2f}–{max(pairs):.2f}" if "ratio_of_medians" in d
               else "the ratio of the medians")
        lines.append(f"| coupled 1D network (oned.mode network), default network "
                     f"({d['cells_network']} cells, Δx ≤ 1 mm), 1 core: simulated s per wall s"
                     f"; wall per cycle against the per-segment mode ({d['cells_segments']} "
                     f"cells) in the same run | {d['network_simulated_s_per_wall_s']:.2f}; "
                     f"{d['network_wall_s_per_cycle']:.3f} vs {d['segments_wall_s_per_cycle']:.3f}"
                     f" s → {d['ratio_network_to_segments']:.2f}× ({how}) | ≤ 1.5× |")
        lines.append(f"| coupled network, full baseline ({b_['status']}, "
                     f"{b_['outer_iterations']} outer iterations): network cycles per outer "
                     f"iteration, warm started | {b_['cycles_per_outer_iteration']} | ≤ 4 |")
        f = nwk["scaling_1_core"]
        cells = ", ".join(str(r["cells"]) for r in f["rows"])
        lines.append(f"| coupled network cost growth with cells, 1 core ({cells}) | exponent "
                     f"{f['growth_exponent']:.3f} overall, {f['growth_exponent_largest3']:.3f} "
                     f"over the 3 largest | ≤ 1.1 |")
    lines += _peer_rows(out_dir)
    i = results.get("inversion")
    if i:
        d, e = i["default"], i["ensemble"]
        lines.append(f"| inversion, default network: enumeration / build + first solve | "
                     f"{1e3 * d['enumeration_s']:.1f} ms / {1e3 * d['build_and_first_solve_s']:.0f}"
                     f" ms ({d['paths']} paths) | — |")
        lines.append(f"| ensemble {e['members']} members ({e['repeats']} interleaved "
                     f"repeats; speed-ups: median of the ratios within a repeat): DPP re-solve "
                     f"vs rebuild ({e['rebuild_members_measured']} rebuilt) | "
                     f"{e['per_member_dpp_ms']:.2f} vs {e['per_member_rebuild_ms']:.1f} ms per "
                     f"member → {e['dpp_speedup_vs_rebuild']:.1f}× | ≥ 5× |")
        lines.append(f"| ensemble: DPP re-solve vs a problem with constant data built per "
                     f"member (no Parameters) | {e['per_member_dpp_ms']:.2f} vs "
                     f"{e['per_member_rebuild_constant_ms']:.1f} ms per member → "
                     f"{e['dpp_speedup_vs_rebuild_constant']:.1f}× | — |")
        lines.append(f"| ensemble on 2 processes vs 1 (ratio of the medians "
                     f"{e['two_process_speedup_of_medians']:.2f}×) | "
                     f"{e['two_process_speedup']:.2f}× "
                     f"({e['serial_dpp_s']:.2f} s → {e['two_process_s']:.2f} s) | ≥ 1.7× |")
        for r in i["scaling"]:
            lines.append(f"| inversion, {r['outlets']} outlets ({r['paths']} paths): enumeration /"
                         f" build + solve | {r['enumeration_s']:.3f} s / "
                         f"{r['build_and_solve_s']:.2f} s | — |")
    sy = results.get("system")
    if sy:
        for name, r in sy["scenarios"].items():
            t = r["timing_s_median"]
            lines.append(f"| `cow run {name}` wall time (heart / 0D / 1D / CAM / inversion / "
                         f"transport s) | {r['wall_s_median']:.1f} s ({t['heart']:.2f} / "
                         f"{t['network_0d']:.2f} / {t['network_1d']:.2f} / {t['cam']:.2f} / "
                         f"{t['inversion']:.2f} / {t['transport']:.2f}) | — |")
        for label, p in sy["processes_vs_single"].items():
            lines.append(f"| all processes vs `--single-process` ({label}) | ratio "
                         f"{p['ratio_median']:.3f} ({statistics.median(p['multi_s']):.1f} vs "
                         f"{statistics.median(p['single_s']):.1f} s), identical numbers: "
                         f"{p['identical_numbers']} | ≤ 1.10 |")
    tr = results.get("transports")
    if tr:
        m = tr["wall_s_median"]
        lines.append(f"| baseline: in-process / `--single-process` / all processes, wall "
                     f"({tr['repeats']} interleaved repeats), identical numbers: "
                     f"{tr['identical_numbers']} | {m['inprocess']:.2f} / "
                     f"{m['single_process']:.2f} / {m['processes']:.2f} s (in-process "
                     f"{tr['inprocess_vs_processes']:.2f}× all processes) | ≤ 0.25× |")
        lines.append(f"| 0D-only in-process run (CAM on, 1D off), after warm-up | "
                     f"{m['zerod_inprocess']:.3f} s | ≤ 0.3 s |")
    rp = results.get("replay")
    if rp:
        m = rp["median"]
        lines.append(f"| `cow bag play` at the recorded rate ({rp['messages']} messages, "
                     f"{len(rp['rows'])} replays, recorder listening): timing error p50 / p99, "
                     f"player's own p99 | {m['p50_ms']:.3f} / {m['p99_ms']:.1f} / "
                     f"{m['own_p99_ms']:.2f} ms ({m['stalls']:.0f} scheduler stalls, longest "
                     f"{m['longest_stall_ms']:.0f} ms); {rp['lost']} messages lost | own p99 "
                     f"< 5 ms, 0 lost |")
    co = results.get("cohort")
    if co:
        for model, r in co["models"].items():
            what = "0D + CAM" if model == "0d_cam" else "full model (heart, 1D, inversion)"
            lines.append(f"| cohort, {what}, {r['subjects']} subjects ({co['batch'][model]} per "
                         f"task): steady subjects/s on 1 / 2 workers (overall, with the "
                         f"cluster's start: {r['1_worker']['subjects_per_s_overall']:.2f} / "
                         f"{r['2_worker']['subjects_per_s_overall']:.2f}) | "
                         f"{r['1_worker']['subjects_per_s']:.2f} / "
                         f"{r['2_worker']['subjects_per_s']:.2f} (2 workers "
                         f"{r['speedup_2_vs_1']:.2f}× one{_rounds(r, 'repeats_speedup_2_vs_1')}"
                         f"; two plain processes without Dask: "
                         f"{r['plain_2_processes']['speedup_vs_1_in_process']:.2f}× one in "
                         f"process) | ≥ 1.8× |")
            lines.append(f"| cohort, {what}: per-subject cost on 1 worker vs in process (1 "
                         f"thread) | "
                         f"{r['1_worker']['s_per_subject_per_worker']:.3f} vs "
                         f"{r['in_process_s_per_subject']:.3f} s → "
                         f"{r['cost_vs_in_process_1_worker']:.2f}×"
                         f"{_rounds(r, 'repeats_cost_vs_in_process_1_worker')} | ≤ 1.2× |")
            e = co["extrapolation_10000"][model]
            lines.append(f"| 10,000 subjects, {what}: this machine (2 workers) / 64-core "
                         f"cluster (extrapolated) | {e['this_machine_2_workers_s'] / 60:.0f} min"
                         f" / {e['cluster_64_cores_s'] / 60:.1f} min | — |")
        lines.append(f"| Dask per-task overhead (2000 no-op tasks, 2 workers) | "
                     f"{1e3 * co['dask_task_overhead_s']:.2f} ms | — |")
    with open(os.path.join(out_dir, "README.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return "\n".join(lines)


def _peer_rows(out_dir) -> list:
    """The svOneDSolver side by side (``python -m cow_studies.peer_1d --out DIR/peer_1d``, not
    run by `cow bench`: it needs the peer's binary) as rows of the table, when recorded."""
    path = os.path.join(out_dir, "peer_1d", "peer_1d.json")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        doc = json.load(f)
    rows = []
    for r in doc["results"]:
        m = r.get("measured") or doc.get("measured", {})
        dp = max(x["dP_pct_pulse"] for x in r["rows"])
        dq = max(x["dQ_pct_range"] for x in r["rows"])
        ext = ""
        if "dP_pct_pulse_extrapolated" in r["rows"][0]:     # peer_1d --extrapolate
            ext = (f"; against svOneDSolver's Δt → 0 extrapolation "
                   f"{max(x['dP_pct_pulse_extrapolated'] for x in r['rows']):.2f} % and "
                   f"{max(x['dQ_pct_range_extrapolated'] for x in r['rows']):.2f} % (its own "
                   f"change from 2Δt: up to "
                   f"{max(x['sv_step_dP_pct_pulse'] for x in r['rows']):.2f} % of the pulse)")
        if "refined_dP_pct_pulse" in r["rows"][0]:          # peer_1d --refine
            key = ("refined_dP_pct_pulse_extrapolated" if ext else "refined_dP_pct_pulse")
            ext += (f"; cowsim at Δx/2 ({r['refined_cells']} cells): "
                    f"{max(x[key] for x in r['rows']):.2f} % of the pulse")
        rows.append(f"| {r['case']} ({r['cells']} cells) in cowsim's coupled network and in "
                    f"svOneDSolver (`python -m cow_studies.peer_1d`; {m.get('cpu', '?')}, "
                    f"{m.get('date', '?')}): wall time (cowsim to its periodic state, 10⁻⁶; "
                    f"svOneDSolver its fixed cycles); largest pressure and flow differences at "
                    f"the named sites | {r['cowsim_wall_s']:.1f} s "
                    f"({r['cowsim_cycles']} cycles) vs {r['svonedsolver_wall_s']:.0f} s "
                    f"({r['svonedsolver_cycles']} cycles) → {r['speedup']:.0f}×; "
                    f"{dp:.2f} % of the pulse pressure, {dq:.2f} % of the flow's range{ext} | "
                    f"{'≥ 100× at ≤ 1 %' if r['case'] == 'adan56' else '—'} |")
    return rows


def run_all(out_dir, quick=False, only=None):
    results = {"machine": machine()}
    steps = [("heart", lambda: bench_heart(3 if quick else 5)),
             ("oned", lambda: bench_oned_default(1 if quick else 3)),
             ("oned_scaling", lambda: bench_oned_scaling((10, 100, 1000) if quick else
                                                         (10, 100, 1000, 10000, 40000))),
             ("boileau", bench_boileau),
             ("network", lambda: bench_network(1 if quick else 3, (10, 100, 1000) if quick
                                               else (10, 100, 1000, 10000, 40000))),
             ("inversion", lambda: bench_inversion(100 if quick else 500, 10 if quick else 50,
                                                   (100, 1000) if quick else (100, 1000, 10000),
                                                   1 if quick else 5)),
             ("system", lambda: bench_system(out_dir, 1 if quick else 3, ("baseline",) if quick
                                             else bench_system.__defaults__[1])),
             ("transports", lambda: bench_transports(out_dir, 2 if quick else 5)),
             ("replay", lambda: bench_replay(out_dir, 2 if quick else 5)),
             ("cohort", lambda: bench_cohort(out_dir, {"0d_cam": 10, "full": 2} if quick
                                             else None, 1 if quick else 3))]
    for name, fn in steps:
        if only and name not in only:
            kept = os.path.join(out_dir, f"{name}.json")      # keep an earlier measurement
            if os.path.exists(kept):
                with open(kept) as f:
                    results[name] = json.load(f)
            continue
        t0 = time.perf_counter()
        sys.stderr.write(f"[bench] {name} …\n")
        sys.stderr.flush()
        results[name] = fn()
        results[name]["measured"] = {"cpu": results["machine"].get("cpu", "?"),
                                     "date": results["machine"]["date"]}
        sys.stderr.write(f"[bench] {name} done in {time.perf_counter() - t0:.1f} s\n")
    return results, write(results, out_dir)


def add_args(p):
    p.add_argument("--out", default="benchmarks/results")
    p.add_argument("--quick", action="store_true", help="fewer repeats and sizes")
    p.add_argument("--only", nargs="*",
                   help="heart oned oned_scaling boileau network inversion system transports "
                        "replay cohort")


def cmd(args):
    _, table = run_all(args.out, args.quick, args.only)
    print(table)
    return 0
