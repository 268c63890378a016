"""1D solver on tapered segments: A₀(x) and β(x) follow the radius profile (Eq 8 with the
taper source of cow_network.oned.taper_coefficients)."""
import math

import numpy as np
import pytest

from cow_network.oned import OneDSolver
from cow_network.taper import tapered_resistance
from cow_interfaces.units import ML_M3, MMHG_PA, RES_MMHG_S_ML

RHO, MU, E = 1050.0, 0.0045, 1.6e6
L, R_IN, R_OUT = 0.06, 2.0e-3, 1.2e-3
KNOTS = [(0.0, R_IN), (L, R_OUT)]
R_EQ = (L / sum(ds * (r0 * r0 + r0 * r1 + r1 * r1) / (3 * r0 ** 3 * r1 ** 3)
                for (s0, r0), (s1, r1) in [(KNOTS[0], KNOTS[1])] for ds in [s1 - s0])) ** 0.25


def tapered(law, knots=KNOTS, r=R_EQ):
    return OneDSolver([L], [r], [E], [0.25 * r], RHO, MU, law, dx_max=1e-3, cfl=0.9,
                      tapers=[knots])


def settle(s, p_in, p_out, cycles, nt=10, period=0.5):
    s.set_reference_pressure(0.5 * (p_in + p_out))
    s.set_state_from_pressure(0.5 * (p_in + p_out))
    ptab = np.array([[p_in] * nt, [p_out] * nt])
    for _ in range(cycles):
        cyc = s.run_cycle(period, nt, ptab, [0], [1])
    return cyc


def test_reference_area_and_wall_follow_the_taper():
    s = tapered("paper")
    sl = s.segment_slice(0)
    x = np.arange(s.n[0]) * s.dx[0]
    r = R_IN + (R_OUT - R_IN) * x / L
    assert np.allclose(s.node_a0[sl], math.pi * r ** 2, rtol=1e-14)
    # β ∝ h/A₀^{3/2} with h/r constant: β ∝ r⁻²
    assert np.allclose(s.node_b[sl] * r ** 2, s.node_b[sl][0] * R_IN ** 2, rtol=1e-12)


@pytest.mark.parametrize("law,tol", [("paper", 1e-12), ("sqrt", 1e-4)])
@pytest.mark.parametrize("p_rest", [10000.0, 15000.0])
def test_tapered_tube_at_rest_stays_at_rest(law, tol, p_rest):
    """Equal pressure at both ends, away from the reference pressure (so A(x) ≠ A₀(x)): no
    flow. The pressure-gradient form of Eq 8 holds the paper's law at rest to rounding; the √A
    law's half-node pressure is exact only to O(Δx²). (The conservative form with a source for
    the x-dependence of A₀ and β drove 1 % of the 10 mmHg flow through this tube.)"""
    s = tapered(law)
    s.set_reference_pressure(12000.0)
    s.set_state_from_pressure(p_rest)
    ptab = np.full((2, 10), p_rest)
    for _ in range(3):
        cyc = s.run_cycle(0.5, 10, ptab, [0], [1])
    q_scale = 10 * MMHG_PA / (tapered_resistance(KNOTS, MU) * MMHG_PA / ML_M3)  # 10 mmHg
    assert np.max(np.abs(s.Q[s.segment_slice(0)])) < tol * q_scale
    assert np.max(np.abs(cyc.q_mid)) < tol * q_scale


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_steady_flow_through_a_taper(law):
    """Steady flow: the pressure drop is the viscous ∫ 8πμQ/A² dx (the cycle's R_eff, Eq 9)
    plus the convective ρQ²/2 (1/A_out² − 1/A_in²) of the steady momentum balance, and at this
    low flow it is Eq 1 integrated over the taper within 2 % (the convective part is 1.1 %)."""
    dp = 10.0
    s = tapered(law)
    cyc = settle(s, 12000.0 + dp / 2, 12000.0 - dp / 2, 8)
    q = cyc.q_mid[0, -1]
    assert np.allclose(cyc.q_in[0], q, rtol=1e-6) and np.allclose(cyc.q_out[0], q, rtol=1e-6)
    a_in, a_out = s.A[s.lo[0]], s.A[s.lo[0] + s.n[0] - 1]
    balance = q * cyc.r_eff[0] + 0.5 * RHO * q * q * (1 / a_out ** 2 - 1 / a_in ** 2)
    assert balance == pytest.approx(dp, rel=2e-3)
    r_eq1 = tapered_resistance(KNOTS, MU) * MMHG_PA / ML_M3          # Pa·s/m³
    assert q * r_eq1 == pytest.approx(dp, rel=2e-2)        # the convective term: 1.1 %


@pytest.mark.parametrize("dp,tol", [(5.0, 0.01), (20.0, 0.03)])
def test_steady_flow_through_a_short_steep_nozzle(dp, tol):
    """A 3.8 mm segment narrowing from 0.63 to 0.31 mm in four cells (4.8°, below
    oned.taper_max_angle_deg), where the convective ρQ²/2 (1/A_out² − 1/A_in²) is 48–71 % of
    the drop: the steady flow balances the drop (to 0.2 and 2.4 %). Before the tapered ends
    traced their invariant at the neighbour's total pressure, and the sweep stepped the
    momentum with the gradient of P/ρ + u²/2, the balance was 1.20 and 1.31 of the drop: a
    spurious pump ∝ Q² that made a coupled network of such segments run away in cycle 1."""
    r_in, r_out, length = 0.63e-3, 0.31e-3, 3.8e-3
    r = 0.5 * (r_in + r_out)
    s = OneDSolver([length], [r], [E], [0.1 * r], RHO, MU, "paper", dx_max=1e-3, min_cells=2,
                   cfl=0.9, tapers=[[(0.0, r_in), (length, r_out)]])
    assert s.n[0] == 5
    cyc = settle(s, 12000.0 + dp * MMHG_PA / 2, 12000.0 - dp * MMHG_PA / 2, 20, period=0.2)
    q = cyc.q_mid[0, -1]
    assert np.allclose(cyc.q_in[0], q, rtol=1e-6) and np.allclose(cyc.q_out[0], q, rtol=1e-6)
    a_in, a_out = s.A[s.lo[0]], s.A[s.lo[0] + s.n[0] - 1]
    kinetic = 0.5 * RHO * q * q * (1 / a_out ** 2 - 1 / a_in ** 2)
    assert kinetic > 0.4 * dp * MMHG_PA
    assert q * cyc.r_eff[0] + kinetic == pytest.approx(dp * MMHG_PA, rel=tol)


def test_a_taper_of_equal_radii_is_the_uniform_segment():
    """A 'taper' of equal radii takes the pressure-gradient path of the sweep; it is the
    conservative path's uniform segment up to rounding of the same discretisation."""
    r = 1.5e-3
    uniform = OneDSolver([L], [r], [E], [0.25 * r], RHO, MU, dx_max=1e-3)
    flat = OneDSolver([L], [r], [E], [0.25 * r], RHO, MU, dx_max=1e-3,
                      tapers=[[(0.0, r), (L, r)]])
    assert flat.tap[0] == 1 and uniform.tap[0] == 0
    assert np.array_equal(flat.node_a0, uniform.node_a0)
    t = np.arange(50) / 50
    ptab = np.array([12000 + 800 * np.sin(2 * np.pi * t), np.full(50, 11500.0)])
    last = []
    for s in (uniform, flat):
        s.set_reference_pressure(11800.0)
        s.set_state_from_pressure(11800.0)
        s.run_cycle(0.8, 50, ptab, [0], [1])
        last.append(s.run_cycle(0.8, 50, ptab, [0], [1]))
    scale = np.max(np.abs(last[0].q_mid))
    assert np.max(np.abs(last[0].q_mid - last[1].q_mid)) < 1e-4 * scale
    assert np.allclose(uniform.A, flat.A, rtol=1e-9)


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_pulsatile_taper_conserves_mass_over_a_periodic_cycle(law):
    s = tapered(law)
    s.set_reference_pressure(12000.0)
    s.set_state_from_pressure(12000.0)
    nt = 100
    t = np.arange(nt) / nt
    ptab = np.array([12000 + 1500 * np.sin(2 * np.pi * t) ** 2, np.full(nt, 11800.0)])
    for _ in range(12):
        cyc = s.run_cycle(0.8, nt, ptab, [0], [1])
    assert abs(cyc.v_in[0] - cyc.v_out[0]) < 1e-3 * abs(cyc.v_in[0])
    assert abs(cyc.v_mid[0] - cyc.v_in[0]) < 1e-3 * abs(cyc.v_in[0])


def test_taper_agrees_with_a_staircase_of_uniform_segments():
    """An independent discretisation: the taper as 30 uniform 2 mm pieces (each of its own
    equivalent radius) joined at junctions in the coupled network (cow_network.network_kernel,
    total-pressure junctions), stepped in the conservative form. The pulsatile cycle's inflow
    agrees with the tapered segment's within 1 % at every sample."""
    from cow_network.loader import parse_network
    from cow_network.model import NetworkModel
    from cow_network.oned_network import OneDNetwork
    from cow_network.options import oned_options

    nt, period = 100, 0.8
    t = np.arange(nt) / nt
    p_in = 11801 + 2 * np.sin(np.pi * t) ** 2
    pieces = 30
    edges = np.linspace(0.0, L, pieces + 1)
    radii = [(ds / (ds * (r0 * r0 + r0 * r1 + r1 * r1) / (3 * r0 ** 3 * r1 ** 3))) ** 0.25
             for ds, r0, r1 in zip(np.diff(edges), np.interp(edges[:-1], [0, L], [R_IN, R_OUT]),
                                   np.interp(edges[1:], [0, L], [R_IN, R_OUT]))]
    doc = {"format": "cowsim.network/2", "name": "staircase",
           "units": {"length": "m", "radius": "m", "wall_thickness": "m",
                     "youngs_modulus": "Pa", "pressure": "Pa", "resistance": "Pa*s/m^3"},
           "blood": {"density": RHO, "viscosity": MU}, "reference_pressure": 11800.0,
           "aortic_node": "n0", "nodes": [{"id": f"n{k}"} for k in range(pieces + 1)],
           "segments": [{"id": f"p{k}", "from": f"n{k}", "to": f"n{k + 1}", "length": L / pieces,
                         "radius": r, "youngs_modulus": E, "wall_thickness": 0.25 * r}
                        for k, r in enumerate(radii)],
           "sources": ["p0"],
           "sinks": [{"node": f"n{pieces}", "territory": "RMCA",      # ~ a pressure of 11800 Pa
                      "model": {"kind": "resistance", "R": 1e3, "P_v": 11800.0}}]}
    net = parse_network(doc, "<staircase>")
    stairs = OneDNetwork(NetworkModel(net, []), oned_options(
        {"mode": "network", "reference": "network", "dx_max_mm": 2.0 / 3, "lumped_below_mm": 0.0}))
    stairs.initialize(np.full(pieces + 1, 11801.0 / MMHG_PA), np.zeros(pieces), [0.0], [0.0])
    taper = OneDSolver([L], [R_EQ], [E], [0.25 * R_EQ], RHO, MU, dx_max=2e-3 / 3,
                       tapers=[KNOTS])
    taper.set_reference_pressure(11800.0)
    taper.set_state_from_pressure(11801.0)
    ptab = np.array([p_in, np.full(nt, 11800.0)])
    for _ in range(4):
        a = stairs.run_cycle(period, p_in / MMHG_PA, [0.0], [0.0], [1e3 / RES_MMHG_S_ML],
                             [11800.0 / MMHG_PA])
        b = taper.run_cycle(period, nt, ptab, [0], [1])
    q_in = a.seg[0, 1] * ML_M3              # mL/s → m³/s
    q_out = a.seg[-1, 5] * ML_M3
    scale = np.max(np.abs(b.q_in[0]))
    assert np.max(np.abs(q_in - b.q_in[0])) < 0.01 * scale
    assert np.max(np.abs(q_out - b.q_out[0])) < 0.01 * scale
    assert a.v_seg[0, 0] * ML_M3 == pytest.approx(b.v_in[0], rel=5e-3)
