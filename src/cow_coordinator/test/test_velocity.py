"""Velocity indices (cow_coordinator.velocity) on analytic pulses."""
import math

import numpy as np
import pytest

from cow_coordinator.velocity import (foot_time, indices, transit_time, velocity_cm_s,
                                      waveform_block)
from cow_interfaces.topics import PLACES


def test_indices_of_an_analytic_pulse():
    t = np.arange(1000) / 1000
    v = 50.0 + 20.0 * np.sin(2 * np.pi * t)
    w = indices(v)
    assert w["v_mean_cm_s"] == pytest.approx(50.0, abs=1e-12)
    assert w["v_sys_cm_s"] == pytest.approx(70.0, abs=1e-9)
    assert w["v_dia_cm_s"] == pytest.approx(30.0, abs=1e-9)
    assert w["pi"] == pytest.approx(0.8, abs=1e-10)                 # (70 − 30)/50
    assert w["ri"] == pytest.approx(40.0 / 70.0, abs=1e-10)


def _topo(segs):
    """A topology of chained segments n0 → n1 → … with the aortic node n0."""
    nodes = [{"id": f"n{k}"} for k in range(len(segs) + 1)]
    out = [{**s, "from": f"n{k}", "to": f"n{k + 1}"} for k, s in enumerate(segs)]
    return {"segments": out, "nodes": nodes, "aortic_node": "n0"}


def test_velocity_is_flow_over_area_and_reversed_vessels_count_forward():
    assert velocity_cm_s(1.0, 1e-3) == pytest.approx(1.0 / (math.pi * 0.01))   # 31.8 cm/s
    topo = _topo([{"label": "RMCA", "radius_mm": 1.5, "model": "1d"},
                  {"label": "RP1", "radius_mm": 1.0, "model": "0d"},
                  {"label": "XYZ", "radius_mm": 1.0, "model": "0d"}])
    t = np.arange(100) / 100
    q = 2.0 + 1.0 * np.cos(2 * np.pi * t)
    p = np.tile(80.0 + 10.0 * np.cos(2 * np.pi * t), (4, 1))
    block = waveform_block(topo, np.array([q, -q, q]), p, 1.0)
    assert list(block) == ["RMCA", "RP1"]                 # the TCD/PC-MRI vessels, in order
    a = math.pi * 0.15 ** 2
    assert block["RMCA"]["v_mean_cm_s"] == pytest.approx(2.0 / a)
    assert block["RP1"]["v_sys_cm_s"] == pytest.approx(3.0 / (math.pi * 0.01))
    assert block["RP1"]["pi"] == pytest.approx(1.0) and block["RMCA"]["model"] == "1d"
    assert block["RMCA"]["pulse_pressure_mmHg"] == pytest.approx(20.0)
    assert block["RMCA"]["transit_time_s"] == pytest.approx(0.0, abs=1e-12)   # same p as root


def test_the_foot_of_a_shifted_pulse_gives_its_transit_time():
    """A smooth pulse delayed by 23 ms is 23 ms later at its foot (to a fraction of a sample),
    whatever its amplitude; the transit time wraps into [−T/2, T/2)."""
    period, nt = 0.8, 400
    t = np.arange(nt) * period / nt

    def pulse(delay, amp):
        x = ((t - 0.1 - delay) % period) / 0.3
        return 80.0 + amp * np.where(x < 1.0, np.sin(np.pi * x) ** 2, 0.0)

    root = pulse(0.0, 40.0)
    # the tangent at the steepest point (x = 1/4: half the amplitude, slope π·amp/0.3) meets
    # the minimum 0.3/(2π) s before it
    assert foot_time(root, period) == pytest.approx(0.1 + 0.075 - 0.3 / (2 * np.pi), abs=5e-4)
    assert transit_time(pulse(0.023, 25.0), root, period) == pytest.approx(0.023, abs=4e-4)
    assert transit_time(root, pulse(0.023, 25.0), period) == pytest.approx(-0.023, abs=4e-4)
    assert math.isnan(foot_time(np.full(nt, 80.0), period))      # no upstroke: no foot


def test_a_1d_vessel_takes_its_middle_node_waveforms():
    """/cow/network/oned_waveforms rows are the topology's segments marked oned, in order; a 1D
    vessel's v(t) and p(t) are its middle node's U(t) and P(t), a 0D one's stays the 0D cycle
    flow over πr² and the mean of its end nodes' pressures."""
    topo = _topo([{"label": "RICA", "radius_mm": 2.0, "model": "0d"},
                  {"label": "", "radius_mm": 1.0, "model": "1d", "oned": True},
                  {"label": "RMCA", "radius_mm": 1.5, "model": "1d", "oned": True}])
    t = np.arange(200) / 200
    q0d = np.vstack([np.full(200, 4.0), np.full(200, 9.9), np.full(200, 9.9)])
    p0d = np.vstack([np.full(200, 90.0), np.full(200, 80.0), np.full(200, 70.0),
                     np.full(200, 60.0)])
    u_mid = 40.0 + 20.0 * np.sin(2 * np.pi * t)               # cm/s
    p_mid = 75.0 + 12.0 * np.sin(2 * np.pi * t)               # mmHg
    wav = np.ones((2, len(PLACES), 4, 200))                   # row 0: the unlabelled segment
    wav[1, 1, 0], wav[1, 1, 3] = p_mid, u_mid
    block = waveform_block(topo, q0d, p0d, 1.0, wav)
    assert block["RMCA"]["v_mean_cm_s"] == pytest.approx(u_mid.mean(), rel=1e-12)
    assert block["RMCA"]["v_sys_cm_s"] == pytest.approx(u_mid.max(), rel=1e-12)
    assert block["RMCA"]["pi"] == pytest.approx(1.0, rel=1e-12)          # 40/40
    assert block["RMCA"]["pulse_pressure_mmHg"] == pytest.approx(np.ptp(p_mid), rel=1e-12)
    assert block["RMCA"]["waveform"].startswith("1D middle node")
    assert block["RICA"]["v_mean_cm_s"] == pytest.approx(4.0 / (math.pi * 0.04))
    assert block["RICA"]["waveform"].startswith("0D cycle") and block["RICA"]["pi"] == 0.0
    assert block["RICA"]["pulse_pressure_mmHg"] == 0.0
    # without the 1D waveforms (1D off) the 1D vessel falls back on the 0D cycle
    assert waveform_block(topo, q0d, p0d, 1.0)["RMCA"]["v_mean_cm_s"] == pytest.approx(
        9.9 / (math.pi * 0.15 ** 2))


def test_tcd_comparison_reads_the_envelope_band_and_the_implied_ratio():
    from cow_coordinator.velocity import tcd_comparison, tcd_normals

    normals = tcd_normals()
    hen_mca = next(r for r in normals if r[0] == ["RMCA", "LMCA"] and r[3] == "HEN")
    assert hen_mca[1:3] == (58.4, 8.4)
    w = {"RMCA": {"v_mean_cm_s": 40.0, "pi": 0.5, "model": "1d"},
         "BA": {"v_mean_cm_s": 10.0, "pi": 0.5, "model": "0d"}}
    rows = {(r["vessel"], r["source"]): r for r in tcd_comparison(w)}
    assert set(rows) == {("RMCA", "HEN"), ("RMCA", "AAS"), ("BA", "HEN")}
    r = rows[("RMCA", "HEN")]
    assert r["overlaps"] and r["ratio"] == pytest.approx(58.4 / 40.0)
    assert r["model_envelope_cm_s"] == [40.0, 80.0]
    b = rows[("BA", "HEN")]                          # [10, 20] misses 34.9 ± 7.8
    assert not b["overlaps"] and b["ratio"] == pytest.approx(3.49)
