"""The dynamic CAM (cow_cam.dynamic): at rest it is the steady CAM's set-point; after a step in
pressure it returns toward its flow with the lag; impaired beds stay passive."""
import numpy as np
import pytest

from cow_cam.conversions import beds_from_topology
from cow_cam.dynamic import DynamicCam
from cow_network.build import model_for
from cow_network.conversions import outlets


@pytest.fixture(scope="module")
def network():
    model, _ = model_for({"network": "default"})
    return model, beds_from_topology(outlets(model.net))


def test_at_rest_the_dynamic_state_is_the_set_point(network):
    model, beds = network
    dyn = DynamicCam(model, beds, 90.0)
    tr = dyn.run(np.full(40, 90.0), 0.5)
    assert np.allclose(tr.outlet_flow, dyn.q0[None, :], rtol=1e-9)
    assert np.allclose(tr.compliance, beds.C_a0[None, :], rtol=1e-12)


def test_a_pressure_step_is_corrected_by_the_lag_and_impaired_beds_follow_pressure(network):
    model, beds = network
    p = np.r_[np.full(10, 90.0), np.full(400, 75.0)]
    active = DynamicCam(model, beds, 90.0).run(p, 0.5)
    passive = DynamicCam(model, beds, 90.0, impaired=True).run(p, 0.5)
    cam = ~beds.impaired                    # the autoregulated beds (not the ECAs' fixed ones)
    q_a, q_p = active.outlet_flow[:, cam].sum(axis=1), passive.outlet_flow[:, cam].sum(axis=1)
    assert q_p[-1] / q_p[0] == pytest.approx(q_p[11] / q_p[0], rel=1e-9)   # passive: no recovery
    assert q_p[-1] / q_p[0] < 0.85
    assert q_a[-1] / q_a[0] > 0.95          # regulated back near its flow within 200 s
    assert np.all(active.compliance[-1][cam] > beds.C_a0[cam])     # by dilating the arterioles
    assert np.array_equal(active.compliance[-1][~cam], beds.C_a0[~cam]) and np.any(~cam)
    # the lag: halfway back after a few time constants' fraction, not at once
    back = (q_a - q_a[11]) / (q_a[-1] - q_a[11])
    assert back[12] < 0.5 < back[11 + int(2 * 20.0 / 0.5)]
