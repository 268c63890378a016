"""Stand-alone 1D benchmark networks in openBF's YAML format through the coupled 1D network
(cow_network.oned_network, the kernel of ``oned.mode: network``): an inflow table at the root,
three-element Windkessels at the outlets, every junction coupled through its characteristics.

The vendored cases (package data, Apache-2.0, NOTICE and SOURCE.txt beside them): the Boileau et
al. 2015 common carotid (``cca``), aortic bifurcation (``ibif``) and 56-artery ADAN56 network
(``adan56``), and the Alastruey et al. 2007 Circle of Willis (``cow``). :func:`network_document`
turns a case into a cowsim network file (``cowsim.network/2``), so that the same case runs in
cowsim's own network format and, through cow_studies.peer_1d, in svOneDSolver.

How a case is read (stated, and the same for every solver cowsim compares):

* the √A tube law P = P_ext + β(√A − √A₀)/A₀, β = 4√π E h/3 (openBF's form, Poisson ratio ½),
  P_ext the case's external (reference) pressure, one per case;
* the wall thickness: the case's ``h0``, else openBF's fit h(r) = r (0.2802 e^(−505.3 r) +
  0.1324 e^(−11.14 r)) (r in m) at the segment's mean radius, with h/r constant along a taper
  (cowsim's taper, docs/model.md; svOneDSolver's linear material has one Eh/r per segment);
* the paper's Poiseuille friction 8πμ/ρ and a momentum-flux coefficient α = 1 (a flat profile);
  openBF takes 2(γ+2)πμ/ρ from the case's ``gamma_profile`` (γ = 2 is 8πμ/ρ);
* an outlet with R1, R2 and Cc is that Windkessel to P_out = 0; one with R1 and Cc alone (the
  Alastruey 2007 encoding) has R1 the total peripheral resistance R_T of the paper: the
  Windkessel is Z₀ = ρc₀/A₀ of the terminal segment, C, R_T − Z₀ (openBF reads it as R1, C,
  R1 − Z₀);
* initial state: A = A₀ (P = P_ext), Q = 0, every Windkessel's compliance at P_ext.

Cycle-mean flows are the volume flux ∫Q dt / T at a segment's middle node, integrated over every
time step; a mean of the nt recorded samples aliases the scheme's high-frequency content
(10⁻⁴ of the aortic bifurcation's steep systolic waveform at 1000 samples per cycle).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.units import MMHG_PA

#: the vendored cases: name → package-data path under cow_network/data
CASES = {"cca": "boileau2015/cca/cca.yaml", "ibif": "boileau2015/ibif/ibif.yaml",
         "adan56": "boileau2015/adan56/adan56.yaml",
         "cow": "alastruey2007/cow/circle_of_willis.yaml"}
#: openBF's wall-thickness fit h(r)/r = a e^(b r) + c e^(d r), r in m (openBF src/vessel.jl)
THICKNESS_FIT = (0.2802, -5.053e2, 0.1324, -0.1114e2)


def openbf_thickness(r) -> float:
    """openBF's wall thickness of a radius r (m), m."""
    a, b, c, d = THICKNESS_FIT
    return float(r * (a * math.exp(b * r) + c * math.exp(d * r)))


@dataclass
class Case:
    """An openBF case as read: vessels (openBF's mappings), the inflow table (t s, Q m³/s, one
    period without its closing sample), blood (kg/m³, Pa·s), the external pressure (Pa)."""

    name: str
    path: str
    vessels: list
    t: np.ndarray
    q: np.ndarray
    period: float
    rho: float
    mu: float
    p_ext: float


@dataclass
class BenchmarkResult:
    name: str
    cycles: int
    periodic_change: float             # relative change of the midpoint pressures, last cycle
    periodic_error: float              # estimated relative distance from the periodic state
    period: float
    segments: list
    mid_pressure_mmhg: np.ndarray      # (segments, nt)
    mid_flow_ml_s: np.ndarray          # (segments, nt) samples
    mean_flow_ml_s: np.ndarray         # (segments,) ∫Q dt / T at the middle node, every step
    mass_error: float                  # max over segments |∫Q_in − ∫Q_out| / ∫Q_in (last cycle)
    junction_balance: float            # largest relative nodal mass imbalance of any step
    wall_s: float
    cells: int = 0
    steps: int = 0
    #: (segments,) where the middle node sits along each segment, a fraction of its length
    mid_fraction: np.ndarray | None = None

    def table(self):
        rows = []
        for i, name in enumerate(self.segments):
            p, q = self.mid_pressure_mmhg[i], self.mid_flow_ml_s[i]
            rows.append({"segment": name, "P_mean_mmHg": float(p.mean()),
                         "P_max_mmHg": float(p.max()), "P_min_mmHg": float(p.min()),
                         "Q_mean_ml_s": float(self.mean_flow_ml_s[i]),
                         "Q_max_ml_s": float(q.max())})
        return rows


def periodic_distance(changes) -> float:
    """Estimated distance from the periodic state after the last cycle, from the cycle-to-cycle
    changes d_n of a geometrically converging sequence (ratio ρ = d_n/d_{n−1} < 1): the
    remaining change Σ_{k>n} d_k = d_n ρ/(1 − ρ). Infinite while no ratio below 1 is known."""
    if len(changes) < 2 or not changes[-2] > 0:
        return np.inf
    rho = changes[-1] / changes[-2]
    return changes[-1] * rho / (1.0 - rho) if 0.0 <= rho < 1.0 else np.inf


def case_path(name: str) -> str:
    """Path of a vendored case by name (:data:`CASES`)."""
    from importlib import resources

    if name not in CASES:
        raise ConfigError(f"benchmark case {name!r}: not one of {', '.join(CASES)}")
    return str(resources.files("cow_network").joinpath("data", *CASES[name].split("/")))


def load_case(path: str) -> Case:
    """An openBF case (YAML) and its inflow table (``inlet_file``, else ``<name>_inlet.dat``
    beside it; its samples in time order, a repeated time once)."""
    import yaml

    if not os.path.isfile(path):
        raise ConfigError(f"{path}: benchmark case not found")
    with open(path) as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict) or not isinstance(doc.get("network"), list):
        raise ConfigError(f"{path}: not an openBF case (needs a network list)")
    name = str(doc.get("project_name", os.path.splitext(os.path.basename(path))[0]))
    inlet = os.path.join(os.path.dirname(path), doc.get("inlet_file", f"{name}_inlet.dat"))
    if not os.path.isfile(inlet):
        raise ConfigError(f"{path}: inflow table {inlet} not found")
    data = np.loadtxt(inlet)
    # in time order (the digitised Alastruey 2007 table has four samples out of order)
    data = data[np.argsort(data[:, 0], kind="stable")]
    t, q = data[:, 0], data[:, 1]
    keep = np.append(np.diff(t) > 0, True)
    t, q = t[keep], q[keep]
    if np.isclose(q[-1], q[0], rtol=1e-6, atol=1e-12):
        period, t, q = float(t[-1]), t[:-1], q[:-1]
    else:
        period = float(t[-1] + (t[1] - t[0]))
    p_ext = {float(v.get("Pext", 0.0)) for v in doc["network"]}
    if len(p_ext) != 1:
        raise ConfigError(f"{path}: vessels with different Pext (cowsim takes one reference "
                          f"pressure per network)")
    return Case(name, path, doc["network"], t, q, period, float(doc["blood"]["rho"]),
                float(doc["blood"]["mu"]), p_ext.pop())


def radii(v) -> tuple:
    """(proximal, distal) radius of an openBF vessel, m."""
    r0 = v.get("R0")
    rp = float(v.get("Rp", r0))
    return rp, float(v.get("Rd", rp))


def thickness(v) -> float:
    """The vessel's wall thickness at its mean radius, m (:data:`THICKNESS_FIT` without h0)."""
    if "h0" in v:
        return float(v["h0"])
    return openbf_thickness(0.5 * sum(radii(v)))


def root_and_outlets(case: Case):
    """(the root vessel's index, the outlet vessels' indices): the root starts at the node no
    vessel ends at; an outlet ends at a node no vessel starts at."""
    starts = {v["sn"] for v in case.vessels}
    ends = {v["tn"] for v in case.vessels}
    roots = [i for i, v in enumerate(case.vessels) if v["sn"] not in ends]
    if len(roots) != 1:
        raise ConfigError(f"{case.path}: {len(roots)} inlet vessels; a case has one root")
    outlets = [i for i, v in enumerate(case.vessels) if v["tn"] not in starts]
    for i in outlets:
        if "R1" not in case.vessels[i] or "Cc" not in case.vessels[i]:
            raise ConfigError(f"{case.path}: vessel {case.vessels[i]['label']}: an outlet "
                              f"without a Windkessel (R1, Cc)")
    return roots[0], outlets


def windkessels(case: Case, z_c: dict) -> dict:
    """Outlet vessel index → (R1, C, R2) in Pa·s/m³, m³/Pa (module docstring); ``z_c``: each
    outlet's characteristic impedance ρc₀/A₀ at its distal end."""
    out = {}
    for i in root_and_outlets(case)[1]:
        v = case.vessels[i]
        if "R2" in v:
            out[i] = (float(v["R1"]), float(v["Cc"]), float(v["R2"]))
        else:
            r_t = float(v["R1"])
            if not z_c[i] < r_t:
                raise ConfigError(f"{case.path}: vessel {v['label']}: R1 = R_T {r_t:.4g} is "
                                  f"not above its characteristic impedance {z_c[i]:.4g}")
            out[i] = (z_c[i], float(v["Cc"]), r_t - z_c[i])
    return out


def characteristic_impedance(case: Case, i: int, law="sqrt") -> float:
    """ρc₀/A₀ at vessel i's distal end (the tube law's wave speed at A₀ there), Pa·s/m³."""
    from cow_network.tube_law import LAWS, beta, wave_speed

    v = case.vessels[i]
    rd = radii(v)[1]
    h = thickness(v) * rd / (0.5 * sum(radii(v)))
    a0 = math.pi * rd ** 2
    b = beta(LAWS[law], float(v["E"]), h, a0)
    return case.rho * wave_speed(LAWS[law], a0, a0, b, case.rho) / a0


def network_document(case: Case, law="sqrt") -> dict:
    """The case as a cowsim network file (``cowsim.network/2``, SI units): its vessels 1D
    segments (``radius``/``radius_to`` the taper, the wall thickness at the segment's
    equivalent radius so that h/r is the case's), the inflow table the root's flow inlet, the
    Windkessels the outlets' fixed models (territory RECA: outside the brain, not
    autoregulated)."""
    from cow_network.taper import equivalent_radius

    root, outlets = root_and_outlets(case)
    z_c = {i: characteristic_impedance(case, i, law) for i in outlets}
    wk = windkessels(case, z_c)
    nodes = sorted({v["sn"] for v in case.vessels} | {v["tn"] for v in case.vessels})
    segs = []
    for v in case.vessels:
        rp, rd = radii(v)
        length = float(v["L"])
        ratio = thickness(v) / (0.5 * (rp + rd))
        seg = {"id": str(v["label"]), "from": f"n{v['sn']}", "to": f"n{v['tn']}",
               "length": length, "radius": rp, "youngs_modulus": float(v["E"])}
        r_eq = rp
        if not math.isclose(rp, rd, rel_tol=1e-9):
            seg["radius_to"] = rd
            r_eq = equivalent_radius(((0.0, rp), (length, rd)))
        seg["wall_thickness"] = ratio * r_eq
        segs.append(seg)
    samples = [[float(t), float(q) * 1e6] for t, q in zip(case.t, case.q)]
    sinks = [{"node": f"n{case.vessels[i]['tn']}", "territory": "RECA",
              "model": {"kind": "windkessel", "R1": wk[i][0], "C": wk[i][1], "R2": wk[i][2],
                        "P_v": 0.0}} for i in outlets]
    return {"format": "cowsim.network/2", "name": case.name,
            "description": f"openBF case {os.path.basename(case.path)} (cow_network.openbf)",
            "units": {"length": "m", "radius": "m", "wall_thickness": "m",
                      "youngs_modulus": "Pa", "pressure": "Pa", "resistance": "Pa*s/m^3",
                      "compliance": "m^3/Pa"},
            "blood": {"density": case.rho, "viscosity": case.mu},
            "reference_pressure": case.p_ext, "defaults": {"model": "1d"},
            "aortic_node": None,
            "nodes": [{"id": f"n{n}"} for n in nodes],
            "segments": segs,
            "sources": [{"segment": str(case.vessels[root]["label"]),
                         "inflow": {"kind": "flow", "unit": "mL/s", "period_s": case.period,
                                    "samples": samples}}],
            "sinks": sinks}


def build_network(case: Case, dx_max=1e-3, law="sqrt", cfl=0.9, junction="static"):
    """(OneDNetwork, the network, the outlets' (R1, C, R2, P_v) in mmHg·s/mL, mL/mmHg, mmHg) of
    a case. Static-pressure junctions by default, as svOneDSolver's (cow_studies.peer_1d)."""
    from cow_network.loader import parse_network
    from cow_network.model import NetworkModel
    from cow_network.oned_network import OneDNetwork
    from cow_network.options import oned_options

    net = parse_network(network_document(case, law), case.path)
    opts = oned_options({"mode": "network", "tube_law": law, "reference": "network",
                         "dx_max_mm": dx_max * 1e3, "cfl": cfl, "lumped_below_mm": 0.0,
                         "taper_max_angle_deg": 90.0, "junction": junction})
    nw = OneDNetwork(NetworkModel(net, []), opts)
    wk = np.array([[k.model["R1"], k.model["C"], k.model["R2"], k.model["P_v"]]
                   for k in net.sinks])
    return nw, net, wk


def run_case(path: str, nt=1000, dx_max=1e-3, max_cycles=200, tol=1e-6, law="sqrt",
             cfl=0.9, progress=None, junction="static"):
    """Run a case to its periodic state: until the estimated relative distance of the midpoint
    pressures from it (:func:`periodic_distance`) is below ``tol`` (10⁻⁶: 10⁻⁴ mmHg at
    100 mmHg), at most ``max_cycles`` cycles. ``progress(cycle, change)`` after each cycle."""
    case = load_case(path)
    nw, net, wk = build_network(case, dx_max, law, cfl, junction)
    p0 = case.p_ext / MMHG_PA
    nw.initialize(np.full(len(net.nodes), p0), np.zeros(len(net.segments)),
                  np.zeros(len(net.sinks)), np.zeros(len(net.sinks)))
    sv = nw.solver
    prev, changes, wall, steps = None, [], 0.0, 0
    error = np.inf
    for cycle in range(1, max_cycles + 1):
        cyc = nw.run_cycle(case.period, np.full(nt, p0), wk[:, 0], wk[:, 1], wk[:, 2],
                           wk[:, 3])
        wall += cyc.wall_s
        steps += cyc.steps
        p = sv.pressures(cyc.seg[:, 0::2] * 1e-6)[:, 1] / MMHG_PA
        if prev is not None:
            changes.append(float(np.max(np.abs(p - prev)) / np.max(np.abs(prev))))
            error = periodic_distance(changes)
            if progress is not None:
                progress(cycle, changes[-1])
            if error < tol:
                break
        prev = p
    v_in, v_out = cyc.v_seg[:, 0], cyc.v_seg[:, 2]
    mass = float(np.max(np.abs(v_in - v_out) / np.abs(v_in)))
    return BenchmarkResult(case.name, cycle, changes[-1] if changes else np.inf, error,
                           case.period, list(sv.names), p, cyc.seg[:, 3].copy(),
                           cyc.v_seg[:, 1] / case.period, mass, cyc.balance, wall,
                           sv.total_cells, steps, ((sv.n - 1) // 2) / (sv.n - 1))
