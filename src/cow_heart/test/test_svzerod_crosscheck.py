"""Cross-check against an independent implementation: svZeroDSolver (PyPI `svzerod`).

What is compared, and why: svZeroDSolver's chamber block (ChamberElastanceInductor) uses one
cosine "twitch" activation with rest volumes; the paper's chambers (Eq 4, with the S_v·dV/dt
viscoelastic term and the four-phase atrial/ventricular activation of Eq B1/B2) have no svZeroD
counterpart, so a full-heart comparison would compare two different models. Instead both
solvers integrate the same systemic arterial loop — aortic sinus (C_sas, then R_sas–L_sas), the
systemic artery (C_sat, then R_sat + R_arteriole + R_capillary with L_sat) — driven by the same
left-ventricular outflow Q_av(t) and venous pressure P_svn(t) taken from our periodic heart.
Cardiac output is then the same by construction (reported), and the aortic (sinus) pressure
waveforms must agree within 2 %.
"""
import numpy as np
import pytest

from cow_heart.closed_loop import ClosedLoopHeart
from cow_heart.parameters import heart_parameters

svzerod = pytest.importorskip("svzerod", reason="svzerod is a pinned test dependency")


def test_systemic_loop_matches_svzerodsolver():
    n = 1000
    p = heart_parameters()
    h = ClosedLoopHeart(p, 1.0, n)
    h.cycle(np.zeros(n))                       # no cerebral branch: the same loop in both
    rec = h.last
    t = (np.arange(n + 1) / n).tolist()
    q_av = np.append(rec[:, 18], rec[0, 18]).tolist()
    p_svn = np.append(rec[:, 6], rec[0, 6]).tolist()
    s = p["systemic"]

    def vessel(i, name, r=0.0, c=0.0, l=0.0, bc=None):
        v = {"vessel_id": i, "vessel_name": name, "vessel_length": 1.0,
             "zero_d_element_type": "BloodVessel",
             "zero_d_element_values": {"R_poiseuille": r, "C": c, "L": l}}
        if bc:
            v["boundary_conditions"] = bc
        return v

    config = {
        "simulation_parameters": {"number_of_cardiac_cycles": 30,
                                  "number_of_time_pts_per_cardiac_cycle": n + 1,
                                  "output_variable_based": False, "output_all_cycles": False},
        "boundary_conditions": [
            {"bc_name": "LV", "bc_type": "FLOW", "bc_values": {"Q": q_av, "t": t}},
            {"bc_name": "VEINS", "bc_type": "PRESSURE", "bc_values": {"P": p_svn, "t": t}}],
        "vessels": [
            vessel(0, "sinus", c=s["sas"]["C"], bc={"inlet": "LV"}),
            vessel(1, "sinus_to_artery", r=s["sas"]["R"], l=s["sas"]["L"]),
            vessel(2, "artery", c=s["sat"]["C"]),
            vessel(3, "artery_to_veins", r=s["sat"]["R"] + s["sar"]["R"] + s["scp"]["R"],
                   l=s["sat"]["L"], bc={"outlet": "VEINS"})],
        "junctions": [
            {"junction_name": f"J{i}", "junction_type": "NORMAL_JUNCTION",
             "inlet_vessels": [i], "outlet_vessels": [i + 1]} for i in range(3)],
    }
    result = svzerod.simulate(config)
    sinus = result[result["name"] == "sinus"]
    p_sv = np.asarray(sinus["pressure_in"], dtype=float)[:n]
    ours = rec[:, 4]
    err = np.max(np.abs(p_sv - ours)) / np.max(ours)
    print(f"svZeroDSolver vs cowsim aortic pressure: max rel. difference {err:.2e}")
    assert err < 0.02, err
    assert abs(p_sv.mean() - ours.mean()) / ours.mean() < 0.02
    assert abs(p_sv.max() - ours.max()) / ours.max() < 0.02
    assert abs(p_sv.min() - ours.min()) / ours.min() < 0.02
    # the same LV outflow drives both: the cardiac output is common by construction
    q_sv = np.asarray(sinus["flow_in"], dtype=float)[:n]
    assert abs(q_sv.mean() - rec[:, 18].mean()) / rec[:, 18].mean() < 0.02
