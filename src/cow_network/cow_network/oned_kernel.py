"""Compiled kernels of the 1D solver (numba). SI units.

Scheme: two-step (Richtmyer) Lax–Wendroff on the conservative form of Eq 8,
U = (A, Q), F = (Q, Q²/A + B(A)), S = (0, −K_R Q/A), K_R = 8πμ/ρ — second order in space and
time, conservative in the interior. The N+1 nodes of a segment are x_i = i·Δx; the end nodes
come from the boundary conditions, each closed by the outgoing Riemann invariant (W₂ = u − Φ at
the inlet, W₁ = u + Φ at the outlet) traced back along its characteristic to time t_n and
interpolated between the two end nodes.

Boundary types (per segment end):
  0 pressure P(t) from a periodic table (the 0D nodal pressure: the multiscale coupling)
  1 flow Q(t) from a periodic table (inlet of the benchmark cases)
  2 three-element Windkessel R₁–C–R₂ to P_out (outlet of the benchmark cases)
  3 junction (solved with the other segment ends meeting at the node: Σ Q = 0, equal pressure)
A segment may carry a lumped stenosis ΔP = a Q + b |Q| Q (Eq 11 excess) at its distal end.

Two drivers: ``run_independent`` advances segments whose both ends are of types 0–2 over one
period, each with its own CFL time step (local time stepping; segments in parallel), and
``run_coupled`` advances a network with junctions with one global step.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from cow_network.tube_law import area, dpda, phi, pressure, wave_speed

P_TYPE, Q_TYPE, WK_TYPE, J_TYPE = 0, 1, 2, 3
OK, BAD_AREA, BAD_BC = 0, 1, 2
# No LLVM fast-math, not even FMA contraction: with it the machine code numba compiles afresh
# and the code it loads from its cache round differently (last bits), so the first run after
# a change would differ from later ones and from --single-process. No measurable speed cost
# (measured side by side before the step was inlined: 2.53x real time on one core either way).
FAST = False
CHECK_EVERY = 16        # steps between wave-speed scans and NaN/area checks


@njit(cache=True, fastmath=FAST, inline="always", error_model="numpy")
def _node_flux(law, cb, a, q):
    """(1/A, F₂ = Q²/A + B(A), Q/A) at a node or half node; B = cb A² (law 0) or
    cb A^{3/2} (law 1)."""
    inv = 1.0 / a
    return inv, q * q * inv + (cb * a * a if law == 0 else cb * a * math.sqrt(a)), q * inv


@njit(cache=True, fastmath=FAST, inline="always", error_model="numpy")
def _lw_sweep(a, q, n, dt, r, law, a0, b, rho, kr):
    """Two-step (Richtmyer) Lax–Wendroff update of the interior nodes 1 .. n-2 of one
    segment's nodes a, q (views; r = Δt/Δx), in one sweep:

        U*_{i+½} = ½(U_i + U_{i+1}) − Δt/(2Δx) (F_{i+1} − F_i) + Δt/4 (S_i + S_{i+1})
        U_i ← U_i − Δt/Δx (F*_{i+½} − F*_{i−½}) + Δt/2 (S*_{i−½} + S*_{i+½})

    with F = (Q, Q²/A + B), S = (0, −K_R Q/A). Node i is updated as soon as half node i+½ is
    known (its old value is no longer needed), so the half-node values stay in registers.
    Returns 1/A at t_n at nodes 0, 1, n-2, n-1 (the characteristic traces reuse them)."""
    hr = 0.5 * r
    qd = 0.25 * dt * kr
    fd = 0.5 * dt * kr
    cb = b / (2.0 * rho) if law == 0 else b / (3.0 * rho * a0)
    a1 = a[0]
    q1 = q[0]
    i1, f1, s1 = _node_flux(law, cb, a1, q1)
    i_first = i_second = i1
    i_prev = i1
    qm = fm = sm = 0.0                       # Q*, F*₂, Q*/A* at the previous half node
    for i in range(n - 1):
        a2 = a[i + 1]
        q2 = q[i + 1]
        i2, f2, s2 = _node_flux(law, cb, a2, q2)
        ah = 0.5 * (a1 + a2) - hr * (q2 - q1)
        qh = 0.5 * (q1 + q2) - hr * (f2 - f1) - qd * (s1 + s2)
        _, fh, sh = _node_flux(law, cb, ah, qh)
        if i > 0:
            a[i] = a1 - r * (qh - qm)
            q[i] = q1 + (-r * (fh - fm) - fd * (sm + sh))
        else:
            i_second = i2
        qm, fm, sm = qh, fh, sh
        i_prev = i1
        a1, q1, f1, s1, i1 = a2, q2, f2, s2, i2
    return i_first, i_second, i_prev, i1


@njit(cache=True, inline="always", error_model="numpy")
def _c_phi(law, a, sa, a0, b, rho, kc, sq0):
    """(c, Φ) at area a with sa = √a; for the paper's law, with kc = √(β/ρ) and sq0 = √A₀,
    no further square root: c = kc √A, Φ = 2 kc (√A − √A₀)."""
    if law == 0:
        return kc * sa, 2.0 * kc * (sa - sq0)
    return wave_speed(law, a, a0, b, rho), phi(law, a, a0, b, rho)


@njit(cache=True, inline="always", error_model="numpy")
def _trace(a_e, q_e, i0, s0, a_n, q_n, i1, sign, dt, r, law, a0, b, rho, kr, kc, sq0):
    """Outgoing invariant at an end node (area a_e, flow q_e, 1/A = i0, √A = s0; its
    neighbour a_n, q_n, 1/A = i1, all at t_n): W = u + sign·Φ traced back along
    λ = u + sign·c to time t_n and interpolated linearly between the two nodes (sign = −1 at
    the inlet: W₂ = u − Φ; +1 at the outlet: W₁ = u + Φ), plus the friction acting along the
    characteristic, dW/dt = −K_R u/A. r = Δt/Δx."""
    u0 = q_e * i0
    u1 = q_n * i1
    c0, f0 = _c_phi(law, a_e, s0, a0, b, rho, kc, sq0)
    _, f1 = _c_phi(law, a_n, math.sqrt(a_n), a0, b, rho, kc, sq0)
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
    On the subcritical branch (A above the sonic area) each residual is monotone in A; a
    safeguarded secant/bisection finds the root. Returns -1 if there is none."""
    ac = _critical_area(law, -w if kind == 1 else w, a0, b, rho)
    lo = max(ac * (1.0 + 1e-9), 1e-6 * a0)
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
    q = a * (w - phi(law, a, a0, b, rho))
    dp = r1 * q if kind == 2 else sa * q + sb * abs(q) * q
    return pressure(law, a, a0, b, p_ref) - target - dp


@njit(cache=True, error_model="numpy")
def _max_speed(A, Q, lo, hi, law, a0, b, rho):
    lam = 0.0
    for j in range(lo, hi + 1):
        v = abs(Q[j] / A[j]) + wave_speed(law, A[j], a0, b, rho)
        if v > lam:
            lam = v
    return lam


@njit(cache=True, inline="always", error_model="numpy")
def _step(a, q, n, dt, r, left, right, a0, b, p_ref, law, rho, kr, kc, sq0, ltype, rtype,
          sa, sb, wk1, wk2, wkc, wkp, pc, sq_in, sq_out, check):
    """One time step Δt of one segment (interior + both ends; a, q its node arrays, views;
    r = Δt/Δx, s/m) to boundary values ``left`` (pressure or flow) and ``right`` (pressure) at
    t + Δt. kc = √(β/ρ), sq0 = √A₀; sq_in, sq_out = √A at the end nodes at t; a Windkessel
    outlet has R₁, R₂, C, P_out = wk1, wk2, wkc, wkp and compliance pressure pc.

    Returns (status, W₂ at the inlet, W₁ at the outlet, √A at both ends and P_c at t + Δt);
    a junction end (J_TYPE) is left to the junction solve. Only scalars and the two node
    arrays go in and out: every array argument of an inlined function costs reference
    counting on each step."""
    h = n - 1
    a1, q1, am, qm = a[1], q[1], a[h - 1], q[h - 1]      # the ends' neighbours at t_n
    i0, i1, im, ih = _lw_sweep(a, q, n, dt, r, law, a0, b, rho, kr)   # (end nodes: still t_n)
    w_in = _trace(a[0], q[0], i0, sq_in, a1, q1, i1, -1.0, dt, r, law, a0, b, rho, kr, kc, sq0)
    w_out = _trace(a[h], q[h], ih, sq_out, am, qm, im, 1.0, dt, r, law, a0, b, rho, kr, kc,
                   sq0)
    code = OK
    if ltype == P_TYPE:                      # inlet pressure: A from the tube law
        ab = area(law, left, a0, b, p_ref)
        sq_in = math.sqrt(ab)
        a[0] = ab
        q[0] = ab * (w_in + _c_phi(law, ab, sq_in, a0, b, rho, kc, sq0)[1])
    elif ltype == Q_TYPE:                    # inlet flow: A from Q = A (W₂ + Φ(A))
        ab = _solve_area(1, w_in, left, 0.0, 0.0, 0.0, law, a0, b, rho, p_ref, a[0])
        if ab > 0.0:
            sq_in = math.sqrt(ab)
            a[0] = ab
            q[0] = left
        else:
            code = BAD_BC
    if rtype != J_TYPE and code == OK:
        if rtype == P_TYPE:                  # outlet pressure, optionally behind a stenosis
            if sa == 0.0 and sb == 0.0:
                ab = area(law, right, a0, b, p_ref)
            else:
                ab = _solve_area(0, w_out, right, 0.0, sa, sb, law, a0, b, rho, p_ref, a[h])
        else:                                # Windkessel R₁ to the compliance pressure P_c
            ab = _solve_area(2, w_out, pc, wk1, 0.0, 0.0, law, a0, b, rho, p_ref, a[h])
        if ab > 0.0:
            sq_out = math.sqrt(ab)
            a[h] = ab
            q[h] = ab * (w_out - _c_phi(law, ab, sq_out, a0, b, rho, kc, sq0)[1])
            if rtype == WK_TYPE:             # C dP_c/dt = Q − (P_c − P_out)/R₂
                pc = pc + dt * (q[h] - (pc - wkp) / wk2) / wkc
        else:
            code = BAD_BC
    if check and code == OK:
        for j in range(n):
            if not (a[j] > 0.0) or not math.isfinite(q[j]):
                code = BAD_AREA
    return code, w_in, w_out, sq_in, sq_out, pc


@njit(cache=True, error_model="numpy")
def _segment_cycle(s, A, Q, lo, n, dx, a0, b, p_ref, law, rho, kr, cfl, t_period, nt,
                   ltype, lrow, rtype, rrow, ptab, qtab, wk, wk_state, sa, sb,
                   qin, qout, qmid, amid, rint, vin, vout, steps, status):
    """Advance one independent segment over one period with its own CFL step, recording the
    samples t_k = k·T/nt and the cycle integrals (R_eff averaged over the samples, ∫Q_in dt,
    ∫Q_out dt). The wave speed is rescanned every CHECK_EVERY steps with a 5 % margin."""
    a = A[lo:lo + n]                           # the segment's nodes (views, sliced once)
    q = Q[lo:lo + n]
    sq_in, sq_out = math.sqrt(a[0]), math.sqrt(a[n - 1])
    kc = math.sqrt(b / rho)
    sq0 = math.sqrt(a0)
    wk1, wk2, wkc, wkp = wk[s, 0], wk[s, 1], wk[s, 2], wk[s, 3]
    pc = wk_state[s]
    hi = lo + n - 1
    mid = lo + (n - 1) // 2
    dts = t_period / nt
    i_dts = nt / t_period
    i_dx = 1.0 / dx
    eps = 1e-12 * t_period
    t, k, nstep = 0.0, 0, 0
    dt_cfl = 0.0
    ltab = ptab if ltype == P_TYPE else qtab
    l0 = l1 = r0 = r1 = 0.0
    v_in, v_out = vin[s], vout[s]               # ∫Q dt at both ends, kept in registers
    while True:
        if k < nt and t >= k * dts - eps:
            qin[s, k], qout[s, k], qmid[s, k], amid[s, k] = Q[lo], Q[hi], Q[mid], A[mid]
            rint[s] += _r_eff(A, lo, n, dx, kr, rho) * dts
            # boundary values are linear in t over the next sample interval [t_k, t_k+1]
            k1 = (k + 1) % nt
            l0, l1 = ltab[lrow, k], ltab[lrow, k1]
            r0, r1 = ptab[rrow, k], ptab[rrow, k1]
            k += 1
            continue
        if t >= t_period - eps:
            break
        check = nstep % CHECK_EVERY == 0
        if check:
            dt_cfl = 0.95 * cfl * dx / _max_speed(A, Q, lo, hi, law, a0, b, rho)
        t_next = k * dts if k < nt else t_period
        dt = min(dt_cfl, t_next - t)
        q_in, q_out = q[0], q[n - 1]
        w = (t + dt) * i_dts - (k - 1)          # position in the current sample interval
        code, _, _, sq_in, sq_out, pc = _step(
            a, q, n, dt, dt * i_dx, l0 + w * (l1 - l0), r0 + w * (r1 - r0), a0, b, p_ref, law,
            rho, kr, kc, sq0, ltype, rtype, sa, sb, wk1, wk2, wkc, wkp, pc, sq_in, sq_out, check)
        if code != OK:
            status[s] = code
            return
        v_in += 0.5 * (q_in + q[0]) * dt
        v_out += 0.5 * (q_out + q[n - 1]) * dt
        t += dt
        nstep += 1
    vin[s], vout[s] = v_in, v_out
    wk_state[s] = pc
    for j in range(lo, hi + 1):
        if not (A[j] > 0.0) or not math.isfinite(Q[j]):
            status[s] = BAD_AREA
            return
    steps[s] = nstep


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
def run_independent(A, Q, lo, n, dx, a0, b, p_ref, law, rho, kr, cfl, t_period, nt,
                    ltype, lrow, rtype, rrow, ptab, qtab, wk, wk_state, sa, sb,
                    qin, qout, qmid, amid, rint, vin, vout, steps, status):
    """One period of every segment (independent ends), segments in parallel."""
    for s in prange(lo.shape[0]):
        _segment_cycle(s, A, Q, lo[s], n[s], dx[s], a0[s], b[s], p_ref[s], law, rho, kr, cfl,
                       t_period, nt, ltype[s], lrow[s], rtype[s], rrow[s], ptab, qtab, wk,
                       wk_state, sa[s], sb[s], qin, qout, qmid, amid, rint, vin, vout, steps,
                       status)


@njit(cache=True, error_model="numpy")
def _junction(A, Q, ends, m, traces, lo, n, a0, b, p_ref, law, rho):
    """Set the end nodes of the m segment ends meeting at a junction: mass conservation
    Σ σ_k Q_k = 0 and equal static pressure, each end closed by its outgoing invariant
    (an outlet end: u = W₁ − Φ(A); an inlet end: u = W₂ + Φ(A)). Newton on the m areas."""
    idx = np.empty(m, np.int64)
    sig = np.empty(m)
    w = np.empty(m)
    x = np.empty(m)
    for k in range(m):
        seg, end = ends[k, 0], ends[k, 1]
        idx[k] = lo[seg] + (n[seg] - 1 if end == 1 else 0)
        sig[k] = 1.0 if end == 1 else -1.0        # outlet end: its flow enters the junction
        w[k] = traces[seg, end]
        x[k] = A[idx[k]]
    J = np.zeros((m, m))
    F = np.zeros(m)
    for it in range(50):
        for k in range(m):
            seg = ends[k, 0]
            f = phi(law, x[k], a0[seg], b[seg], rho)
            c = wave_speed(law, x[k], a0[seg], b[seg], rho)
            u = w[k] - sig[k] * f
            # dQ/dA = u − σ c  (dΦ/dA = c/A)
            J[0, k] = sig[k] * (u - sig[k] * c)
            if k == 0:
                F[0] = sig[k] * x[k] * u
            else:
                F[0] += sig[k] * x[k] * u
        seg0 = ends[0, 0]
        p0 = pressure(law, x[0], a0[seg0], b[seg0], p_ref[seg0])
        d0 = dpda(law, x[0], a0[seg0], b[seg0])
        for k in range(1, m):
            seg = ends[k, 0]
            for j in range(m):
                J[k, j] = 0.0
            F[k] = pressure(law, x[k], a0[seg], b[seg], p_ref[seg]) - p0
            J[k, 0] = -d0
            J[k, k] = dpda(law, x[k], a0[seg], b[seg])
        dxk = np.linalg.solve(J, F)
        big = 0.0
        for k in range(m):
            step = dxk[k]
            if x[k] - step <= 0.1 * x[k]:
                step = 0.9 * x[k]
            x[k] -= step
            big = max(big, abs(step) / x[k])
        if big < 1e-12:
            break
    for k in range(m):
        seg = ends[k, 0]
        A[idx[k]] = x[k]
        Q[idx[k]] = x[k] * (w[k] - sig[k] * phi(law, x[k], a0[seg], b[seg], rho))
    return OK if big < 1e-8 else BAD_BC


@njit(cache=True, nogil=True, error_model="numpy")
def run_coupled(A, Q, lo, n, dx, a0, b, p_ref, law, rho, kr, cfl, t_period, nt,
                ltype, lrow, rtype, rrow, ptab, qtab, wk, wk_state, sa, sb, jptr, jends,
                qin, qout, qmid, amid, rint, vin, vout, steps, status):
    """One period of a 1D network with junctions, all segments on one global CFL step."""
    ns = lo.shape[0]
    nmax = 0
    for s in range(ns):
        nmax = max(nmax, n[s])

    traces = np.zeros((ns, 2))
    qold = np.zeros((ns, 2))
    dts = t_period / nt
    eps = 1e-12 * t_period
    t, k, nstep = 0.0, 0, 0
    dt_cfl = 0.0
    bnd = np.zeros((ns, 4))                  # l0, l1, r0, r1 of the current sample interval
    while True:
        if k < nt and t >= k * dts - eps:
            k1 = (k + 1) % nt
            for s in range(ns):
                h = lo[s] + n[s] - 1
                qin[s, k], qout[s, k] = Q[lo[s]], Q[h]
                qmid[s, k], amid[s, k] = Q[lo[s] + (n[s] - 1) // 2], A[lo[s] + (n[s] - 1) // 2]
                rint[s] += _r_eff(A, lo[s], n[s], dx[s], kr, rho) * dts
                ltab = ptab if ltype[s] == P_TYPE else qtab
                bnd[s, 0], bnd[s, 1] = ltab[lrow[s], k], ltab[lrow[s], k1]
                bnd[s, 2], bnd[s, 3] = ptab[rrow[s], k], ptab[rrow[s], k1]
            k += 1
            continue
        if t >= t_period - eps:
            break
        check = nstep % CHECK_EVERY == 0
        if check:
            dt_cfl = 1e300
            for s in range(ns):
                lam = _max_speed(A, Q, lo[s], lo[s] + n[s] - 1, law, a0[s], b[s], rho)
                dt_cfl = min(dt_cfl, 0.95 * cfl * dx[s] / lam)
        t_next = k * dts if k < nt else t_period
        dt = min(dt_cfl, t_next - t)
        wpos = (t + dt) / dts - (k - 1)
        for s in range(ns):
            h = lo[s] + n[s] - 1
            qold[s, 0], qold[s, 1] = Q[lo[s]], Q[h]
            code, traces[s, 0], traces[s, 1], _, _, wk_state[s] = _step(
                A[lo[s]:h + 1], Q[lo[s]:h + 1], n[s], dt, dt / dx[s],
                bnd[s, 0] + wpos * (bnd[s, 1] - bnd[s, 0]),
                bnd[s, 2] + wpos * (bnd[s, 3] - bnd[s, 2]), a0[s], b[s], p_ref[s], law, rho, kr,
                math.sqrt(b[s] / rho), math.sqrt(a0[s]), ltype[s], rtype[s], sa[s], sb[s],
                wk[s, 0], wk[s, 1], wk[s, 2], wk[s, 3], wk_state[s], math.sqrt(A[lo[s]]),
                math.sqrt(A[h]), check)       # (√A afresh: the junctions moved the ends)
            if code != OK:
                status[s] = code
                return
        for j in range(jptr.shape[0] - 1):
            m = jptr[j + 1] - jptr[j]
            code = _junction(A, Q, jends[jptr[j]:jptr[j + 1]], m, traces, lo, n, a0, b, p_ref,
                             law, rho)
            if code != OK:
                status[jends[jptr[j], 0]] = code
                return
        for s in range(ns):
            vin[s] += 0.5 * (qold[s, 0] + Q[lo[s]]) * dt
            vout[s] += 0.5 * (qold[s, 1] + Q[lo[s] + n[s] - 1]) * dt
        t += dt
        nstep += 1
    for s in range(ns):
        steps[s] = nstep
