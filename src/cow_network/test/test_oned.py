"""1D solver (Eq 8): analytic and numerical checks."""
import math

import numpy as np
import pytest

from cow_network import oned_kernel as K
from cow_network.oned import OneDSolver
from cow_network.tube_law import LAWS, beta

RHO, MU = 1050.0, 0.0045


def tube(L, r, E=1.6e6, h_ratio=0.25, law="paper", dx=1e-3, mu=MU, min_cells=10):
    s = OneDSolver([L], [r], [E], [h_ratio * r], RHO, mu, law, dx_max=dx, min_cells=min_cells,
                   cfl=0.9)
    return s


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_steady_poiseuille(law):
    """Steady flow through one segment: ΔP = 8 μ L Q / (π r⁴) within 1 %."""
    L, r, p_mean, dp = 0.05, 1.0e-3, 12000.0, 40.0
    s = tube(L, r, law=law)
    s.set_reference_pressure(p_mean)
    s.set_state_from_pressure(p_mean)
    nt = 10
    ptab = np.array([[p_mean + dp / 2] * nt, [p_mean - dp / 2] * nt])
    for _ in range(6):                                   # viscous time ρr²/8μ ≈ 0.03 s
        cyc = s.run_cycle(0.5, nt, ptab, [0], [1])
    q = cyc.q_mid[0, -1]
    assert np.allclose(cyc.q_in[0], q, rtol=1e-5) and np.allclose(cyc.q_out[0], q, rtol=1e-5)
    expected = 8 * MU * L * q / (math.pi * r ** 4)
    assert abs(dp - expected) / dp < 0.01


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_linear_wave_speed(law):
    """A small pressure pulse travels at c = √(A/ρ · dP/dA) within 1 %."""
    L, r, E = 2.0, 2e-3, 0.2e6
    s = tube(L, r, E=E, law=law, mu=1e-9)
    p_ref = 10000.0
    s.set_reference_pressure(p_ref)
    s.set_state_from_pressure(p_ref)
    a0 = math.pi * r * r
    b = beta(LAWS[law], E, 0.25 * r, a0)
    dpda = b if law == "paper" else b / (2 * a0 * math.sqrt(a0))
    c = math.sqrt(a0 / RHO * dpda)
    T, nt, t0, tau = 0.8, 8000, 0.05, 0.006
    t = np.arange(nt) * T / nt
    pulse = p_ref + 10.0 * np.exp(-((t - t0) / tau) ** 2)
    cyc = s.run_cycle(T, nt, np.array([pulse, np.full(nt, p_ref)]), [0], [1])
    a = cyc.a_mid[0]
    k = int(np.argmax(a[: int((t0 + 1.5 * (L / 2) / c) / T * nt)]))
    y0, y1, y2 = a[k - 1], a[k], a[k + 1]                # parabolic peak interpolation
    t_peak = (k + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) * T / nt
    x_mid = (s.n[0] - 1) // 2 * s.dx[0]
    c_num = x_mid / (t_peak - t0)
    assert abs(c_num - c) / c < 0.01, (c_num, c)


def _pulse_state(n_cells, L=0.4, r=1e-3):
    s = tube(L, r, E=0.4e6, dx=L / n_cells, min_cells=n_cells)
    p_ref = 10000.0
    s.set_reference_pressure(p_ref)
    s.set_state_from_pressure(p_ref)
    x = np.arange(s.n[0]) * s.dx[0]
    s.A[:] = s.a0[0] * (1 + 0.02 * np.exp(-((x - L / 2) / 0.02) ** 2))
    return s, x, p_ref


def test_second_order_convergence():
    """A smooth pulse (not reaching the ends): error vs a fine solution falls ~4× per halving."""
    T = 0.008
    sols = {}
    for n in (50, 100, 200, 1600):
        s, x, p_ref = _pulse_state(n)
        s.run_cycle(T, 1, np.full((1, 1), p_ref), [0], [0])
        sols[n] = (x, s.A.copy())
    xf, af = sols[1600]
    err = {}
    for n in (50, 100, 200):
        x, a = sols[n]
        err[n] = np.sqrt(np.mean((a - np.interp(x, xf, af)) ** 2))
    order1 = math.log2(err[50] / err[100])
    order2 = math.log2(err[100] / err[200])
    assert order1 > 1.7 and order2 > 1.7, (order1, order2)


def test_negative_area_is_reported():
    s = tube(0.05, 1e-3)
    s.set_reference_pressure(10000.0)
    s.set_state_from_pressure(10000.0)
    s.A[s.n[0] // 2] = -1.0
    from cow_interfaces.errors import NumericalError
    with pytest.raises(NumericalError, match="segment '0'"):
        s.run_cycle(0.1, 10, np.full((1, 10), 10000.0), [0], [0])


def test_periodic_distance_of_a_geometric_sequence():
    from cow_network.openbf import periodic_distance
    d = [0.5 ** k for k in range(1, 8)]             # remaining Σ_{k>7} 0.5^k = 0.5^7
    assert periodic_distance(d) == pytest.approx(0.5 ** 7, rel=1e-12)
    assert periodic_distance(d[:1]) == math.inf
    assert periodic_distance([1.0, 2.0]) == math.inf     # not converging


def test_boileau_common_carotid_periodic():
    from cow_network.openbf import case_path, run_case
    res = run_case(case_path("cca"))
    row = res.table()[0]
    assert res.periodic_error < 1e-6 and res.cycles < 30
    assert 60 < row["P_min_mmHg"] < row["P_mean_mmHg"] < row["P_max_mmHg"] < 160
    assert 80 < row["P_mean_mmHg"] < 120
    assert res.mass_error < 1e-5


def test_boileau_aortic_bifurcation_periodic_and_mass_conserving():
    """Through the coupled network's kernel: periodic to 10⁻⁶; at every step the junction
    conserves the end-node flows to 10⁻⁹ of the largest (its Newton solve stops at 10⁻³ Pa);
    the cycle-mean volume fluxes of the daughters add up to the parent's within 10⁻⁶ (what is
    left is each segment's own ∫Q_in − ∫Q_out: the characteristic treatment of its ends)."""
    from cow_network.openbf import case_path, run_case
    res = run_case(case_path("ibif"))
    rows = {r["segment"]: r for r in res.table()}
    assert res.periodic_error < 1e-6
    for r in rows.values():
        assert 50 < r["P_min_mmHg"] < r["P_mean_mmHg"] < r["P_max_mmHg"] < 180
    assert res.junction_balance < 1e-9
    assert res.mass_error < 1e-5
    # symmetric daughters share the parent's mean flow
    assert rows["d1"]["Q_mean_ml_s"] == pytest.approx(rows["d2"]["Q_mean_ml_s"], rel=1e-9)
    assert rows["d1"]["Q_mean_ml_s"] + rows["d2"]["Q_mean_ml_s"] == pytest.approx(
        rows["parent"]["Q_mean_ml_s"], rel=1e-6)


def test_wave_speed_formula_matches_kernel():
    for law, code in LAWS.items():
        a0, b = 3e-6, beta(code, 1.6e6, 2.5e-4, 3e-6)
        for a in (0.9 * a0, a0, 1.2 * a0):
            h = 1e-9 * a
            dp = (K.pressure(code, a + h, a0, b, 0.0) - K.pressure(code, a - h, a0, b, 0.0)) / (2 * h)
            assert K.wave_speed(code, a, a0, b, RHO) == pytest.approx(math.sqrt(a / RHO * dp),
                                                                      rel=1e-6)
            # Φ' = c / A
            dphi = (K.phi(code, a + h, a0, b, RHO) - K.phi(code, a - h, a0, b, RHO)) / (2 * h)
            assert dphi == pytest.approx(K.wave_speed(code, a, a0, b, RHO) / a, rel=1e-5)


def test_cfl_groups_cover_each_segment_once_within_spread_and_size():
    from cow_network.oned import cfl_groups
    rng = np.random.default_rng(3)
    dt_ref = 10.0 ** rng.uniform(-5.5, -4.5, 400)
    cells = rng.integers(10, 120, 400)
    cells[7] = 600                                   # longer than a group: alone
    order, ptr, cost = cfl_groups(dt_ref, cells, max_cells=256, spread=1.1)
    assert sorted(order.tolist()) == list(range(400))
    costs = []
    for g in range(len(ptr) - 1):
        seg = order[ptr[g]:ptr[g + 1]]
        assert dt_ref[seg].max() <= 1.1 * dt_ref[seg].min()
        assert cells[seg].sum() <= 256 or len(seg) == 1
        costs.append((cells[seg].sum() + 10 * len(seg)) / dt_ref[seg].min())
    assert np.allclose(cost, costs) and costs == sorted(costs, reverse=True)


def _pulsed(lengths, radii, cycles=2):
    m = len(lengths)
    s = OneDSolver(lengths, radii, [1.6e6] * m, [0.25 * r for r in radii], RHO, MU, cfl=0.9)
    nt, T = 40, 0.2
    t = np.arange(nt) / nt
    p = np.empty((2 * m, nt))
    p[:m] = 12000.0 + 1500.0 * np.sin(2 * np.pi * t)[None, :] + 150.0
    p[m:] = 12000.0 + 1500.0 * np.sin(2 * np.pi * t - 0.4)[None, :]
    s.set_reference_pressure(12000.0)
    s.set_state_from_pressure(12000.0)
    for _ in range(cycles):
        cyc = s.run_cycle(T, nt, p, np.arange(m), np.arange(m, 2 * m))
    return s, cyc


def test_grouped_segments_match_each_segment_marching_alone():
    """Grouping is local time stepping by groups: a segment alone in its group gives the bits
    of the same segment in a solver of its own; segments that share a group (a step up to 10 %
    below their own limit) agree with their solo runs to the scheme's accuracy."""
    # wall ∝ radius: about the same wave speed everywhere; Δx = L/10 below 10 mm sets the step
    lengths = [0.030, 0.031, 0.032, 0.004, 0.006]
    radii = [1.5e-3, 1.2e-3, 1.8e-3, 1.0e-3, 2.0e-3]
    s, cyc = _pulsed(lengths, radii)
    groups = [sorted(s.order[s.group_ptr[g]:s.group_ptr[g + 1]].tolist())
              for g in range(len(s.group_ptr) - 1)]
    assert [0, 1, 2] in groups and [3] in groups and [4] in groups
    for k in range(len(lengths)):
        _, alone = _pulsed([lengths[k]], [radii[k]])
        if [k] in groups:
            assert np.array_equal(cyc.q_mid[k], alone.q_mid[0])
        else:
            scale = np.abs(alone.q_mid[0]).max()
            assert np.abs(cyc.q_mid[k] - alone.q_mid[0]).max() < 1e-3 * scale
        assert cyc.v_in[k] == pytest.approx(alone.v_in[0], rel=1e-3)


_THREADS_SCRIPT = """
import hashlib, numba, sys
sys.path.insert(0, {here!r})
from test_oned import _pulsed
s, cyc = _pulsed([0.030, 0.012, 0.050, 0.004, 0.021, 0.006],
                 [1.5e-3, 1.2e-3, 1.8e-3, 1.0e-3, 2.0e-3, 1.4e-3])
h = hashlib.sha256()
for a in (cyc.q_in, cyc.q_out, cyc.q_mid, cyc.a_mid, s.A, s.Q):
    h.update(a.tobytes())
print(numba.get_num_threads(), len(s.group_ptr) - 1, h.hexdigest())
"""


def test_the_parallel_kernel_gives_the_same_bits_on_one_thread_and_two():
    """The 1D groups march in parallel (prange, shared out by cost among numba's threads): the
    numbers are the same bit for bit whatever the thread count (make test runs its processes
    on one thread each; a user's run takes every core)."""
    import os
    import subprocess
    import sys

    script = _THREADS_SCRIPT.format(here=os.path.dirname(os.path.abspath(__file__)))
    out = {}
    for n in ("1", "2"):
        env = dict(os.environ, NUMBA_NUM_THREADS=n)
        p = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        threads, groups, digest = p.stdout.split()
        assert threads == n and int(groups) >= 2          # work to share between two threads
        out[n] = digest
    assert out["1"] == out["2"]
