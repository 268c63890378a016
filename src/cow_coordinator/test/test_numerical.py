"""Numerical robustness (issue 7.5): the stenosis sweep 0-99 % in 1 % steps on the default
network gives finite, mass-conserving flows with CAM; a failing solve names what failed."""
import os

import numpy as np
import pytest

from cow_coordinator.steady import solve_steady
from cow_interfaces.errors import NumericalError
from cow_network.loader import load_network
from cow_network.model import NetworkModel, parse_stenoses

NET = load_network(os.path.join(os.path.dirname(__file__), "..", "..", "cow_network",
                                "cow_network", "data", "default_network.json"))
P_MEAN = 96.36      # mmHg, the default waveform's mean


@pytest.fixture(scope="module")
def baseline():
    return solve_steady(NET, P_MEAN)


@pytest.mark.parametrize("segment", ["RP1", "RICA", "LA1", "BA"])
def test_stenosis_sweep_0_to_99_percent(baseline, segment):
    q0 = baseline.mean.outlet_flow
    sink_rows = [NET.segment_index[NET.terminal_segment(k.node).id] for k in NET.sinks]
    flows = []
    for level in range(0, 100):
        sten = parse_stenoses([{"segment": segment, "severity_pct": level, "length_mm": 5.0}])
        r = solve_steady(NET, P_MEAN, q0=q0, cam=True, stenoses=sten)
        q = r.mean.flow
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(r.mean.outlet_pressure)), level
        assert np.all(r.mean.outlet_flow > 0), level
        # what enters the cerebral circulation leaves through the outlets (Eq 1 at the nodes)
        inflow = sum(r.flow(s) for s in ("RICA", "LICA", "RVA", "LVA"))
        assert inflow == pytest.approx(r.mean.outlet_flow.sum(), rel=1e-6), level
        assert np.allclose(q[sink_rows], r.mean.outlet_flow, rtol=1e-9)
        flows.append(abs(r.flow(segment)))
    assert flows[99] < 0.2 * flows[0]           # a 99 % stenosis nearly closes the vessel
    assert flows[0] == pytest.approx(abs(baseline.flow(segment)), rel=1e-6)


def test_cam_not_converging_names_the_outlet(baseline):
    with pytest.raises(NumericalError, match=r"CAM did not converge in 1 iterations .* outlet "):
        solve_steady(NET, 60.0, q0=baseline.mean.outlet_flow, cam=True, max_iterations=1)


def test_inversion_with_non_finite_data_is_named():
    import scipy.sparse as sp

    from cow_inversion.solve import PathFlowProblem
    from cow_inversion.system import PathSystem

    system = PathSystem(sp.csr_matrix(np.eye(2)), np.array([1.0, np.nan]), np.ones(2),
                        np.array([0, 1]), 2, 0, 0)
    with pytest.raises(NumericalError, match="inversion: non-finite data b at row 1"):
        PathFlowProblem(system).solve()


def test_stenosis_model_is_finite_at_every_severity():
    model = NetworkModel(NET, parse_stenoses([{"segment": "RP1", "severity_pct": 99.0}]))
    extra = model.stenosis_extra(np.full(len(NET.segments), 1.0))
    assert np.all(np.isfinite(extra)) and np.all(extra >= 0)
