"""Stand-alone 1D benchmark cases in openBF's YAML format (Boileau et al. 2015 inputs, vendored
as package data in ``cow_network/data/boileau2015``, Apache-2.0, NOTICE there): inflow table at
the root, three-element Windkessels at the outlets, junctions coupled through their
characteristics. Used to check the 1D solver on published inputs (``cow bench``, tests).

Differences from openBF, stated: the √A tube law β = 4√π E h/3 (openBF's form); the paper's
Poiseuille friction 8πμ/ρ for every case (openBF uses 2(γ+2)πμ/ρ with the case's velocity
profile γ); a momentum-flux (Coriolis) coefficient α = 1, i.e. the convective flux Q²/A of a
flat profile (a solver that takes α from the profile, 4/3 for Poiseuille, must set it to 1 to
compare); reference (zero-transmural) pressure 0, outflow pressure 0.

Cycle-mean flows are the volume flux ∫Q dt / T at a segment's middle node, integrated over every
time step; a mean of the nt recorded samples aliases the scheme's high-frequency content
(10⁻⁴ of the aortic bifurcation's steep systolic waveform at 1000 samples per cycle).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.units import MMHG_PA
from cow_network import oned_kernel as K
from cow_network.oned import OneDSolver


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
    junction_balance: float            # max over junctions |Σ ±∫Q_end| / ∫Q of the largest end
    wall_s: float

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


#: the vendored cases (cow_network/data/boileau2015/<case>/<case>.yaml)
CASES = ("cca", "ibif")


def case_path(name: str) -> str:
    """Path of a vendored Boileau 2015 case by name ('cca': common carotid, 'ibif': aortic
    bifurcation)."""
    from importlib import resources

    if name not in CASES:
        raise ConfigError(f"benchmark case {name!r}: not one of {', '.join(CASES)}")
    return str(resources.files("cow_network").joinpath("data", "boileau2015", name,
                                                       f"{name}.yaml"))


def load_case(path: str):
    import yaml

    if not os.path.isfile(path):
        raise ConfigError(f"{path}: benchmark case not found")
    with open(path) as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict) or "network" not in doc or "inlet_file" not in doc:
        raise ConfigError(f"{path}: not an openBF case (needs network and inlet_file)")
    inlet = os.path.join(os.path.dirname(path), doc["inlet_file"])
    data = np.loadtxt(inlet)
    t, q = data[:, 0], data[:, 1]
    if np.isclose(q[-1], q[0], rtol=1e-6, atol=1e-12):
        period, t, q = float(t[-1]), t[:-1], q[:-1]
    else:
        period = float(t[-1] + (t[1] - t[0]))
    return doc, t, q, period


def run_case(path: str, nt=1000, dx_max=1e-3, max_cycles=200, tol=1e-6, law="sqrt"):
    """Run a case to its periodic state: until the estimated relative distance of the midpoint
    pressures from it (:func:`periodic_distance`) is below ``tol`` (10⁻⁶: 10⁻⁴ mmHg at
    100 mmHg), at most ``max_cycles`` cycles."""
    doc, t_in, q_in, period = load_case(path)
    rho = float(doc["blood"]["rho"])
    mu = float(doc["blood"]["mu"])
    vessels = doc["network"]
    names, L, R, E, H = [], [], [], [], []
    for v in vessels:
        names.append(str(v["label"]))
        L.append(float(v["L"]))
        R.append(float(v.get("R0", 0.5 * (float(v.get("Rp", 0)) + float(v.get("Rd", 0))))))
        E.append(float(v["E"]))
        H.append(float(v["h0"]))
    solver = OneDSolver(L, R, E, H, rho, mu, law, dx_max=dx_max, min_cells=10, cfl=0.9,
                        names=names)
    ns = len(vessels)
    ltype = np.full(ns, K.J_TYPE)
    rtype = np.full(ns, K.J_TYPE)
    nodes = {}
    for i, v in enumerate(vessels):
        nodes.setdefault(v["sn"], []).append((i, 0))
        nodes.setdefault(v["tn"], []).append((i, 1))
    root = vessels[0]["sn"]
    ltype[0] = K.Q_TYPE
    q_mean = float(np.mean(q_in))
    for i, v in enumerate(vessels):
        if "R1" in v:
            rtype[i] = K.WK_TYPE
            r1, r2, c = float(v["R1"]), float(v["R2"]), float(v["Cc"])
            solver.wk[i] = (r1, r2, c, 0.0)
            solver.wk_state[i] = q_mean * r2 / sum(1 for w in vessels if "R1" in w)
    junctions = [ends for node, ends in nodes.items() if len(ends) > 1 and node != root]
    for ends in junctions:
        for seg, end in ends:
            (ltype if end == 0 else rtype)[seg] = K.J_TYPE
    for i in range(ns):
        if ltype[i] == K.J_TYPE and not any((i, 0) in j for j in junctions):
            raise ConfigError(f"{path}: vessel {names[i]} has an open inlet")
        if rtype[i] == K.J_TYPE and not any((i, 1) in j for j in junctions):
            raise ConfigError(f"{path}: vessel {names[i]} has an outlet without Windkessel")
    tk = np.arange(nt) * period / nt
    qtab = np.interp(tk, np.append(t_in, period), np.append(q_in, q_in[0]))[None, :]
    ptab = np.zeros((1, nt))
    p0 = solver.wk_state[rtype == K.WK_TYPE].mean()
    solver.set_state_from_pressure(p0)
    prev, changes, wall = None, [], 0.0
    error = np.inf
    for cycle in range(1, max_cycles + 1):
        cyc = solver.run_cycle(period, nt, ptab, np.zeros(ns), np.zeros(ns), ltype, rtype, qtab,
                               junctions)
        wall += cyc.wall_s
        a0 = solver.a0[:, None]
        p = solver.b[:, None] * (np.sqrt(cyc.a_mid) - np.sqrt(a0)) / a0 / MMHG_PA
        if prev is not None:
            changes.append(float(np.max(np.abs(p - prev)) / np.max(np.abs(prev))))
            error = periodic_distance(changes)
            if error < tol:
                break
        prev = p
    mass = float(np.max(np.abs(cyc.v_in - cyc.v_out) / np.abs(cyc.v_in)))
    balance = 0.0
    for ends in junctions:
        vol = [cyc.v_out[sg] if end == 1 else -cyc.v_in[sg] for sg, end in ends]
        balance = max(balance, abs(sum(vol)) / max(abs(v) for v in vol))
    return BenchmarkResult(os.path.splitext(os.path.basename(path))[0], cycle,
                           changes[-1] if changes else np.inf, error, period, names, p,
                           cyc.q_mid * 1e6, cyc.v_mid / period * 1e6, mass, balance, wall)
