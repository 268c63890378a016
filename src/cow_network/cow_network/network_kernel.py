"""Compiled time loop of the coupled 1D network (numba; cow_network.oned_network). SI units.

One global CFL step for every 1D segment. A step:

1. the interior of every segment by the two-step Lax–Wendroff sweep of
   :func:`cow_network.oned_kernel._lw_sweep` (each marching group of the solver's node layout
   with its own taper flag);
2. at every segment end, the outgoing Riemann invariant traced back along its characteristic
   (:func:`cow_network.oned_kernel._trace`, friction included): W₂ = u − Φ at an inlet, W₁ = u + Φ
   at an outlet;
3. the node pressures, solved for each connected group of nodes (a junction alone, or nodes
   joined by lumped elements) by Newton on the nodal mass balances

       Σ_ends σ_k Q_k(P_i) + Σ_elements q_e + Q_in,i(t) − Q_out,i(P_i) = 0,

   where an end's flow follows from its invariant and the node's pressure (σ = +1 at a
   segment's outlet, −1 at its inlet; A_k = A_k(P_k) by its tube law, Q_k = A_k (W_k ∓ Φ(A_k)))
   with the end's static pressure P_k = P_i (static continuity) or P_k + ρu_k²/2 = P_i, the
   node's pressure a total pressure (total continuity, at the nodes where two or more
   branches meet: ``oned.junction``), a lumped element's from the implicit Euler step of
   L dq/dt + R q + B|q|q = P_a − P_b (a resistance, an inertance, a Young–Tsai stenosis), and an
   outlet's from its three-element Windkessel R₁–C–R₂ (implicit: q = (P − P*)/R_eff); the root
   (the heart's P_ao) and pressure inlets are known pressures, a flow inlet a known Q_in;
4. the end nodes' states from the node pressures, the elements' and Windkessels' states.

The Newton's last step (below ``NEWTON_TOL``) moves the ends along its linear model, which
closes every node's mass balance exactly (to rounding: the junction balance); the pressure
condition holds to ~10⁻⁷ Pa (each end's area is its tube law at its static pressure, the
static pressure from the total one to first order in a correction of ≲ 10⁻³ Pa).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from cow_network.oned_kernel import (BAD_AREA, BAD_BC, CHECK_EVERY, END, _all_good,
                                     _bad_nodes, _c_phi, _lw_sweep, _max_speed, _node_speeds,
                                     _r_eff, _trace, _traced)
from cow_network.tube_law import area, dpda, phi, wave_speed

E_A0, E_B, E_CMP, E_KC, E_SQ0, N_A0, N_B = END
#: Pa: a Newton correction below this is the last, taken along the linear model: Newton
#: converges quadratically here (the junction balance is smooth in P, the first guess
#: extrapolated from the last three steps: one iteration a step), so the pressure error it
#: leaves is ~ (10⁻³ Pa)² over the pressure scale, 10⁻¹⁰ Pa; the node balances of the linear
#: model are closed exactly
NEWTON_TOL = 1e-3
NEWTON_MAX = 40
#: Pa, iterations, Pa: an end's static pressure from the node's total pressure
#: (:func:`_end_law`); P + ρu²/2 − H is smooth and ~linear in P (the slope 1 ∓ u/c, u/c ≲ 0.1):
#: from the extrapolated kinetic pressure one correction, below TOTAL_LIN applied to first order
TOTAL_TOL = 1e-7
TOTAL_MAX = 20
TOTAL_LIN = 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _end_state(e, p, w, a0, b, cmp, kc, sq0, law, rho, p_ref):
    """(A, u, c, dA/dP) of a segment end (e = 1 its outlet, 0 its inlet) at static pressure p
    with its traced invariant w: A = A(P) by the tube law at the end (its A₀, β, 1/β or A₀/β =
    cmp, √(β/ρ) = kc, √A₀ = sq0; the paper's law with one square root and no division: dA/dP
    = 1/β = cmp), u = W₁ − Φ(A) at an outlet, W₂ + Φ(A) at an inlet."""
    if law == 0:
        a = a0 + (p - p_ref) * cmp
        if a < 1e-6 * a0:
            a = 1e-6 * a0
        sa = math.sqrt(a)
        f = 2.0 * kc * (sa - sq0)
        c = kc * sa
        ap = cmp
    else:
        a = area(law, p, a0, b, p_ref)
        f = phi(law, a, a0, b, rho)
        c = wave_speed(law, a, a0, b, rho)
        ap = 1.0 / dpda(law, a, a0, b)
    u = w - f if e == 1 else w + f
    return a, u, c, ap


@njit(cache=True, inline="always", error_model="numpy")
def _total_correction(e, p, ps, a, u, c, ap, rho):
    """One Newton correction of an end's static pressure ps toward ps + ρu²/2 = p (the node's
    total pressure) from the end's state (A, u, c, dA/dP) at ps: the residual r, δ = −r/s with
    s = 1 ∓ u/c (du/dP = ∓1/(ρc)). Returns (small, lin, ps, A, u, 1/s): small — |r| below
    ``TOTAL_TOL``, nothing moved; lin — δ below ``TOTAL_LIN``, applied to first order (dA = δ
    dA/dP, du = ∓δ/(ρc)): the last; neither — a full step, ps moved: the state is to be
    evaluated at it again. Values chosen by selects, no branch: the junctions' loop over their
    ends compiles to SIMD instructions."""
    sgn = 1.0 if e == 1 else -1.0
    ic = 1.0 / c
    i_s = 1.0 / (1.0 - sgn * u * ic)
    r = ps + 0.5 * rho * u * u - p
    small = abs(r) < TOTAL_TOL
    delta = -r * i_s
    lin = abs(delta) < TOTAL_LIN and not small
    u_new = u - sgn * delta * ic / rho if lin else u
    a_new = a + delta * ap if lin else a
    return small, lin, ps if small else ps + delta, a_new, u_new, i_s


@njit(cache=True, inline="always", error_model="numpy")
def _end_outputs(e, p, ps, a, u, c, ap, i_s, tot):
    """(flow into the node, d/dP of it, area, ρu²/2, d/dP of the area and of ρu²/2) of an end
    in its final state (:func:`_end_law`), by selects."""
    t = tot != 0.0
    q = a * u if e == 1 else -a * u
    d_static = (u - c) * ap if e == 1 else -(u + c) * ap
    return (q, -c * ap if t else d_static, a, p - ps if t else 0.0, ap * i_s if t else ap,
            1.0 - i_s if t else 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def _end_law(e, p, w, a0, b, cmp, kc, sq0, law, rho, p_ref, tot, kin):
    """(flow into the node, d/dP of it, area, ρu²/2, d/dP of the area and of ρu²/2) of a
    segment end (e = 1 its outlet, 0 its inlet) at node pressure p with its traced invariant w
    (:func:`_end_state`). tot = 0: p is the end's static pressure (static continuity); tot = 1:
    p is the node's total pressure H = P + ρu²/2 (total continuity), the end's static P from it
    by Newton on P + ρu(P)²/2 = H from P = H − kin (the kinetic pressure extrapolated from the
    last steps; :func:`_total_correction`), d/dP of it s = 1 ∓ u/c; a correction δ below
    ``TOTAL_LIN`` is the last and is applied to first order (what it leaves in H is
    ~ ρδ²/(ρc)², 10⁻¹³ Pa for the extrapolated kinetic pressure's δ ~ 10⁻³ Pa). The flow's
    derivative in H is −c dA/dP = −A/(ρc) at either end, the area's (dA/dP)/s, the kinetic
    pressure's 1 − 1/s. Scalars only: a call with arrays would count their references on every
    call."""
    ps = p - kin if tot != 0.0 else p
    a, u, c, ap = _end_state(e, ps, w, a0, b, cmp, kc, sq0, law, rho, p_ref)
    i_s = 1.0
    if tot != 0.0:
        for it in range(TOTAL_MAX):
            small, lin, ps, a, u, i_s = _total_correction(e, p, ps, a, u, c, ap, rho)
            if small or lin:
                break
            a, u, c, ap = _end_state(e, ps, w, a0, b, cmp, kc, sq0, law, rho, p_ref)
            if it == TOTAL_MAX - 1:             # no more corrections: 1/s at the last state
                i_s = 1.0 / (1.0 - (1.0 if e == 1 else -1.0) * u * (1.0 / c))
    return _end_outputs(e, p, ps, a, u, c, ap, i_s, tot)


@njit(cache=True, inline="always", error_model="numpy")
def _element_flow(dp, r, lh, bq, q_old):
    """(q, dq/dΔP) of a lumped element after an implicit step: L (q − q_old)/Δt + R q + B|q|q
    = ΔP, with lh = L/Δt."""
    rr = r + lh
    d = dp + lh * q_old
    if bq == 0.0:
        return d / rr, 1.0 / rr
    q = math.copysign((-rr + math.sqrt(rr * rr + 4.0 * bq * abs(d))) / (2.0 * bq), d)
    return q, 1.0 / (rr + 2.0 * bq * abs(q))


@njit(cache=True, inline="always", error_model="numpy")
def _balance(i, pn, traces, par, kin, law, rho, end_ptr, end_ids, out_of, out_g, out_pstar,
             qin):
    """(the net inflow into node i from its segment ends, outlet and inflow; its derivative
    in P_i) at the node pressures pn (the lumped elements' part: :func:`_solve_nodes`)."""
    f, d = 0.0, 0.0
    if out_of[i] >= 0:
        j = out_of[i]
        f -= (pn[i] - out_pstar[j]) * out_g[j]
        d -= out_g[j]
    f += qin[i]
    for m in range(end_ptr[i], end_ptr[i + 1]):
        k = end_ids[m]
        q, dq, _, kin[k], _, _ = _end_law(k % 2, pn[i], traces[k], par[k, 0], par[k, 1],
                                          par[k, 2], par[k, 3], par[k, 4], law, rho,
                                          par[k, 5], par[k, 6], kin[k])
        f += q
        d += dq
    return f, d


@njit(cache=True, inline="always", error_model="numpy")
def _junction_laws(law, rho, sp, jw, jo):
    """Every junction end's law (:func:`_end_law`) with at most one total-pressure correction,
    branch-free (one SIMD loop; the same IEEE operations end by end): sp the ends' constants
    (rows σ, A₀, β, cmp, √(β/ρ), √A₀, P_ref, total-pressure flag), jw their traced invariants
    and node pressures (rows w, p), jo ← (rows) the flow into the node, its derivative in P, the
    area, the kinetic pressure (its first guess in, kept where the end needs more), the
    derivatives of the area and of the kinetic pressure, and 1 where one correction did not
    suffice (:func:`_junction_ends` finishes those)."""
    for j in range(jw.shape[1]):
        e = 1 if sp[0, j] > 0.0 else 0
        a0, b, cmp, kc, sq0, pref, tot = (sp[1, j], sp[2, j], sp[3, j], sp[4, j], sp[5, j],
                                          sp[6, j], sp[7, j])
        p, kin = jw[1, j], jo[3, j]
        t = tot != 0.0
        ps = p - kin if t else p
        a, u, c, ap = _end_state(e, ps, jw[0, j], a0, b, cmp, kc, sq0, law, rho, pref)
        small, lin, ps1, a1, u1, i_s = _total_correction(e, p, ps, a, u, c, ap, rho)
        more = t and not small and not lin
        q, d, area_, k_, da, dk = _end_outputs(e, p, ps1 if t else ps, a1 if t else a,
                                               u1 if t else u, c, ap, i_s, tot)
        jo[0, j], jo[1, j], jo[2, j] = q, d, area_
        jo[3, j] = kin if more else k_
        jo[4, j], jo[5, j], jo[6, j] = da, dk, 1.0 if more else 0.0


@njit(cache=True, error_model="numpy")
def _junction_ends(law, rho, sp, jw, jo):
    """:func:`_junction_laws` with the tube law a constant of its loop (one copy per law),
    then the ends that needed more than one correction by :func:`_end_law` in full."""
    if law == 0:
        _junction_laws(0, rho, sp, jw, jo)
    else:
        _junction_laws(1, rho, sp, jw, jo)
    for j in range(jw.shape[1]):
        if jo[6, j] != 0.0:
            e = 1 if sp[0, j] > 0.0 else 0
            (jo[0, j], jo[1, j], jo[2, j], jo[3, j], jo[4, j],
             jo[5, j]) = _end_law(e, jw[1, j], jw[0, j], sp[1, j], sp[2, j], sp[3, j], sp[4, j],
                                  sp[5, j], law, rho, sp[6, j], sp[7, j], jo[3, j])


@njit(cache=True, error_model="numpy")
def _solve_simple(law, rho, ratio, pn, traces, s_nodes, s_ptr, s_grp, s_end, sp, jw, jo,
                  kin_old, out_of, out_g, out_pstar, qin, flow_out, st):
    """Newton on the pressure of every junction of segment ends alone, all of them at once:
    each iteration one flat pass over their ends (:func:`_junction_ends`; sp, jw, jo as
    there, jo's kinetic pressures kept from step to step; s_grp: each end's junction), then
    per node its balance and step.
    The last step (below ``NEWTON_TOL``) moves the ends along Newton's linear model
    (q + dq/dP δ, A + dA/dP δ), whose node balances it closes exactly: no further pass. Leaves
    the ends' areas (jo row 2) and flows (flow_out) at the final pressures. The kinetic
    pressures' first guess is extrapolated from the last two steps (ratio: this step over the
    last; kin_old: the last step's, shifted). Returns −1, or the node whose Newton did not
    converge."""
    nj = s_end.shape[0]
    q, d, area_out, kin, da, dk = jo[0], jo[1], jo[2], jo[3], jo[4], jo[5]
    for j in range(nj):
        jw[0, j] = traces[s_end[j]]
        k_new = kin[j] + ratio * (kin[j] - kin_old[j])
        kin_old[j] = kin[j]
        kin[j] = k_new
    for it in range(NEWTON_MAX):
        for g in range(s_nodes.shape[0]):
            pg = pn[s_nodes[g]]
            for j in range(s_ptr[g], s_ptr[g + 1]):
                jw[1, j] = pg
        _junction_ends(law, rho, sp, jw, jo)
        worst, worst_node = 0.0, -1
        for g in range(s_nodes.shape[0]):
            i = s_nodes[g]
            f, dd = qin[i], 0.0
            if out_of[i] >= 0:
                o = out_of[i]
                f -= (pn[i] - out_pstar[o]) * out_g[o]
                dd -= out_g[o]
            for j in range(s_ptr[g], s_ptr[g + 1]):
                f += q[j]
                dd += d[j]
            step = -f / dd
            st[g] = step
            pn[i] += step
            if not abs(step) <= worst:
                worst, worst_node = abs(step), i
        if worst < NEWTON_TOL:
            for j in range(nj):                 # the ends at the final pressures
                sg = st[s_grp[j]]
                q[j] += d[j] * sg
                area_out[j] += da[j] * sg
                kin[j] += dk[j] * sg
                flow_out[j] = sp[0, j] * q[j]
            return -1
    return max(worst_node, 0)


@njit(cache=True, error_model="numpy")
def _solve_nodes(comp_ptr, comp_nodes, pos, pn, known, traces, ends_c, kin, law, rho,
                 end_ptr, end_ids, el_ptr, el_ids, el_a, el_b, el_r, el_lh, el_bq, el_q,
                 out_of, out_g, out_pstar, qin, jac, res):
    """Newton on the node pressures of every component (``known[i]``: a node of given
    pressure; ``jac``, ``res``: work arrays of the largest component's size). Returns −1, or a
    node of the component whose Newton did not converge."""
    for c in range(comp_ptr.shape[0] - 1):
        lo, hi = comp_ptr[c], comp_ptr[c + 1]
        m = hi - lo
        if m == 1 and el_ptr[comp_nodes[lo] + 1] == el_ptr[comp_nodes[lo]]:
            i = comp_nodes[lo]                  # a junction of segment ends alone
            done = False
            for it in range(NEWTON_MAX):
                f, d = _balance(i, pn, traces, ends_c, kin, law, rho, end_ptr, end_ids, out_of,
                                out_g, out_pstar, qin)
                step = -f / d
                pn[i] += step
                if abs(step) < NEWTON_TOL:
                    done = True
                    break
            if not done:
                return i
            continue
        done = False
        for it in range(NEWTON_MAX):
            for r_ in range(m):
                for c_ in range(m):
                    jac[r_, c_] = 0.0
            for r_ in range(m):
                i = comp_nodes[lo + r_]
                f, d = _balance(i, pn, traces, ends_c, kin, law, rho, end_ptr, end_ids, out_of,
                                out_g, out_pstar, qin)
                res[r_] = f
                jac[r_, r_] += d
                for t in range(el_ptr[i], el_ptr[i + 1]):
                    e = el_ids[t]
                    a, b = el_a[e], el_b[e]
                    other = b if a == i else a
                    dp = pn[a] - pn[b]
                    q, dq = _element_flow(dp, el_r[e], el_lh[e], el_bq[e], el_q[e])
                    sgn = -1.0 if a == i else 1.0           # q runs from a to b
                    res[r_] += sgn * q
                    jac[r_, r_] -= dq
                    if not known[other]:
                        jac[r_, pos[other]] += dq
            _gauss(jac, res, m)                 # res ← J⁻¹ res
            big = 0.0
            for r_ in range(m):
                pn[comp_nodes[lo + r_]] -= res[r_]
                big = max(big, abs(res[r_]))
            if big < NEWTON_TOL:
                done = True
                break
        if not done:
            return comp_nodes[lo]
    return -1


@njit(cache=True, error_model="numpy")
def _gauss(a, x, m):
    """x ← a⁻¹ x for the leading m × m block (Gaussian elimination, partial pivoting; a is
    overwritten): the components are a few nodes, and numpy's solve would allocate."""
    for col in range(m):
        piv = col
        for r in range(col + 1, m):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if piv != col:
            for c in range(m):
                a[col, c], a[piv, c] = a[piv, c], a[col, c]
            x[col], x[piv] = x[piv], x[col]
        d = a[col, col]
        for r in range(col + 1, m):
            f = a[r, col] / d
            if f != 0.0:
                for c in range(col, m):
                    a[r, c] -= f * a[col, c]
                x[r] -= f * x[col]
    for r in range(m - 1, -1, -1):
        acc = x[r]
        for c in range(r + 1, m):
            acc -= a[r, c] * x[c]
        x[r] = acc / a[r, r]


@njit(cache=True, error_model="numpy")
def _step_laws(dt, el_l, el_lh, out_c, out_r1, out_r2, out_pv, out_reff, out_g, out_a, out_b):
    """What depends on Δt alone (computed when it changes): each element's L/Δt, each
    Windkessel's implicit law q = (P − P*)/R_eff over the step, R_eff = R₁ + k/m (k = Δt/C,
    m = 1 + k/R₂), P* = (P_c + k P_v/R₂)/m = a P_c + b; a resistance R₁ + R₂ without C
    (P* = P_v); g = 1/R_eff."""
    for e in range(el_l.shape[0]):
        el_lh[e] = el_l[e] / dt
    for j in range(out_c.shape[0]):
        if out_c[j] > 0.0:
            kk = dt / out_c[j]
            im = 1.0 / (1.0 + kk / out_r2[j])
            out_reff[j] = out_r1[j] + kk * im
            out_a[j] = im
            out_b[j] = kk * out_pv[j] / out_r2[j] * im
        else:
            out_reff[j] = out_r1[j] + out_r2[j]
            out_a[j] = 0.0
            out_b[j] = out_pv[j]
        out_g[j] = 1.0 / out_reff[j]


@njit(cache=True, inline="always", error_model="numpy")
def _boundaries(w, k0, k1, pn, p_nodes, p_row, ptab, q_nodes, q_row, qtab, qin, out_pc, out_a,
                out_b, out_pstar):
    """What the step's end (t + Δt, at the fraction w between the samples k0 and k1) imposes:
    the known pressures (p_nodes) and the inflows (q_nodes), linear between samples, and each
    Windkessel's P* from its compliance pressure (:func:`_step_laws`)."""
    for m in range(p_nodes.shape[0]):
        i = p_nodes[m]
        r_ = p_row[i]
        pn[i] = ptab[r_, k0] + w * (ptab[r_, k1] - ptab[r_, k0])
    for m in range(q_nodes.shape[0]):
        i = q_nodes[m]
        r_ = q_row[i]
        qin[i] = qtab[r_, k0] + w * (qtab[r_, k1] - qtab[r_, k0])
    for j in range(out_pc.shape[0]):
        out_pstar[j] = out_a[j] * out_pc[j] + out_b[j]


@njit(cache=True, inline="always", error_model="numpy")
def _first_guess(dt, dt_old, dt_old2, nodes, pn, p_old, p_old2):
    """The Newton's first guess at the unknown node pressures: those of the last three steps
    extrapolated to t + Δt (quadratic, Lagrange in time; linear, then constant, at the
    start); p_old, p_old2 shift by one step."""
    l0, l1, l2 = 1.0, 0.0, 0.0
    if dt_old2 > 0.0:
        h, h1, h2 = dt, dt_old, dt_old2
        l0 = (h + h1) * (h + h1 + h2) / (h1 * (h1 + h2))
        l1 = -h * (h + h1 + h2) / (h1 * h2)
        l2 = h * (h + h1) / ((h1 + h2) * h2)
    elif dt_old > 0.0:
        l0, l1 = 1.0 + dt / dt_old, -dt / dt_old
    for c_ in range(nodes.shape[0]):
        i = nodes[c_]
        guess = l0 * pn[i] + l1 * p_old[i] + l2 * p_old2[i]
        p_old2[i] = p_old[i]
        p_old[i] = pn[i]
        pn[i] = guess


@njit(cache=True, inline="always", error_model="numpy")
def _elements_and_outlets(dt, pn, el_a, el_b, el_r, el_lh, el_bq, el_q, v_el, out_node, out_c,
                          out_r1, out_reff, out_g, out_pstar, out_pc, out_q, v_out):
    """The lumped elements' and outlets' flows at the new node pressures (their volumes over
    the step by the trapezoid rule), each Windkessel's compliance pressure at t + Δt:
    P* + q Δt/(C (1 + Δt/(R₂C)))."""
    for e in range(el_a.shape[0]):
        q_new, _ = _element_flow(pn[el_a[e]] - pn[el_b[e]], el_r[e], el_lh[e], el_bq[e],
                                 el_q[e])
        v_el[e] += 0.5 * (el_q[e] + q_new) * dt
        el_q[e] = q_new
    for j in range(out_node.shape[0]):
        q = (pn[out_node[j]] - out_pstar[j]) * out_g[j]
        v_out[j] += 0.5 * (out_q[j] + q) * dt
        out_q[j] = q
        if out_c[j] > 0.0:
            out_pc[j] = out_pstar[j] + q * (out_reff[j] - out_r1[j])


@njit(cache=True, inline="always", error_model="numpy")
def _sample(k, dts, A, Q, lo, n, dx, kr, rho, pn, el_q, out_q, seg_s, node_s, el_s, out_s,
            rint):
    """Sample k of the cycle: every segment's inlet, middle and outlet A, Q, the node
    pressures, element and outlet flows; Σ R_eff Δt_k of every segment."""
    for s in range(lo.shape[0]):
        mid = lo[s] + (n[s] - 1) // 2
        h = lo[s] + n[s] - 1
        seg_s[s, 0, k], seg_s[s, 1, k] = A[lo[s]], Q[lo[s]]
        seg_s[s, 2, k], seg_s[s, 3, k] = A[mid], Q[mid]
        seg_s[s, 4, k], seg_s[s, 5, k] = A[h], Q[h]
        rint[s] += _r_eff(A, lo[s], n[s], dx[s], kr, rho) * dts
    for i in range(pn.shape[0]):
        node_s[i, k] = pn[i]
    for e in range(el_q.shape[0]):
        el_s[e, k] = el_q[e]
    for j in range(out_q.shape[0]):
        out_s[j, k] = out_q[j]


@njit(cache=True, inline="always", error_model="numpy")
def _uniform_traces(law, eo, et, dt, kr, rho, traces):
    """Every end's outgoing invariant (:func:`cow_network.oned_kernel._trace`) as if its
    neighbour had the end's tube law — exact for every end of an untapered segment — from
    eo (rows: A, Q of the end node, A, Q of its neighbour at t_n) and et (rows: σ, Δx, A₀, β,
    √(β/ρ), √A₀); 1/A = 1/eo as the sweep computes it."""
    for k in range(eo.shape[1]):
        ae, qe, an, qn = eo[0, k], eo[1, k], eo[2, k], eo[3, k]
        a0, b, kc, sq0 = et[2, k], et[3, k], et[4, k], et[5, k]
        i0, i1 = 1.0 / ae, 1.0 / an
        c0, f0 = _c_phi(law, ae, math.sqrt(ae), a0, b, rho, kc, sq0)
        _, f1 = _c_phi(law, an, math.sqrt(an), a0, b, rho, kc, sq0)
        traces[k] = _traced(qe * i0, c0, f0, i0, qn * i1, f1, i1, et[0, k], dt, dt / et[1, k],
                            kr)


@njit(cache=True, error_model="numpy")
def _end_traces(law, eo, et, tapered, dt, kr, rho, par, traces):
    """Step 2: every end's outgoing invariant traced back along its characteristic. The ends
    in one branch-free loop per tube law (:func:`_uniform_traces`: SIMD instructions, the same
    IEEE operations end by end), then those of tapered segments again, mapped to the end's
    tube (:func:`cow_network.oned_kernel._trace`)."""
    if law == 0:
        _uniform_traces(0, eo, et, dt, kr, rho, traces)
    else:
        _uniform_traces(1, eo, et, dt, kr, rho, traces)
    for m in range(tapered.shape[0]):
        k = tapered[m]
        ae, an = eo[0, k], eo[2, k]
        traces[k] = _trace(ae, eo[1, k], 1.0 / ae, math.sqrt(ae), an, eo[3, k], 1.0 / an,
                           et[0, k], dt, dt / et[1, k], law, par, k % 2, k // 2, rho, kr)


@njit(cache=True, inline="always", error_model="numpy")
def _interior_and_traces(dt, A, Q, inv, idx, cbn, a0, b, lo, n, g_lo, g_hi, g_tap, par,
                         law, rho, kr, end_at, nb_at, eo, et, tapered, q_mid0, traces, f2w,
                         sw):
    """Steps 1–2: every end's and middle's state at t_n kept (eo, q_mid0), the interior of
    every marching group by the Lax–Wendroff sweep, then every end's outgoing invariant traced
    back along its characteristic from the t_n state (:func:`_end_traces`)."""
    for kk_ in range(end_at.shape[0]):
        eo[0, kk_], eo[1, kk_] = A[end_at[kk_]], Q[end_at[kk_]]
        eo[2, kk_], eo[3, kk_] = A[nb_at[kk_]], Q[nb_at[kk_]]
    for s in range(lo.shape[0]):
        q_mid0[s] = Q[lo[s] + (n[s] - 1) // 2]
    for g in range(g_lo.shape[0]):
        _lw_sweep(A[g_lo[g]:g_hi[g] + 1], Q[g_lo[g]:g_hi[g] + 1], inv[g_lo[g]:g_hi[g] + 1],
                  idx[g_lo[g]:g_hi[g] + 1], cbn[g_lo[g]:g_hi[g] + 1],
                  a0[g_lo[g]:g_hi[g] + 1], b[g_lo[g]:g_hi[g] + 1], g_tap[g] != 0, dt, kr,
                  rho, law, f2w[g_lo[g]:g_hi[g] + 1], sw[g_lo[g]:g_hi[g] + 1])
    _end_traces(law, eo, et, tapered, dt, kr, rho, par, traces)


@njit(cache=True, inline="always", error_model="numpy")
def _other_ends(pn, end_node, traces, ends_c, kin, simple_end, end_at, law, rho, A, Q):
    """The end nodes not at a junction of ends alone at t + Δt, from their node's pressure
    (:func:`_end_law`)."""
    for kk_ in range(end_at.shape[0]):
        if simple_end[kk_]:
            continue
        q, _, a, kin[kk_], _, _ = _end_law(kk_ % 2, pn[end_node[kk_]], traces[kk_],
                                           ends_c[kk_, 0], ends_c[kk_, 1], ends_c[kk_, 2],
                                           ends_c[kk_, 3], ends_c[kk_, 4], law, rho,
                                           ends_c[kk_, 5], ends_c[kk_, 6], kin[kk_])
        A[end_at[kk_]] = a
        Q[end_at[kk_]] = q if kk_ % 2 == 1 else -q


@njit(cache=True, inline="always", error_model="numpy")
def _volumes(dt, Q, lo, n, eo, q_mid0, pn, v_seg, p_int):
    """The step's volumes through every segment's inlet, middle and outlet (trapezoid rule)
    and ∫P dt of every node."""
    for s in range(lo.shape[0]):
        h = lo[s] + n[s] - 1
        mid = lo[s] + (n[s] - 1) // 2
        v_seg[s, 0] += 0.5 * (eo[1, 2 * s] + Q[lo[s]]) * dt
        v_seg[s, 1] += 0.5 * (q_mid0[s] + Q[mid]) * dt
        v_seg[s, 2] += 0.5 * (eo[1, 2 * s + 1] + Q[h]) * dt
    for i in range(pn.shape[0]):
        p_int[i] += pn[i] * dt


@njit(cache=True, nogil=True, error_model="numpy")
def run_network(A, Q, inv, idx, cbn, a0, b, lo, n, dx, p_ref, g_lo, g_hi, g_tap, par,
                end_node, end_tot, law, rho, kr, cfl, t_period, nt,
                pn, known, p_row, ptab, q_row, qtab,
                s_nodes, s_ptr, s_end,
                comp_ptr, comp_nodes, pos, end_ptr, end_ids, el_ptr, el_ids, el_a, el_b, el_r,
                el_l, el_bq, el_q, out_node, out_r1, out_c, out_r2, out_pv, out_pc, out_q,
                seg_s, node_s, el_s, out_s, v_seg, v_el, v_out, p_int, rint, balance, steps,
                status):
    """One period of the coupled network (see the module docstring). State in/out: A, Q (node
    arrays), pn (node pressures: the Newton's first guess), el_q (element flows), out_pc
    (Windkessel compliance pressures), out_q (outlet flows). Samples at t_k = kT/nt: seg_s (segments × 6 × nt: A, Q
    at the inlet, middle and outlet), node_s (nodes × nt), el_s (elements × nt), out_s
    (outlets × nt); integrals over every step: v_seg (segments × 3: ∫Q dt at the inlet,
    middle, outlet), v_el, v_out, p_int (∫P dt per node), rint (Σ R_eff Δt_k); balance: the
    largest |Σ flows into a node| / Σ|flows| of any step. The junctions of segment ends alone
    (s_nodes; their ends s_end in s_ptr order, whose constants are gathered into a flat table
    s_par: σ, then the ends' rows of ends_c) are solved together (:func:`_solve_simple`), the
    other components (comp_ptr, comp_nodes) one by one
    (:func:`_solve_nodes`); end_tot[k] = 1: end k's node pressure is a total pressure
    (:func:`_end_law`)."""
    ns = lo.shape[0]
    nn = pn.shape[0]
    ne = el_a.shape[0]
    no = out_node.shape[0]
    ends = 2 * ns
    eo = np.empty((4, ends))                    # t_n: A, Q of the end node and its neighbour
    et = np.empty((6, ends))                    # per end: σ, Δx, A₀, β, √(β/ρ), √A₀
    is_tap = np.zeros(ends, np.bool_)          # the ends whose neighbour has another tube law
    for kk_ in range(ends):
        s, e = kk_ // 2, kk_ % 2
        et[0, kk_], et[1, kk_] = (1.0 if e == 1 else -1.0), dx[s]
        et[2, kk_], et[3, kk_] = par[E_A0, e, s], par[E_B, e, s]
        et[4, kk_], et[5, kk_] = par[E_KC, e, s], par[E_SQ0, e, s]
        is_tap[kk_] = par[N_A0, e, s] != par[E_A0, e, s] or par[N_B, e, s] != par[E_B, e, s]
    tapered = np.flatnonzero(is_tap)
    speed = np.empty(A.shape[0])                # |u| + c per node (the CFL step's scan)
    f2w, sw = np.empty(A.shape[0]), np.empty(A.shape[0])   # the sweep's work arrays
    traces = np.zeros(ends)
    out_of = np.full(nn, -1, np.int64)
    for j in range(no):
        out_of[out_node[j]] = j
    out_reff = np.empty(no)
    out_g = np.empty(no)
    out_a, out_b = np.empty(no), np.empty(no)
    p_nodes = np.flatnonzero(known)
    q_nodes = np.flatnonzero(q_row >= 0)
    dt_laws = -1.0                              # the Δt of _step_laws' values
    out_pstar = np.empty(no)
    qin = np.zeros(nn)
    el_lh = np.empty(ne)
    end_at = np.empty(ends, np.int64)           # end → its node index in the segment arrays
    nb_at = np.empty(ends, np.int64)            # end → its neighbour's index
    q_mid0 = np.empty(ns)
    ends_c = np.empty((ends, 7))                # per end: A₀, β, cmp, √(β/ρ), √A₀, P_ref,
    for kk_ in range(ends):                     # total-pressure flag
        s, e = kk_ // 2, kk_ % 2
        ends_c[kk_, 0], ends_c[kk_, 1] = par[E_A0, e, s], par[E_B, e, s]
        ends_c[kk_, 2], ends_c[kk_, 3] = par[E_CMP, e, s], par[E_KC, e, s]
        ends_c[kk_, 4], ends_c[kk_, 5] = par[E_SQ0, e, s], p_ref[s]
        ends_c[kk_, 6] = end_tot[kk_]
    s_par = np.empty((8, s_end.shape[0]))       # the junctions alone: one column per end
    for j in range(s_end.shape[0]):
        s_par[0, j] = 1.0 if s_end[j] % 2 == 1 else -1.0
        for r_ in range(7):
            s_par[1 + r_, j] = ends_c[s_end[j], r_]
    p_old = pn.copy()                           # node pressures one and two steps back: the
    p_old2 = pn.copy()                          # Newton's first guess extrapolates them
    dt_old, dt_old2 = 0.0, 0.0
    msize = 1
    for c_ in range(comp_ptr.shape[0] - 1):
        msize = max(msize, comp_ptr[c_ + 1] - comp_ptr[c_])
    jac = np.zeros((msize, msize))
    res = np.zeros(msize)
    nj = s_end.shape[0]
    jw = np.empty((2, nj))                      # the junctions' ends: w, node pressure
    jo = np.zeros((7, nj))                      # their laws (_junction_ends); row 3: their
                                                # kinetic pressures ρu²/2 (the total-pressure
                                                # Newton's first guess)
    f_s = np.empty(nj)
    st_s = np.empty(s_nodes.shape[0])
    kin = np.zeros(ends)                        # the other ends' kinetic pressures
    kin_s_old = np.zeros(nj)                    # the junctions' of the step before (their
                                                # extrapolation)
    simple_end = np.zeros(ends, np.bool_)
    for j in range(nj):
        simple_end[s_end[j]] = True
    s_grp = np.empty(nj, np.int64)              # the junction of each of their ends
    for g in range(s_nodes.shape[0]):
        for j in range(s_ptr[g], s_ptr[g + 1]):
            s_grp[j] = g
    all_nodes = np.concatenate((s_nodes, comp_nodes))
    for s in range(ns):
        end_at[2 * s], nb_at[2 * s] = lo[s], lo[s] + 1
        end_at[2 * s + 1], nb_at[2 * s + 1] = lo[s] + n[s] - 1, lo[s] + n[s] - 2
    s_at = np.empty(nj, np.int64)               # the junctions' ends' nodes in the arrays
    for j in range(nj):
        s_at[j] = end_at[s_end[j]]
    dts = t_period / nt
    i_dts = nt / t_period
    eps = 1e-12 * t_period
    t, k, nstep = 0.0, 0, 0
    dt_cfl = 0.0
    w = 0.0
    while True:
        if k < nt and t >= k * dts - eps:
            _sample(k, dts, A, Q, lo, n, dx, kr, rho, pn, el_q, out_q, seg_s, node_s, el_s,
                    out_s, rint)
            k += 1
            continue
        if t >= t_period - eps:
            break
        if nstep % CHECK_EVERY == 0:
            _node_speeds(A, Q, a0, b, law, rho, speed)
            dt_cfl = 1e300
            for s in range(ns):
                lam = _max_speed(speed, lo[s], lo[s] + n[s] - 1)
                dt_cfl = min(dt_cfl, 0.95 * cfl * dx[s] / lam)
        t_next = k * dts if k < nt else t_period
        dt = min(dt_cfl, t_next - t)
        w = (t + dt) * i_dts - (k - 1)          # position in the current sample interval
        k0 = (k - 1) % nt
        k1 = k % nt
        if dt != dt_laws:
            _step_laws(dt, el_l, el_lh, out_c, out_r1, out_r2, out_pv, out_reff, out_g, out_a,
                       out_b)
            dt_laws = dt
        _boundaries(w, k0, k1, pn, p_nodes, p_row, ptab, q_nodes, q_row, qtab, qin, out_pc,
                    out_a, out_b, out_pstar)
        _interior_and_traces(dt, A, Q, inv, idx, cbn, a0, b, lo, n, g_lo, g_hi, g_tap,
                             par, law, rho, kr, end_at, nb_at, eo, et, tapered, q_mid0, traces,
                             f2w, sw)
        _first_guess(dt, dt_old, dt_old2, all_nodes, pn, p_old, p_old2)
        dt_old2, dt_old = dt_old, dt
        ratio = dt / dt_old2 if nstep >= 2 else 0.0     # this step over the last
        bad = _solve_simple(law, rho, ratio, pn, traces, s_nodes, s_ptr, s_grp, s_end, s_par,
                            jw, jo, kin_s_old, out_of, out_g, out_pstar, qin, f_s, st_s)
        if bad >= 0:
            status[0], status[1] = BAD_BC, bad
            return
        for j in range(nj):                     # their ends at t + Δt
            A[s_at[j]] = jo[2, j]
            Q[s_at[j]] = f_s[j]
        bad = _solve_nodes(comp_ptr, comp_nodes, pos, pn, known, traces, ends_c, kin, law, rho,
                        end_ptr, end_ids, el_ptr, el_ids, el_a, el_b, el_r, el_lh, el_bq, el_q,
                        out_of, out_g, out_pstar, qin, jac, res)
        if bad >= 0:
            status[0], status[1] = BAD_BC, bad
            return
        _other_ends(pn, end_node, traces, ends_c, kin, simple_end, end_at, law, rho, A, Q)
        _elements_and_outlets(dt, pn, el_a, el_b, el_r, el_lh, el_bq, el_q, v_el, out_node,
                              out_c, out_r1, out_reff, out_g, out_pstar, out_pc, out_q, v_out)
        _volumes(dt, Q, lo, n, eo, q_mid0, pn, v_seg, p_int)
        if nstep % CHECK_EVERY == 0:
            worst = _node_imbalance(pn, known, end_ptr, end_ids, el_ptr, el_ids, el_a, el_q,
                                    out_of, out_g, out_pstar, qin, Q, end_at)
            if worst > balance[0]:
                balance[0] = worst
            if not _all_good(A, Q):
                for s in range(ns):
                    if _bad_nodes(A, Q, lo[s], n[s]):
                        status[0] = BAD_AREA
                        status[1] = s
                        return
        t += dt
        nstep += 1
    steps[0] = nstep
    for s in range(ns):
        if _bad_nodes(A, Q, lo[s], n[s]):
            status[0] = BAD_AREA
            status[1] = s


@njit(cache=True, error_model="numpy")
def _node_imbalance(pn, known, end_ptr, end_ids, el_ptr, el_ids, el_a, el_q, out_of, out_g,
                    out_pstar, qin, Q, end_at):
    """The largest |Σ flows into a node| / Σ |flows| over the nodes of unknown pressure, with
    the end nodes', elements' and outlets' flows just set."""
    worst = 0.0
    for i in range(pn.shape[0]):
        if known[i]:
            continue
        tot, mag = qin[i], abs(qin[i])
        for m in range(end_ptr[i], end_ptr[i + 1]):
            kk = end_ids[m]
            q = Q[end_at[kk]] if kk % 2 == 1 else -Q[end_at[kk]]
            tot += q
            mag += abs(q)
        for t in range(el_ptr[i], el_ptr[i + 1]):
            e = el_ids[t]
            q = -el_q[e] if el_a[e] == i else el_q[e]
            tot += q
            mag += abs(q)
        if out_of[i] >= 0:
            j = out_of[i]
            q = (pn[i] - out_pstar[j]) * out_g[j]
            tot -= q
            mag += abs(q)
        if mag > 0.0 and abs(tot) / mag > worst:
            worst = abs(tot) / mag
    return worst
