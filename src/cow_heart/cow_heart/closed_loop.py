"""The closed-loop 0D heart–pulmonary circulation (Eq 3–4, Appendix A) with the cerebral bed
attached to the aortic compartment (Fig 1c). Units mmHg, mL, s.

State (18): volumes V of RA, RV, LA, LV, aortic sinus (sas), systemic artery (sat), systemic
veins (svn), pulmonary artery sinus (pas), pulmonary artery (pat), pulmonary veins (pvn); the
four valve flows Q_tv, Q_pv, Q_mv, Q_av; the four inductor flows Q_sas, Q_sat, Q_pas, Q_pat.

    chambers (Eq 4):  P = E(t)(V − V₀)/(1 − k dV/dt),  E(t) = E_A e(t) + E_B
    valves (Eq 3):    L dQ/dt = P_up − P_down − R Q − B Q|Q|   while open;  Q = 0 while closed
                      (opens when P_up > P_down, closes when its flow falls to zero)
    compartments:     P = V/C;  L dQ/dt = P_i − P_j − R Q  (sinus→artery, artery→veins)
    venous returns:   Q = (P_vein − P_atrium)/R_vein
    cerebral branch:  Q_cer(t) leaves the aortic sinus and returns to the systemic veins

Heart–brain exchange (docs/model.md, "Closed loop"): waveform relaxation — each call of
:meth:`ClosedLoopHeart.cycle` runs the loop to a periodic state with the cerebral inflow Q_cer(t)
of the last network solve and returns P_ao(t); the coordinator repeats heart ⇄ network until
P_ao changes by less than ``outer.heart_tolerance``. For a resistive cerebral network with fixed
beds Q_cer = G (P_ao − P₀) exactly, so :meth:`set_linear_load` couples it at every time step
(monolithic); the tests compare both.

Every flow leaves one volume and enters another, so Σ dV/dt = 0: RK4 (a linear method) keeps
the total blood volume to round-off. The fixed step (T/steps_per_cycle, default 10⁻⁴ s) is far
below the fastest time constant of the loop (R_sas C_sas ≈ 2.4·10⁻⁴ s is the stiffest, stable
for RK4 up to ~6.7·10⁻⁴ s); refinement changes the cardiac output by < 0.1 % (tests).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from cow_heart.elastance import e_atrium, e_ventricle
from cow_heart.options import HeartOptions
from cow_heart.parameters import heart_parameters
from cow_interfaces.errors import ConfigError, NumericalError

(V_RA, V_RV, V_LA, V_LV, V_SAS, V_SAT, V_SVN, V_PAS, V_PAT, V_PVN,
 Q_TV, Q_PV, Q_MV, Q_AV, Q_SAS, Q_SAT, Q_PAS, Q_PAT) = range(18)
N_STATE = 18
VALVES = (Q_TV, Q_PV, Q_MV, Q_AV)

# parameter vector layout (see pack())
(P_TAU, P_K, P_EA_RA, P_EB_RA, P_V0_RA, P_EA_RV, P_EB_RV, P_V0_RV, P_EA_LA, P_EB_LA, P_V0_LA,
 P_EA_LV, P_EB_LV, P_V0_LV, P_VCP, P_VRP, P_AAC, P_ACP, P_AAR, P_ARP,
 P_TV_R, P_TV_L, P_TV_B, P_PV_R, P_PV_L, P_PV_B, P_MV_R, P_MV_L, P_MV_B, P_AV_R, P_AV_L,
 P_AV_B, P_C_SAS, P_R_SAS, P_L_SAS, P_C_SAT, P_R_SAT, P_L_SAT, P_R_SYS, P_C_SVN, P_R_SVN,
 P_C_PAS, P_R_PAS, P_L_PAS, P_C_PAT, P_R_PAT, P_L_PAT, P_R_PUL, P_C_PVN, P_R_PVN,
 P_G_CER, P_P0_CER) = range(52)


def pack(p: dict, period: float) -> np.ndarray:
    c, t, v, s, u = p["chambers"], p["timing"], p["valves"], p["systemic"], p["pulmonary"]
    f = period    # Table A1 timings are for a 1 s cycle
    return np.array([
        period, p["viscoelastic_k"],
        c["ra"]["E_A"], c["ra"]["E_B"], c["ra"]["V0"], c["rv"]["E_A"], c["rv"]["E_B"],
        c["rv"]["V0"], c["la"]["E_A"], c["la"]["E_B"], c["la"]["V0"], c["lv"]["E_A"],
        c["lv"]["E_B"], c["lv"]["V0"],
        t["ventricle"]["t_cp"] * f, t["ventricle"]["t_rp"] * f, t["atrium"]["t_ac"] * f,
        t["atrium"]["t_cp"] * f, t["atrium"]["t_ar"] * f, t["atrium"]["t_rp"] * f,
        v["tv"]["R"], v["tv"]["L"], v["tv"]["B"], v["pv"]["R"], v["pv"]["L"], v["pv"]["B"],
        v["mv"]["R"], v["mv"]["L"], v["mv"]["B"], v["av"]["R"], v["av"]["L"], v["av"]["B"],
        s["sas"]["C"], s["sas"]["R"], s["sas"]["L"], s["sat"]["C"], s["sat"]["R"],
        s["sat"]["L"], s["sar"]["R"] + s["scp"]["R"], s["svn"]["C"], s["svn"]["R"],
        u["pas"]["C"], u["pas"]["R"], u["pas"]["L"], u["pat"]["C"], u["pat"]["R"],
        u["pat"]["L"], u["par"]["R"] + u["pcp"]["R"], u["pvn"]["C"], u["pvn"]["R"],
        0.0, 0.0], dtype=float)


@njit(cache=True)
def _return_rate(p_vein, r_vein, q_out, e, v, v0, k):
    """dV/dt of an atrium fed by a venous resistance: x = (P_vein − P(x))/R − Q_out with
    P(x) = e (V − V₀)/(1 − k x); the root of the resulting quadratic that → the k = 0 value."""
    a = -k * r_vein
    d = p_vein - r_vein * q_out
    b = r_vein + k * d
    c = e * (v - v0) - d
    if a == 0.0:
        return -c / b
    return -2.0 * c / (b + math.sqrt(max(b * b - 4.0 * a * c, 0.0)))


@njit(cache=True)
def _rhs(t, x, is_open, prm, qcer, nt, out, d):
    """dx/dt into d (every entry written); also writes the pressures to out[0:10] (RA, RV, LA,
    LV, sas, sat, svn, pas, pat, pvn) and the cerebral flow to out[10]."""
    tau, k = prm[P_TAU], prm[P_K]
    ev = e_ventricle(t, tau, prm[P_VCP], prm[P_VRP])
    ea = e_atrium(t, tau, prm[P_AAC], prm[P_ACP], prm[P_AAR], prm[P_ARP])
    p_sas = x[V_SAS] / prm[P_C_SAS]
    if prm[P_G_CER] > 0.0:          # monolithic: the network as its linear load, every step
        q_cer = prm[P_G_CER] * (p_sas - prm[P_P0_CER])
    else:                           # waveform relaxation: last cycle's network answer
        ph = (t % tau) / tau * nt
        i0 = int(ph)
        w = ph - i0
        q_cer = (1.0 - w) * qcer[i0 % nt] + w * qcer[(i0 + 1) % nt]
    p_sat = x[V_SAT] / prm[P_C_SAT]
    p_svn = x[V_SVN] / prm[P_C_SVN]
    p_pas = x[V_PAS] / prm[P_C_PAS]
    p_pat = x[V_PAT] / prm[P_C_PAT]
    p_pvn = x[V_PVN] / prm[P_C_PVN]
    e_ra = prm[P_EA_RA] * ea + prm[P_EB_RA]
    e_la = prm[P_EA_LA] * ea + prm[P_EB_LA]
    e_rv = prm[P_EA_RV] * ev + prm[P_EB_RV]
    e_lv = prm[P_EA_LV] * ev + prm[P_EB_LV]
    dv_ra = _return_rate(p_svn, prm[P_R_SVN], x[Q_TV], e_ra, x[V_RA], prm[P_V0_RA], k)
    dv_la = _return_rate(p_pvn, prm[P_R_PVN], x[Q_MV], e_la, x[V_LA], prm[P_V0_LA], k)
    dv_rv = x[Q_TV] - x[Q_PV]
    dv_lv = x[Q_MV] - x[Q_AV]
    p_ra = e_ra * (x[V_RA] - prm[P_V0_RA]) / (1.0 - k * dv_ra)
    p_la = e_la * (x[V_LA] - prm[P_V0_LA]) / (1.0 - k * dv_la)
    p_rv = e_rv * (x[V_RV] - prm[P_V0_RV]) / (1.0 - k * dv_rv)
    p_lv = e_lv * (x[V_LV] - prm[P_V0_LV]) / (1.0 - k * dv_lv)
    q_svn = dv_ra + x[Q_TV]
    q_pvn = dv_la + x[Q_MV]
    d[V_RA] = dv_ra
    d[V_RV] = dv_rv
    d[V_LA] = dv_la
    d[V_LV] = dv_lv
    d[V_SAS] = x[Q_AV] - x[Q_SAS] - q_cer
    d[V_SAT] = x[Q_SAS] - x[Q_SAT]
    d[V_SVN] = x[Q_SAT] + q_cer - q_svn
    d[V_PAS] = x[Q_PV] - x[Q_PAS]
    d[V_PAT] = x[Q_PAS] - x[Q_PAT]
    d[V_PVN] = x[Q_PAT] - q_pvn
    ups = (p_ra, p_rv, p_la, p_lv)
    downs = (p_rv, p_pas, p_lv, p_sas)
    for j in range(4):
        q = x[Q_TV + j]
        if is_open[j]:
            r, ll, bb = prm[P_TV_R + 3 * j], prm[P_TV_L + 3 * j], prm[P_TV_B + 3 * j]
            d[Q_TV + j] = (ups[j] - downs[j] - r * q - bb * q * abs(q)) / ll
        else:
            d[Q_TV + j] = 0.0
    d[Q_SAS] = (p_sas - p_sat - prm[P_R_SAS] * x[Q_SAS]) / prm[P_L_SAS]
    d[Q_SAT] = (p_sat - p_svn - (prm[P_R_SAT] + prm[P_R_SYS]) * x[Q_SAT]) / prm[P_L_SAT]
    d[Q_PAS] = (p_pas - p_pat - prm[P_R_PAS] * x[Q_PAS]) / prm[P_L_PAS]
    d[Q_PAT] = (p_pat - p_pvn - (prm[P_R_PAT] + prm[P_R_PUL]) * x[Q_PAT]) / prm[P_L_PAT]
    out[0], out[1], out[2], out[3] = p_ra, p_rv, p_la, p_lv
    out[4], out[5], out[6], out[7], out[8], out[9] = p_sas, p_sat, p_svn, p_pas, p_pat, p_pvn
    out[10] = q_cer
    return d


@njit(cache=True, nogil=True)
def integrate_cycle(x, is_open, t0, prm, qcer, nsteps, n_out, rec, openings):
    """RK4 over one period from time t0; records n_out samples of
    [P_ra, P_rv, P_la, P_lv, P_sas, P_sat, P_svn, P_pas, P_pat, P_pvn, Q_cer, V_ra, V_rv,
    V_la, V_lv, Q_tv, Q_pv, Q_mv, Q_av] into rec (n_out × 19). Valve switching after each step;
    openings counts the openings per valve. Returns False on a non-physical state."""
    tau = prm[P_TAU]
    dt = tau / nsteps
    nt = qcer.shape[0]
    out = np.zeros(11)
    # the stages' buffers, allocated once per cycle (the arithmetic is that of the array
    # expressions x + ½Δt·k they replace, element by element)
    k1, k2, k3, k4 = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
                      np.zeros(N_STATE))
    xs = np.zeros(N_STATE)
    every = nsteps // n_out
    for i in range(nsteps):
        t = t0 + i * dt
        if i % every == 0:
            _rhs(t, x, is_open, prm, qcer, nt, out, k1)
            r = i // every
            for m in range(11):
                rec[r, m] = out[m]
            rec[r, 11], rec[r, 12], rec[r, 13], rec[r, 14] = x[V_RA], x[V_RV], x[V_LA], x[V_LV]
            rec[r, 15], rec[r, 16], rec[r, 17], rec[r, 18] = x[Q_TV], x[Q_PV], x[Q_MV], x[Q_AV]
        _rhs(t, x, is_open, prm, qcer, nt, out, k1)
        for m in range(N_STATE):
            xs[m] = x[m] + 0.5 * dt * k1[m]
        _rhs(t + 0.5 * dt, xs, is_open, prm, qcer, nt, out, k2)
        for m in range(N_STATE):
            xs[m] = x[m] + 0.5 * dt * k2[m]
        _rhs(t + 0.5 * dt, xs, is_open, prm, qcer, nt, out, k3)
        for m in range(N_STATE):
            xs[m] = x[m] + dt * k3[m]
        _rhs(t + dt, xs, is_open, prm, qcer, nt, out, k4)
        for m in range(N_STATE):
            x[m] += dt / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        _rhs(t + dt, x, is_open, prm, qcer, nt, out, k4)
        ups = (out[0], out[1], out[2], out[3])
        downs = (out[1], out[7], out[3], out[4])
        for j in range(4):
            if is_open[j] and x[Q_TV + j] <= 0.0:
                is_open[j] = False
                x[Q_TV + j] = 0.0
            elif not is_open[j] and ups[j] > downs[j]:
                is_open[j] = True
                openings[j] += 1
        for m in range(10):
            if not (x[m] > 0.0) or not math.isfinite(x[m]):
                return False
    return True


class ClosedLoopHeart:
    """The heart node's model: ``cycle(q_cerebral)`` runs cycles with the cerebral inflow of the
    last network solve until the loop is periodic and returns P_ao(t) of the last cycle."""

    mode = "model"

    def __init__(self, params: dict, period: float, samples: int, q_initial=None):
        """``q_initial``: the cerebral inflow (mL/s, constant) assumed before the network has
        answered; None: the heart options' default (cow_heart.options.HeartOptions)."""
        self.params = params
        self.q_initial = (HeartOptions.initial_cerebral_inflow_ml_s if q_initial is None
                          else float(q_initial))
        self.period = float(period)
        self.samples = int(samples)
        num = params["numerics"]
        self.nsteps = int(num["steps_per_cycle"])
        self.nsteps -= self.nsteps % self.samples      # a whole number of steps per sample
        if self.nsteps < self.samples:
            raise ConfigError("heart: steps_per_cycle must be >= samples_per_cycle")
        self.tol = float(num["periodic_tolerance"])
        self.max_cycles = int(num["max_cycles"])
        self.prm = pack(params, self.period)
        self.x = self.initial_state(params)
        self.is_open = np.zeros(4, dtype=np.bool_)
        self.t = 0.0
        self.cycles_total = 0
        self.cycles_to_periodic = None
        self.last = None
        self.openings = np.zeros(4, dtype=np.int64)

    @classmethod
    def from_options(cls, opts, samples: int):
        """The heart of typed options (cow_heart.options.HeartOptions): its parameters with
        the overrides, its period, and the cerebral inflow assumed before the network has
        answered (constant, mL/s)."""
        return cls(heart_parameters(opts.parameters), opts.period_s, samples,
                   opts.initial_cerebral_inflow_ml_s)

    @staticmethod
    def initial_state(params) -> np.ndarray:
        ini, s, u = params["initial"], params["systemic"], params["pulmonary"]
        x = np.zeros(N_STATE)
        x[V_RA], x[V_RV], x[V_LA], x[V_LV] = ini["V_ra"], ini["V_rv"], ini["V_la"], ini["V_lv"]
        x[V_SAS] = ini["P_sas"] * s["sas"]["C"]
        x[V_SAT] = ini["P_sat"] * s["sat"]["C"]
        x[V_SVN] = ini["P_svn"] * s["svn"]["C"]
        x[V_PAS] = ini["P_pas"] * u["pas"]["C"]
        x[V_PAT] = ini["P_pat"] * u["pat"]["C"]
        x[V_PVN] = ini["P_pvn"] * u["pvn"]["C"]
        return x

    def set_linear_load(self, conductance, p0):
        """Monolithic coupling: Q_cer = G (P_ao − P₀) inside the ODE (G in mL/(s·mmHg))."""
        if not conductance > 0:
            raise ConfigError("heart: linear cerebral load needs a positive conductance")
        self.prm[P_G_CER] = float(conductance)
        self.prm[P_P0_CER] = float(p0)

    @property
    def total_volume(self) -> float:
        return float(np.sum(self.x[:10]))

    def run_cycle(self, q_cerebral=None):
        """One cycle from the current state; returns the record (samples × 19)."""
        q = np.zeros(self.samples) if q_cerebral is None else np.asarray(q_cerebral, float)
        if q.shape != (self.samples,) or not np.all(np.isfinite(q)):
            raise NumericalError("heart: cerebral inflow must be one cycle of finite samples")
        rec = np.zeros((self.samples, 19))
        self.openings = np.zeros(4, dtype=np.int64)
        ok = integrate_cycle(self.x, self.is_open, self.t, self.prm, q, self.nsteps,
                             self.samples, rec, self.openings)
        if not ok:
            raise NumericalError(f"heart: non-physical state (negative volume) in cycle "
                                 f"{self.cycles_total + 1}")
        self.t += self.period
        self.cycles_total += 1
        self.last = rec
        return rec

    def periodic(self, q_cerebral=None):
        """Cycles until the state at the start of a cycle changes by less than the tolerance,
        relative to max(|V|, 1 mL) for volumes and max(|Q|, 10 mL/s) for flows; returns
        (cycles run, last change)."""
        floor = np.where(np.arange(N_STATE) < 10, 1.0, 10.0)
        for n in range(1, self.max_cycles + 1):
            x0 = self.x.copy()
            self.run_cycle(q_cerebral)
            change = float(np.max(np.abs(self.x - x0) / np.maximum(np.abs(x0), floor)))
            if change < self.tol:
                return n, change
        return self.max_cycles, change

    def cycle(self, q_cerebral=None) -> np.ndarray:
        if q_cerebral is None:
            q_cerebral = np.full(self.samples, self.q_initial)
        n, change = self.periodic(q_cerebral)
        if self.cycles_to_periodic is None:
            self.cycles_to_periodic = n
        self.last_change = change
        return self.last[:, 4].copy()

    #: what changes from cycle to cycle (a checkpoint; the parameters come from configure)
    STATE = ("x", "is_open", "t", "cycles_total", "cycles_to_periodic", "last", "openings",
             "last_change", "prm", "q_initial")

    def state(self) -> dict:
        return {k: getattr(self, k, None) for k in self.STATE}

    def restore(self, state: dict):
        for k in self.STATE:
            v = state[k]
            cur = getattr(self, k, None)
            setattr(self, k, np.array(v, dtype=cur.dtype) if isinstance(cur, np.ndarray)
                    else (None if v is None else np.array(v) if isinstance(v, np.ndarray)
                          else v))

    def metrics(self) -> dict:
        r = self.last
        q_av, v_lv = r[:, 18], r[:, 14]
        edv, esv = float(v_lv.max()), float(v_lv.min())
        return {"mode": self.mode,
                "cardiac_output_l_min": float(q_av.mean() * 60.0 / 1000.0),
                "stroke_volume_ml": float(q_av.mean() * self.period),
                "aortic_systolic_mmHg": float(r[:, 4].max()),
                "aortic_diastolic_mmHg": float(r[:, 4].min()),
                "aortic_mean_mmHg": float(r[:, 4].mean()),
                "lv_ejection_fraction": (edv - esv) / edv,
                "lv_edv_ml": edv, "lv_esv_ml": esv,
                # the right heart and the pulmonary artery (sinus compartment): systolic = the
                # cycle's maximum, diastolic = its minimum
                "rv_systolic_mmHg": float(r[:, 1].max()),
                "rv_diastolic_mmHg": float(r[:, 1].min()),
                "pa_systolic_mmHg": float(r[:, 7].max()),
                "pa_diastolic_mmHg": float(r[:, 7].min()),
                "rv_edv_ml": float(r[:, 12].max()), "rv_esv_ml": float(r[:, 12].min()),
                "cerebral_inflow_ml_s": float(r[:, 10].mean()),
                "total_volume_ml": self.total_volume,
                "cycles_to_periodic": self.cycles_to_periodic,
                "valve_openings_last_cycle": [int(v) for v in self.openings],
                "periodic_change": getattr(self, "last_change", None),
                "waveforms": {"t_s": list(np.arange(self.samples) * self.period / self.samples),
                              "P_ao": r[:, 4].tolist(), "P_lv": r[:, 3].tolist(),
                              "P_la": r[:, 2].tolist(), "V_lv": r[:, 14].tolist(),
                              "P_rv": r[:, 1].tolist(), "V_rv": r[:, 12].tolist(),
                              "Q_av": r[:, 18].tolist(), "Q_cer": r[:, 10].tolist()}}


def warm_up():
    """Load the compiled RK4 kernels (numba cache) with one short cycle of a small heart."""
    ClosedLoopHeart(heart_parameters(None), 1.0, 10).run_cycle()
