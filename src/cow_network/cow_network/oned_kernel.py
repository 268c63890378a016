"""Compiled kernels of the 1D solver (numba). SI units.

Scheme: two-step (Richtmyer) Lax–Wendroff on the conservative form of Eq 8,
U = (A, Q), F = (Q, Q²/A + B(A)), S = (0, −K_R Q/A), K_R = 8πμ/ρ — second order in space and
time, conservative in the interior. The N+1 nodes of a segment are x_i = i·Δx; the end nodes
come from the boundary conditions, each closed by the outgoing Riemann invariant (W₂ = u − Φ at
the inlet, W₁ = u + Φ at the outlet) traced back along its characteristic to time t_n and
interpolated between the end node and its neighbour. A tapered segment (A₀ and β per node)
is stepped with Eq 8's pressure gradient instead of ∂B/∂x (:func:`_lw_sweep`).

Boundary types (per segment end):
  0 pressure P(t) from a periodic table (the 0D nodal pressure: the multiscale coupling)
  1 flow Q(t) from a periodic table (a tapered segment's end its flow enters, a flow inlet)
  2 three-element Windkessel R₁–C–R₂ to P_out
Segments joined at their ends by junctions are the coupled network's
(cow_network.network_kernel), which uses this module's sweep and characteristic trace.
A segment may carry a lumped stenosis ΔP = a Q + b |Q| Q (Eq 11 excess) at its distal end.

One time loop, ``_march``, advances a group of segments that are consecutive in the node
arrays over one period on the group's CFL step: per step one Lax–Wendroff sweep over all the
group's nodes, then both end nodes of every segment (for a group whose ends are all 0D
pressures, the multiscale coupling, in one loop compiled to SIMD instructions:
``_pressure_ends``). ``run_independent`` marches the groups, each on its own step (local time
stepping by group; groups in parallel).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from cow_network.tube_law import area, area_c, compliance, dpda, phi, pressure, wave_speed

P_TYPE, Q_TYPE, WK_TYPE = 0, 1, 2
#: Newton iterations of a flow boundary's area (:func:`_solve_area`) before the bracketed solve
NEWTON_AREA_MAX = 12
OK, BAD_AREA, BAD_BC = 0, 1, 2
#: rows of the end table par[row, end, j] of a marching group (end 0 inlet, 1 outlet; j the
#: segment's place in the group): the end node's A₀, β, compliance, √(β/ρ), √A₀, then its
#: neighbour's A₀, β (equal to the end's but for a tapered segment)
END = (E_A0, E_B, E_CMP, E_KC, E_SQ0, N_A0, N_B) = tuple(range(7))
# No LLVM fast-math, not even FMA contraction: with it the machine code numba compiles afresh
# and the code it loads from its cache round differently (last bits), so the first run after
# a change would differ from later ones and from --single-process. No measurable speed cost
# (measured side by side before the step was inlined: 2.53x real time on one core either way).
FAST = False
#: the tapered ends' mapping of the neighbour to the end's tube (:func:`_trace`): Newton from
#: the area at the same static pressure, which is off by the kinetic pressure's change over one
#: cell; relative to |P + ρu²/2| + 1 Pa
TRACE_MAP_MAX = 6
TRACE_MAP_TOL = 1e-12
CHECK_EVERY = 16        # steps between wave-speed scans and NaN/area checks


@njit(cache=True, fastmath=FAST, inline="always", error_model="numpy")
def _node_flux(law, cb, a, q):
    """(1/A, F₂ = Q²/A + B(A), Q/A) at a node or half node; B = cb A² (law 0) or
    cb A^{3/2} (law 1)."""
    inv = 1.0 / a
    return inv, q * q * inv + (cb * a * a if law == 0 else cb * a * math.sqrt(a)), q * inv


@njit(cache=True, fastmath=FAST, inline="always", error_model="numpy")
def _fluxes(law, cbn, a, q, inv, f2, s):
    """inv ← 1/A, f2 ← F₂ = Q²/A + B(A), s ← Q/A at every node (:func:`_node_flux`)."""
    for i in range(a.shape[0]):
        inv[i], f2[i], s[i] = _node_flux(law, cbn[i], a[i], q[i])


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _node_fluxes(law, cbn, a, q, inv, f2, s):
    """:func:`_fluxes` with the tube law a constant of the loop (one copy per law): a SIMD
    loop, the same IEEE operations node by node."""
    if law == 0:
        _fluxes(0, cbn, a, q, inv, f2, s)
    else:
        _fluxes(1, cbn, a, q, inv, f2, s)


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _lw_sweep(a, q, inv, idx, cbn, a0, b, taper, dt, kr, rho, law, f2, s):
    """Two-step (Richtmyer) Lax–Wendroff update of the inner nodes 1 .. N-2 of node arrays
    a, q holding consecutive segments (views; idx = 1/Δx of each node's segment, 1/m; cbn its
    flux coefficient cb, B = cb A² (law 0) or cb A^{3/2} (law 1)), in one sweep:

        U*_{i+½} = ½(U_i + U_{i+1}) − Δt/(2Δx) (F_{i+1} − F_i) + Δt/4 (S_i + S_{i+1})
        U_i ← U_i − Δt/Δx (F*_{i+½} − F*_{i−½}) + Δt/2 (S*_{i−½} + S*_{i+½})

    with F = (Q, Q²/A + B), S = (0, −K_R Q/A). Node i is updated as soon as half node i+½ is
    known (its old value is no longer needed), so the half-node values stay in registers. The
    "half node" between the last node of a segment and the first of the next is meaningless,
    and so are the two end nodes it updates: the boundary conditions overwrite every end node
    (their t_n values are saved before the sweep). inv ← 1/A at t_n at every node (the
    characteristic traces use it). Indices start at 0 (views): no negative-index handling.

    ``taper`` (a tapered segment among them: A₀ = a0 and β = b vary from node to node): the
    momentum equation is stepped with the pressure gradient instead of ∂B/∂x — B(A) = ∫A dP/dA
    dA/ρ is the pressure force only where A₀ and β are constant; with them varying the
    conservative form needs a source for their x-dependence, and its discrete imbalance drives
    a flow through a tube at rest. With ∂(Q²/A)/∂x = u ∂Q/∂x + A ∂(u²/2)/∂x, Eq 8 is
    ∂Q/∂t + u ∂Q/∂x + A ∂H/∂x = −K_R Q/A, H = P/ρ + u²/2:

        Q*_{i+½} = ½(Q_i + Q_{i+1}) − Δt/(2Δx) (ū Q|_i^{i+1} + Ā H|_i^{i+1}) + …
        Q_i ← Q_i − Δt/Δx (ū* Q*|_{i−½}^{i+½} + Ā* H*|_{i−½}^{i+½}) + …

    (ū, Ā the means of the two nodes', H* from the tube law at the half node with the mean A₀
    and the harmonic mean β: at rest, P uniform, the law-0 half-node pressure is exactly the
    nodes'), so a uniform pressure drives no flow, and in steady flow H falls by the friction
    alone — stepping [Q²/A] and Ā P| apart left a discrete Bernoulli deficit, a pump ∝ Q² in a
    short steep nozzle (docs/model.md, tapered segments). The uniform case keeps the
    conservative form, its arithmetic unchanged; its nodes' fluxes come first, in a loop of
    their own (:func:`_node_fluxes`, into the work arrays f2 and s), which compiles to SIMD
    instructions."""
    qd = 0.25 * dt * kr
    fd = 0.5 * dt * kr
    if not taper:
        _node_fluxes(law, cbn, a, q, inv, f2, s)
        qm = fm = sm = 0.0                   # Q*, F*₂, Q*/A* at the previous half node
        for i in range(a.shape[0] - 1):
            r = dt * idx[i]
            hr = 0.5 * r
            a1, a2, q1, q2 = a[i], a[i + 1], q[i], q[i + 1]
            ah = 0.5 * (a1 + a2) - hr * (q2 - q1)
            qh = 0.5 * (q1 + q2) - hr * (f2[i + 1] - f2[i]) - qd * (s[i] + s[i + 1])
            _, fh, sh = _node_flux(law, cbn[i], ah, qh)
            if i > 0:
                a[i] = a1 - r * (qh - qm)
                q[i] = q1 + (-r * (fh - fm) - fd * (sm + sh))
            qm, fm, sm = qh, fh, sh
        return
    ir = 1.0 / rho                           # tapered: H = P/ρ + u²/2 at nodes, half nodes
    a1 = a[0]
    q1 = q[0]
    i1, _, s1 = _node_flux(law, cbn[0], a1, q1)
    h1 = pressure(law, a1, a0[0], b[0], 0.0) * ir + 0.5 * s1 * s1
    inv[0] = i1
    qm = sm = am = hm = 0.0                  # Q*, Q*/A*, A*, H* at the previous half node
    for i in range(a.shape[0] - 1):
        r = dt * idx[i]
        hr = 0.5 * r
        a2 = a[i + 1]
        q2 = q[i + 1]
        i2, _, s2 = _node_flux(law, cbn[i + 1], a2, q2)
        inv[i + 1] = i2
        ah = 0.5 * (a1 + a2) - hr * (q2 - q1)
        h2 = pressure(law, a2, a0[i + 1], b[i + 1], 0.0) * ir + 0.5 * s2 * s2
        qh = (0.5 * (q1 + q2)
              - hr * (0.5 * (s1 + s2) * (q2 - q1) + 0.5 * (a1 + a2) * (h2 - h1))
              - qd * (s1 + s2))
        bh = 2.0 / (1.0 / b[i] + 1.0 / b[i + 1])
        sh = qh / ah
        hh = pressure(law, ah, 0.5 * (a0[i] + a0[i + 1]), bh, 0.0) * ir + 0.5 * sh * sh
        if i > 0:
            a[i] = a1 - r * (qh - qm)
            q[i] = q1 + (-r * (0.5 * (sm + sh) * (qh - qm) + 0.5 * (am + ah) * (hh - hm))
                         - fd * (sm + sh))
        qm, sm, am, hm, h1 = qh, sh, ah, hh, h2
        a1, q1, s1 = a2, q2, s2


@njit(cache=True, inline="always", error_model="numpy")
def _c_phi(law, a, sa, a0, b, rho, kc, sq0):
    """(c, Φ) at area a with sa = √a; for the paper's law, with kc = √(β/ρ) and sq0 = √A₀,
    no further square root: c = kc √A, Φ = 2 kc (√A − √A₀)."""
    if law == 0:
        return kc * sa, 2.0 * kc * (sa - sq0)
    return wave_speed(law, a, a0, b, rho), phi(law, a, a0, b, rho)


@njit(cache=True, inline="always", error_model="numpy")
def _trace(a_e, q_e, i0, s0, a_n, q_n, i1, sign, dt, r, law, par, e, j, rho, kr):
    """Outgoing invariant at an end node (area a_e, flow q_e, 1/A = i0, √A = s0; its
    neighbour a_n, q_n, 1/A = i1, all at t_n): W = u + sign·Φ traced back along
    λ = u + sign·c to time t_n and interpolated linearly between the two nodes (sign = −1 at
    the inlet: W₂ = u − Φ; +1 at the outlet: W₁ = u + Φ), plus the friction acting along the
    characteristic, dW/dt = −K_R u/A. r = Δt/Δx. par[:, e, j]: the tube-law parameters of the
    end node and its neighbour (rows :data:`END`). Where a taper gives the neighbour other ones,
    its state is mapped to the end's tube at the same total pressure P + ρu²/2 and flow (Newton
    on the end's law from the area at the same static pressure; d/dA = ρ(c² − u²)/A > 0 on
    the subcritical branch): Φ and u = Q/A depend on x through A₀ and β, and a tube at rest,
    or in steady (inviscid) flow, which keeps Q and P + ρu²/2 along the taper, must trace the
    end's own W. At the same static pressure instead, a steady nozzle's end traced an invariant
    off by the Bernoulli drop over one cell: a pump ∝ Q²."""
    u0 = q_e * i0
    u1 = q_n * i1
    a0, b, kc, sq0 = par[E_A0, e, j], par[E_B, e, j], par[E_KC, e, j], par[E_SQ0, e, j]
    c0, f0 = _c_phi(law, a_e, s0, a0, b, rho, kc, sq0)
    a0n, bn = par[N_A0, e, j], par[N_B, e, j]
    if a0n != a0 or bn != b:
        p_n = pressure(law, a_n, a0n, bn, 0.0)
        h = p_n + 0.5 * rho * u1 * u1
        x = area(law, p_n, a0, b, 0.0)
        for it in range(TRACE_MAP_MAX):
            ix = 1.0 / x
            uu = q_n * ix
            res = pressure(law, x, a0, b, 0.0) + 0.5 * rho * uu * uu - h
            d_res = dpda(law, x, a0, b) - rho * uu * uu * ix
            if abs(res) < TRACE_MAP_TOL * (abs(h) + 1.0) or not d_res > 0.0:
                break
            x_new = x - res / d_res
            if not x_new > 0.0:
                break
            x = x_new
        a_n = x
        i1 = 1.0 / a_n
        u1 = q_n * i1
    _, f1 = _c_phi(law, a_n, math.sqrt(a_n), a0, b, rho, kc, sq0)
    return _traced(u0, c0, f0, i0, u1, f1, i1, sign, dt, r, kr)


@njit(cache=True, inline="always", error_model="numpy")
def _traced(u0, c0, f0, i0, u1, f1, i1, sign, dt, r, kr):
    """The invariant W = u + sign·Φ at the foot of the characteristic λ = u0 + sign·c0 through
    an end node, interpolated between the end node (u0, Φ = f0, 1/A = i0) and its neighbour
    (u1, f1, i1) at t_n (r = Δt/Δx), with the friction along it, dW/dt = −K_R u/A
    (:func:`_trace`)."""
    th = min(max(abs(u0 + sign * c0) * r, 0.0), 1.0)
    w = (1.0 - th) * (u0 + sign * f0) + th * (u1 + sign * f1)
    g = (1.0 - th) * u0 * i0 + th * u1 * i1
    return w - dt * kr * g


@njit(cache=True, inline="always", error_model="numpy")
def _critical_area(law, target, a0, b, rho):
    """Area where Φ(A) + c(A) = target: the sonic point separating the subcritical branch
    (|u| < c, the physical one) from the supercritical one. Inlet: target = −W₂; outlet: W₁."""
    if law == 0:
        kc = math.sqrt(b / rho)
        s = (target / kc + 2.0 * math.sqrt(a0)) / 3.0
    else:
        c = (target + 4.0 * wave_speed(law, a0, a0, b, rho)) / 5.0
        s = 2.0 * rho * a0 * c * c / b if c > 0.0 else 0.0
    return s * s if s > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _solve_area(kind, w, target, r1, sa, sb, law, a0, b, rho, p_ref, a_guess):
    """Boundary area A solving, with u from the outgoing invariant w:
    kind 0 (outlet, pressure + stenosis):  P(A) − target − (sa Q + sb |Q| Q) = 0,  u = w − Φ
    kind 1 (inlet, flow):                   A (w + Φ(A)) − target = 0
    kind 2 (outlet, Windkessel):            P(A) − target − r1 Q = 0,  u = w − Φ
    kind 3 (outlet, flow):                  A (w − Φ(A)) − target = 0
    On the subcritical branch (A above the sonic area) each residual is monotone in A. A flow
    (kinds 1, 3) is solved by Newton from a_guess (dQ/dA = u ± c: quadratic, a few iterations
    from the last step's area), the others — or a flow whose Newton leaves the branch — by a
    safeguarded secant/bisection. Returns -1 if there is none."""
    ac = _critical_area(law, -w if kind == 1 else w, a0, b, rho)
    lo = max(ac * (1.0 + 1e-9), 1e-6 * a0)
    if kind == 1 or kind == 3:
        sgn = 1.0 if kind == 1 else -1.0
        x = a_guess
        for it in range(NEWTON_AREA_MAX):
            if not x > lo:
                break
            u = w + sgn * phi(law, x, a0, b, rho)
            d = u + sgn * wave_speed(law, x, a0, b, rho)
            xn = x - (x * u - target) / d
            if abs(xn - x) <= 1e-13 * a0 and xn > lo:
                return xn
            x = xn
    hi = max(50.0 * a0, 2.0 * lo)
    glo = _g(kind, lo, w, target, r1, sa, sb, law, a0, b, rho, p_ref)
    ghi = _g(kind, hi, w, target, r1, sa, sb, law, a0, b, rho, p_ref)
    for it in range(8):
        if glo * ghi <= 0.0:
            break
        hi *= 10.0
        ghi = _g(kind, hi, w, target, r1, sa, sb, law, a0, b, rho, p_ref)
    if glo * ghi > 0.0:
        return -1.0
    x = min(max(a_guess, lo), hi)
    gx = _g(kind, x, w, target, r1, sa, sb, law, a0, b, rho, p_ref)
    for it in range(200):
        if gx == 0.0:
            return x
        if (gx < 0.0) == (glo < 0.0):
            lo, glo = x, gx
        else:
            hi, ghi = x, gx
        xn = x - gx * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        if not (lo < xn < hi) or abs(xn - x) > 0.5 * (hi - lo):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-13 * a0 or (hi - lo) <= 1e-13 * a0:
            return xn
        x = xn
        gx = _g(kind, x, w, target, r1, sa, sb, law, a0, b, rho, p_ref)
    return x


@njit(cache=True, inline="always", error_model="numpy")
def _g(kind, a, w, target, r1, sa, sb, law, a0, b, rho, p_ref):
    if kind == 1:
        return a * (w + phi(law, a, a0, b, rho)) - target
    if kind == 3:
        return a * (w - phi(law, a, a0, b, rho)) - target
    q = a * (w - phi(law, a, a0, b, rho))
    dp = r1 * q if kind == 2 else sa * q + sb * abs(q) * q
    return pressure(law, a, a0, b, p_ref) - target - dp


@njit(cache=True, inline="always", error_model="numpy")
def _speeds(A, Q, a0, b, law, rho, lam):
    """lam ← |u| + c = |Q/A| + c(A) at every node of the arrays (a0, b: per node)."""
    for j in range(A.shape[0]):
        lam[j] = abs(Q[j] / A[j]) + wave_speed(law, A[j], a0[j], b[j], rho)


@njit(cache=True, error_model="numpy")
def _node_speeds(A, Q, a0, b, law, rho, lam):
    """:func:`_speeds` with the tube law a constant of the loop (one copy per law): with no
    branch in it the loop's divisions and square roots compile to SIMD instructions, the same
    IEEE operations node by node, the same bits."""
    if law == 0:
        _speeds(A, Q, a0, b, 0, rho, lam)
    else:
        _speeds(A, Q, a0, b, 1, rho, lam)


@njit(cache=True, inline="always", error_model="numpy")
def _max_speed(lam, lo, hi):
    """max |u| + c over the nodes lo..hi of the node speeds lam (:func:`_node_speeds`); a NaN
    is never the maximum (the area check reports it)."""
    v = 0.0
    for j in range(lo, hi + 1):
        if lam[j] > v:
            v = lam[j]
    return v


@njit(cache=True, inline="always", error_model="numpy")
def _inlet(ltype, left, a_e, q_e, i_e, sq_e, a_n, q_n, i_n, dt, r, par, j, p_ref, law, rho,
           kr):
    """The inlet node at t + Δt from the end node (a_e, q_e, 1/A = i_e, √A = sq_e) and its
    neighbour (a_n, q_n, 1/A = i_n) at t_n, r = Δt/Δx: W₂ traced along its characteristic, then
    pressure ``left`` (A from the tube law) or flow ``left`` (A from Q = A (W₂ + Φ(A))).
    par[:, 0, j]: the tube-law parameters of the inlet node and its neighbour (rows :data:`END`).
    Returns (status, W₂, A, Q, √A)."""
    w = _trace(a_e, q_e, i_e, sq_e, a_n, q_n, i_n, -1.0, dt, r, law, par, 0, j, rho, kr)
    a0, b, cmp = par[E_A0, 0, j], par[E_B, 0, j], par[E_CMP, 0, j]
    kc, sq0 = par[E_KC, 0, j], par[E_SQ0, 0, j]
    if ltype == P_TYPE:
        ab = area_c(law, left, a0, cmp, p_ref)
        sq = math.sqrt(ab)
        return OK, w, ab, ab * (w + _c_phi(law, ab, sq, a0, b, rho, kc, sq0)[1]), sq
    if ltype == Q_TYPE:
        ab = _solve_area(1, w, left, 0.0, 0.0, 0.0, law, a0, b, rho, p_ref, a_e)
        if ab > 0.0:
            return OK, w, ab, left, math.sqrt(ab)
        return BAD_BC, w, a_e, q_e, sq_e
    return OK, w, a_e, q_e, sq_e


@njit(cache=True, inline="always", error_model="numpy")
def _outlet(rtype, right, a_e, q_e, i_e, sq_e, a_n, q_n, i_n, dt, r, par, j, p_ref, law,
            rho, kr, sa, sb, wk1, wk2, wkc, wkp, pc):
    """The outlet node at t + Δt (arguments as for :func:`_inlet`): W₁ traced, then pressure
    ``right`` — behind the lumped stenosis ΔP = sa Q + sb |Q| Q if there is one —, the flow
    ``right`` (rtype Q), or a Windkessel R₁ (wk1) to the compliance pressure pc, C dP_c/dt = Q − (P_c − P_out)/R₂ with
    R₂, C, P_out = wk2, wkc, wkp. Returns (status, W₁, A, Q, √A, P_c at t + Δt).
    par[:, 1, j]: the outlet node's and its neighbour's tube-law
    parameters."""
    w = _trace(a_e, q_e, i_e, sq_e, a_n, q_n, i_n, 1.0, dt, r, law, par, 1, j, rho, kr)
    a0, b, cmp = par[E_A0, 1, j], par[E_B, 1, j], par[E_CMP, 1, j]
    kc, sq0 = par[E_KC, 1, j], par[E_SQ0, 1, j]
    if rtype == Q_TYPE:
        ab = _solve_area(3, w, right, 0.0, 0.0, 0.0, law, a0, b, rho, p_ref, a_e)
        if ab > 0.0:
            return OK, w, ab, right, math.sqrt(ab), pc
        return BAD_BC, w, a_e, q_e, sq_e, pc
    if rtype == P_TYPE:
        if sa == 0.0 and sb == 0.0:
            ab = area_c(law, right, a0, cmp, p_ref)
        else:
            ab = _solve_area(0, w, right, 0.0, sa, sb, law, a0, b, rho, p_ref, a_e)
    else:
        ab = _solve_area(2, w, pc, wk1, 0.0, 0.0, law, a0, b, rho, p_ref, a_e)
    if not ab > 0.0:
        return BAD_BC, w, a_e, q_e, sq_e, pc
    sq = math.sqrt(ab)
    qb = ab * (w - _c_phi(law, ab, sq, a0, b, rho, kc, sq0)[1])
    if rtype == WK_TYPE:
        pc = pc + dt * (qb - (pc - wkp) / wk2) / wkc
    return OK, w, ab, qb, sq, pc


@njit(cache=True, fastmath=FAST, inline="always", error_model="numpy")
def _pressure_loop(m, e, bnd, w, dt, g_idx, sq, par, p_ref, law, rho, kr, ends):
    """Both end nodes at t + Δt of m segments whose ends are all 0D pressures without a
    stenosis: :func:`_inlet` and :func:`_outlet` for that case, 1/A at t_n being 1/e as the
    sweep computes it (arrays: one row per quantity, as in :func:`_march`)."""
    for j in range(m):
        r = dt * g_idx[j]
        _, _, al, ql, sl = _inlet(
            P_TYPE, bnd[0, j] + w * (bnd[1, j] - bnd[0, j]), e[0, j], e[1, j], 1.0 / e[0, j],
            sq[0, j], e[2, j], e[3, j], 1.0 / e[2, j], dt, r, par, j, p_ref[j], law, rho, kr)
        _, _, ah, qh, sh, _ = _outlet(
            P_TYPE, bnd[2, j] + w * (bnd[3, j] - bnd[2, j]), e[4, j], e[5, j], 1.0 / e[4, j],
            sq[1, j], e[6, j], e[7, j], 1.0 / e[6, j], dt, r, par, j, p_ref[j], law, rho, kr,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ends[0, j], ends[1, j], ends[2, j], ends[3, j] = al, ql, ah, qh
        sq[0, j], sq[1, j] = sl, sh


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _pressure_ends(m, e, bnd, w, dt, g_idx, sq, par, p_ref, law, rho, kr, ends):
    """:func:`_pressure_loop` on a group's segments: ends ← A, Q at the inlet and at the
    outlet, sq ← their √A. With the tube law a constant of the loop (one copy per law) and no
    branch on the boundary type or status, the loop compiles to SIMD instructions; the numbers
    are those of the general path bit for bit (no reassociation: only the instructions
    differ)."""
    if law == 0:
        _pressure_loop(m, e, bnd, w, dt, g_idx, sq, par, p_ref, 0, rho, kr, ends)
    else:
        _pressure_loop(m, e, bnd, w, dt, g_idx, sq, par, p_ref, 1, rho, kr, ends)


@njit(cache=True, error_model="numpy")
def _march(segs, A, Q, inv, idx, cbn, a0, b, lo, n, dx, tap, p_ref, law, rho, kr, cfl,
           t_period, nt, ltype, lrow, rtype, rrow, ptab, qtab, wk, wk_state, sa, sb,
           samples, rint, vin, vmid, vout, steps, status):
    """Advance the segments ``segs`` — consecutive in the node arrays — over one period on one
    CFL step (the smallest of theirs, rescanned every CHECK_EVERY steps with a 5 % margin),
    recording the samples t_k = k·T/nt and the cycle integrals (R_eff averaged over the
    samples; ∫Q dt at the inlet, the middle node and the outlet over every step — the cycle-mean
    flows: a mean of the nt samples aliases the scheme's high-frequency content, 10⁻⁴ of a
    steep systolic waveform at 1000 samples per cycle). A step: one Lax–Wendroff sweep over all
    their nodes, then both ends of every segment.

    Per node: A, Q, the scratch 1/A (inv), 1/Δx (idx), the flux coefficient (cbn), the tube
    law's A₀ and β (a0, b); per segment: tap ≠ 0 if it is tapered (a group holds tapered
    segments only or none: :func:`cow_network.oned.cfl_groups`). Per-segment and per-end data is copied into tables indexed by the
    segment's place j in the group, and node indices are unsigned offsets into views of the
    group's nodes: no negative-index handling on the hot path."""
    m = segs.shape[0]
    first = lo[segs[0]]
    last = lo[segs[m - 1]] + n[segs[m - 1]] - 1
    na, nq = A[first:last + 1], Q[first:last + 1]
    ni, nx, nc = inv[first:last + 1], idx[first:last + 1], cbn[first:last + 1]
    na0, nb = a0[first:last + 1], b[first:last + 1]
    ix = np.empty((m, 5), np.uint64)    # inlet, its neighbour, outlet, its neighbour, middle
    typ = np.empty((m, 2), np.int64)    # boundary types at inlet and outlet
    par = np.empty((len(END), 2, m))    # tube-law parameters of both ends (rows END)
    g_pr, g_sa, g_sb = np.empty(m), np.empty(m), np.empty(m)
    taper = False                       # a tapered segment in the group: the sweep's sources
    g_wk = np.empty((m, 4))             # R₁, R₂, C, P_out
    # per-segment state of the ends, one row per quantity (unit stride over the segments: the
    # loop of the pressure ends, _pressure_ends, is vectorised)
    e = np.empty((8, m))            # t_n: A, Q at inlet, its neighbour, outlet, its neighbour
    bnd = np.empty((4, m))          # boundary values at t_k and t_k+1: l0, l1, r0, r1
    sq = np.empty((2, m))           # √A at both ends
    ends = np.empty((4, m))         # t_n+1: A, Q at inlet, outlet (_pressure_ends)
    g_idx = np.empty(m)             # 1/Δx
    pc = np.empty(m)                # Windkessel compliance pressures
    vol = np.zeros((3, m))          # ∫Q dt at the inlet, the outlet and the middle node
    q_mid0 = np.empty(m)            # Q of the middle node at t_n
    traces = np.zeros((m, 2))       # outgoing invariants at both ends
    # the group's boundary waveforms and its samples, in the group's order: the network-wide
    # tables are far larger than the caches, the group touches them once per cycle
    tab = np.empty((m, 2, nt))      # inlet, outlet boundary values at the samples
    smp = np.empty((m, 6, nt))      # A, Q at the inlet, the middle and the outlet
    g_rint = np.zeros(m)            # Σ R_eff dt over the samples
    speed = np.empty(na.shape[0])   # |u| + c per node (the CFL step's scan)
    f2w, sw = np.empty(na.shape[0]), np.empty(na.shape[0])     # the sweep's work arrays
    pressure_ends = True            # every end a 0D pressure, no stenosis: _pressure_ends
    for j in range(m):
        s = segs[j]
        l, h = lo[s] - first, lo[s] + n[s] - 1 - first
        ix[j, 0], ix[j, 1], ix[j, 2], ix[j, 3], ix[j, 4] = l, l + 1, h, h - 1, l + (n[s] - 1) // 2
        typ[j, 0], typ[j, 1] = ltype[s], rtype[s]
        if ltype[s] != P_TYPE or rtype[s] != P_TYPE or sa[s] != 0.0 or sb[s] != 0.0:
            pressure_ends = False
        g_idx[j] = nx[l]
        g_pr[j], g_sa[j], g_sb[j] = p_ref[s], sa[s], sb[s]
        if tap[s] != 0:
            taper = True
        for end, ge, gn in ((0, lo[s], lo[s] + 1), (1, lo[s] + n[s] - 1, lo[s] + n[s] - 2)):
            par[E_A0, end, j], par[E_B, end, j] = a0[ge], b[ge]
            par[E_CMP, end, j] = compliance(law, a0[ge], b[ge])
            par[E_KC, end, j], par[E_SQ0, end, j] = math.sqrt(b[ge] / rho), math.sqrt(a0[ge])
            par[N_A0, end, j], par[N_B, end, j] = a0[gn], b[gn]
        for c in range(4):
            g_wk[j, c] = wk[s, c]
        sq[0, j], sq[1, j] = math.sqrt(na[l]), math.sqrt(na[h])
        pc[j] = wk_state[s]
        ltab = ptab if ltype[s] == P_TYPE else qtab
        rtab = qtab if rtype[s] == Q_TYPE else ptab
        for c in range(nt):
            tab[j, 0, c], tab[j, 1, c] = ltab[lrow[s], c], rtab[rrow[s], c]
    dts = t_period / nt
    i_dts = nt / t_period
    eps = 1e-12 * t_period
    t, k, nstep = 0.0, 0, 0
    dt_cfl = 0.0
    while True:
        if k < nt and t >= k * dts - eps:
            k1 = (k + 1) % nt
            for j in range(m):
                s = segs[j]
                smp[j, 0, k], smp[j, 1, k] = na[ix[j, 0]], nq[ix[j, 0]]
                smp[j, 2, k], smp[j, 3, k] = na[ix[j, 4]], nq[ix[j, 4]]
                smp[j, 4, k], smp[j, 5, k] = na[ix[j, 2]], nq[ix[j, 2]]
                g_rint[j] += _r_eff(A, lo[s], n[s], dx[s], kr, rho) * dts
                # boundary values are linear in t over the next sample interval [t_k, t_k+1]
                bnd[0, j], bnd[1, j] = tab[j, 0, k], tab[j, 0, k1]
                bnd[2, j], bnd[3, j] = tab[j, 1, k], tab[j, 1, k1]
            k += 1
            continue
        if t >= t_period - eps:
            break
        check = nstep % CHECK_EVERY == 0
        if check:
            _node_speeds(na, nq, na0, nb, law, rho, speed)
            dt_cfl = 1e300
            for j in range(m):
                s = segs[j]
                lam = _max_speed(speed, lo[s] - first, lo[s] + n[s] - 1 - first)
                dt_cfl = min(dt_cfl, 0.95 * cfl * dx[s] / lam)
        t_next = k * dts if k < nt else t_period
        dt = min(dt_cfl, t_next - t)
        w = (t + dt) * i_dts - (k - 1)          # position in the current sample interval
        for j in range(m):
            for c in range(4):
                e[2 * c, j], e[2 * c + 1, j] = na[ix[j, c]], nq[ix[j, c]]
            q_mid0[j] = nq[ix[j, 4]]
        _lw_sweep(na, nq, ni, nx, nc, na0, nb, taper, dt, kr, rho, law, f2w, sw)
        if pressure_ends:
            _pressure_ends(m, e, bnd, w, dt, g_idx, sq, par, g_pr, law, rho, kr, ends)
            for j in range(m):
                l, h = ix[j, 0], ix[j, 2]
                na[l], nq[l], na[h], nq[h] = ends[0, j], ends[1, j], ends[2, j], ends[3, j]
                vol[0, j] += 0.5 * (e[1, j] + ends[1, j]) * dt
                vol[1, j] += 0.5 * (e[5, j] + ends[3, j]) * dt
        else:
            for j in range(m):
                l, l1, h, h1 = ix[j, 0], ix[j, 1], ix[j, 2], ix[j, 3]
                r = dt * g_idx[j]
                c1, traces[j, 0], na[l], nq[l], sq[0, j] = _inlet(
                    typ[j, 0], bnd[0, j] + w * (bnd[1, j] - bnd[0, j]), e[0, j], e[1, j],
                    ni[l], sq[0, j], e[2, j], e[3, j], ni[l1], dt, r, par, j, g_pr[j], law, rho,
                    kr)
                c2, traces[j, 1], na[h], nq[h], sq[1, j], pc[j] = _outlet(
                    typ[j, 1], bnd[2, j] + w * (bnd[3, j] - bnd[2, j]), e[4, j], e[5, j],
                    ni[h], sq[1, j], e[6, j], e[7, j], ni[h1], dt, r, par, j, g_pr[j], law, rho,
                    kr, g_sa[j], g_sb[j], g_wk[j, 0], g_wk[j, 1], g_wk[j, 2], g_wk[j, 3], pc[j])
                if c1 != OK or c2 != OK:
                    status[segs[j]] = BAD_BC
                    return
            for j in range(m):
                vol[0, j] += 0.5 * (e[1, j] + nq[ix[j, 0]]) * dt
                vol[1, j] += 0.5 * (e[5, j] + nq[ix[j, 2]]) * dt
        for j in range(m):
            vol[2, j] += 0.5 * (q_mid0[j] + nq[ix[j, 4]]) * dt
        if check and not _all_good(na, nq):
            for j in range(m):
                s = segs[j]
                if _bad_nodes(A, Q, lo[s], n[s]):
                    status[s] = BAD_AREA
                    return
        t += dt
        nstep += 1
    for j in range(m):
        s = segs[j]
        vin[s] += vol[0, j]
        vout[s] += vol[1, j]
        vmid[s] += vol[2, j]
        rint[s] += g_rint[j]
        wk_state[s] = pc[j]
        steps[s] = nstep
        for c in range(nt):
            for f in range(6):
                samples[s, f, c] = smp[j, f, c]
        if _bad_nodes(A, Q, lo[s], n[s]):
            status[s] = BAD_AREA


@njit(cache=True, error_model="numpy")
def _all_good(A, Q):
    """Whether every node has a positive area and a finite flow: :func:`_bad_nodes` of all
    segments at once, without an early exit (a SIMD loop; the rare failure is then located
    segment by segment)."""
    ok = True
    for j in range(A.shape[0]):
        ok = ok & (A[j] > 0.0) & (abs(Q[j]) < math.inf)
    return ok


@njit(cache=True, error_model="numpy")
def _bad_nodes(A, Q, lo, n):
    """Whether any node of a segment has a non-positive area or a non-finite flow."""
    for j in range(lo, lo + n):
        if not (A[j] > 0.0) or not math.isfinite(Q[j]):
            return True
    return False


@njit(cache=True, fastmath=FAST, error_model="numpy")
def _r_eff(A, lo, n, dx, kr, rho):
    """Eq 9: R_eff = ∫ 8πμ/A² dx (trapezoid), in Pa·s/m³ (8πμ = K_R ρ)."""
    acc = 0.0
    for i in range(n):
        w = 0.5 if (i == 0 or i == n - 1) else 1.0
        a = A[lo + i]
        acc += w / (a * a)
    return kr * rho * acc * dx


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def run_independent(A, Q, inv, idx, cbn, a0, b, order, cptr, mine, wptr, lo, n, dx, tap,
                    p_ref, law, rho, kr, cfl, t_period, nt, ltype, lrow, rtype, rrow, ptab, qtab,
                    wk, wk_state, sa, sb, samples, rint, vin, vmid, vout, steps, status):
    """One period of every segment (independent ends) in groups order[cptr[g]:cptr[g+1]]
    (segments consecutive in the node arrays, of similar CFL step), each on its own step (local
    time stepping by group). Worker k (one per thread) marches the groups
    mine[wptr[k]:wptr[k+1]]."""
    for k in prange(wptr.shape[0] - 1):
        for q in range(wptr[k], wptr[k + 1]):
            g = mine[q]
            _march(order[cptr[g]:cptr[g + 1]], A, Q, inv, idx, cbn, a0, b, lo, n, dx, tap,
                   p_ref, law, rho, kr, cfl, t_period, nt, ltype, lrow, rtype, rrow, ptab, qtab,
                   wk, wk_state, sa, sb, samples, rint, vin, vmid, vout, steps, status)
