"""The coupled network kernel's branch-free loops over its ends (cow_network.network_kernel) give
the scalar laws' numbers bit for bit, end by end — the junction pass against ``_end_law``
(total and static ends, inlets and outlets, ends that need more than one total-pressure
correction), the traces against ``_trace`` (untapered and tapered ends), the CFL scan and the
area check against their per-node definitions — on random states of both tube laws."""
import math

import numpy as np
import pytest
from numba import njit

from cow_network import network_kernel as NK
from cow_network import oned_kernel as K
from cow_network.tube_law import LAWS, beta, compliance

RHO = 1060.0
MMHG = 133.322


def _ends(law, n, rng, far=False):
    """n segment ends of random tubes at physiological states: their constants sp (rows σ, A₀,
    β, cmp, √(β/ρ), √A₀, P_ref, total flag), invariants and node pressures jw, first guesses
    of the kinetic pressure — within 10⁻² Pa of each end's own (as the kernel's extrapolation
    from the last steps gives it), or (``far``) off by up to 2 kPa, so that one correction is
    not enough."""
    r0 = rng.uniform(0.5e-3, 6e-3, n)
    a0 = math.pi * r0 ** 2
    b = beta(law, rng.uniform(0.2e6, 1.6e6, n), 0.1 * r0, a0)
    pref = rng.uniform(0.0, 10.0 * MMHG, n)
    sgn = rng.choice([-1.0, 1.0], n)
    tot = rng.choice([0.0, 1.0], n)
    p = pref + rng.uniform(60.0, 140.0, n) * MMHG
    a = np.array([K.area(law, p[j], a0[j], b[j], pref[j]) for j in range(n)])
    u = rng.uniform(-0.8, 0.8, n)
    phi = np.array([K.phi(law, a[j], a0[j], b[j], RHO) for j in range(n)])
    w = np.where(sgn > 0, u + phi, u - phi)
    cmp = np.array([compliance(law, a0[j], b[j]) for j in range(n)])
    sp = np.vstack([sgn, a0, b, cmp, np.sqrt(b / RHO), np.sqrt(a0), pref, tot])
    own = np.array([NK._end_law(1 if sgn[j] > 0 else 0, p[j], w[j], a0[j], b[j], cmp[j],
                                sp[4, j], sp[5, j], law, RHO, pref[j], 1.0,
                                0.5 * RHO * u[j] ** 2)[3] for j in range(n)])
    kin = own + (rng.uniform(-2000.0, 2000.0, n) if far else rng.uniform(-1e-2, 1e-2, n))
    return sp, np.vstack([w, p]), kin


@pytest.mark.parametrize("law", ["paper", "sqrt"])
@pytest.mark.parametrize("far", [False, True])
def test_the_junction_pass_is_the_scalar_end_law(law, far):
    code = LAWS[law]
    sp, jw, kin = _ends(code, 400, np.random.default_rng(7 + far), far)
    jo = np.zeros((7, sp.shape[1]))
    jo[3] = kin
    NK._junction_ends(code, RHO, sp, jw, jo)
    more = 0
    for j in range(sp.shape[1]):
        e = 1 if sp[0, j] > 0 else 0
        want = NK._end_law(e, jw[1, j], jw[0, j], sp[1, j], sp[2, j], sp[3, j], sp[4, j],
                           sp[5, j], code, RHO, sp[6, j], sp[7, j], kin[j])
        assert tuple(jo[:6, j]) == want, j
        more += jo[6, j] != 0.0
    # started far off, the total-pressure ends take the scalar path; near their own kinetic
    # pressure, none does
    n_total = int(sp[7].sum())
    assert (more > 0.9 * n_total) if far else (more == 0)


@njit
def _scalar_traces(law, eo, et, dt, kr, rho, par):
    out = np.empty(eo.shape[1])
    for k in range(eo.shape[1]):
        ae, an = eo[0, k], eo[2, k]
        out[k] = K._trace(ae, eo[1, k], 1.0 / ae, math.sqrt(ae), an, eo[3, k], 1.0 / an,
                          et[0, k], dt, dt / et[1, k], law, par, k % 2, k // 2, rho, kr)
    return out


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_the_trace_pass_is_the_scalar_trace_at_every_end(law):
    """Every end of 100 segments, a third of them tapered (the neighbour's A₀ and β differ):
    the SIMD pass with the tapered ends redone equals ``_trace`` end by end."""
    code, rng, ns = LAWS[law], np.random.default_rng(3), 100
    ends = 2 * ns
    par = np.empty((len(K.END), 2, ns))
    eo, et = np.empty((4, ends)), np.empty((6, ends))
    tapered = []
    for k in range(ends):
        s, e = k // 2, k % 2
        r0 = rng.uniform(0.5e-3, 5e-3)
        a0 = math.pi * r0 ** 2
        b = float(beta(code, 0.8e6, 0.1 * r0, a0))
        a0n, bn = (a0 * 1.1, b * 0.95) if s % 3 == 0 else (a0, b)
        if s % 3 == 0:
            tapered.append(k)
        par[:, e, s] = a0, b, compliance(code, a0, b), math.sqrt(b / RHO), math.sqrt(a0), a0n, bn
        p = rng.uniform(60.0, 140.0) * MMHG
        ae = K.area(code, p, a0, b, 0.0)
        an = K.area(code, p * rng.uniform(0.98, 1.02), a0n, bn, 0.0)
        eo[:, k] = ae, ae * rng.uniform(-0.5, 0.5), an, an * rng.uniform(-0.5, 0.5)
        et[:, k] = (1.0 if e == 1 else -1.0), rng.uniform(0.3e-3, 1e-3), a0, b, \
            math.sqrt(b / RHO), math.sqrt(a0)
    dt, kr = 2e-5, 8.0 * math.pi * 3.5e-3 / RHO
    got = np.empty(ends)
    NK._end_traces(code, eo, et, np.array(tapered, np.int64), dt, kr, RHO, par, got)
    want = _scalar_traces(code, eo, et, dt, kr, RHO, par)
    assert np.array_equal(got, want)
    # without redoing them, the tapered ends' invariants would be other numbers
    plain = np.empty(ends)
    NK._end_traces(code, eo, et, np.zeros(0, np.int64), dt, kr, RHO, par, plain)
    assert not np.array_equal(plain[tapered], want[tapered])
    assert np.array_equal(np.delete(plain, tapered), np.delete(want, tapered))


@pytest.mark.parametrize("law", ["paper", "sqrt"])
def test_the_cfl_scan_and_the_area_check_are_their_definitions(law):
    code, rng, n = LAWS[law], np.random.default_rng(5), 1000
    a0 = math.pi * rng.uniform(0.5e-3, 5e-3, n) ** 2
    b = np.array([beta(code, 0.8e6, 1e-4, x) for x in a0], float)
    A = a0 * rng.uniform(0.9, 1.2, n)
    Q = A * rng.uniform(-1.0, 1.0, n)
    lam = np.empty(n)
    K._node_speeds(A, Q, a0, b, code, RHO, lam)
    c = np.array([K.wave_speed(code, A[j], a0[j], b[j], RHO) for j in range(n)])
    assert np.array_equal(lam, np.abs(Q / A) + c)
    assert K._max_speed(lam, 100, 199) == np.max(lam[100:200])
    assert K._all_good(A, Q)
    for bad_a, bad_q in ((0.0, 1.0), (-1e-9, 1.0), (1e-6, math.nan), (1e-6, math.inf)):
        A2, Q2 = A.copy(), Q.copy()
        A2[637], Q2[637] = bad_a, bad_q
        assert not K._all_good(A2, Q2)
        assert K._bad_nodes(A2, Q2, 600, 100) and not K._bad_nodes(A2, Q2, 0, 600)
    # a NaN speed is never the maximum (the area check reports the node)
    lam[150] = math.nan
    assert K._max_speed(lam, 100, 199) == np.nanmax(lam[100:200])
