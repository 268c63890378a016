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
def _lw_interior(A, Q, lo, n, dt, r, law, a0, b, rho, kr, Qh, F, S):
    """Two-step Lax–Wendroff update of the interior nodes lo+1 .. lo+n-2 (r = Δt/Δx).

    Half step:  U*_{i+½} = ½(U_i + U_{i+1}) − Δt/(2Δx) (F_{i+1} − F_i) + Δt/4 (S_i + S_{i+1})
    Full step:  U_i ← U_i − Δt/Δx (F*_{i+½} − F*_{i−½}) + Δt/2 (S*_{i−½} + S*_{i+½})
    with F = (Q, Q²/A + B), S = (0, −K_R Q/A). Pass 1 forms the node fluxes and the half-step
    state, with its fluxes (F, S now at half nodes); pass 2 the full step."""
    a = A[lo:lo + n]
    q = Q[lo:lo + n]
    hr = 0.5 * r
    qd = 0.25 * dt * kr
    fd = 0.5 * dt * kr
    cb = b / (2.0 * rho) if law == 0 else b / (3.0 * rho * a0)
    a1 = a[0]
    q1 = q[0]
    inv = 1.0 / a1
    f1 = q1 * q1 * inv + (cb * a1 * a1 if law == 0 else cb * a1 * math.sqrt(a1))
    s1 = q1 * inv
    for i in range(n - 1):
        a2 = a[i + 1]
        q2 = q[i + 1]
        inv = 1.0 / a2
        f2 = q2 * q2 * inv + (cb * a2 * a2 if law == 0 else cb * a2 * math.sqrt(a2))
        s2 = q2 * inv
        ah = 0.5 * (a1 + a2) - hr * (q2 - q1)
        qh = 0.5 * (q1 + q2) - hr * (f2 - f1) - qd * (s1 + s2)
        Qh[i] = qh
        inv = 1.0 / ah
        F[i] = qh * qh * inv + (cb * ah * ah if law == 0 else cb * ah * math.sqrt(ah))
        S[i] = qh * inv
        a1, q1, f1, s1 = a2, q2, f2, s2
    for i in range(1, n - 1):
        a[i] -= r * (Qh[i] - Qh[i - 1])
        q[i] += -r * (F[i] - F[i - 1]) - fd * (S[i - 1] + S[i])


@njit(cache=True, inline="always", error_model="numpy")
def _c_phi(law, a, a0, b, rho, kc, sq0):
    """(c, Φ) at area a; for the paper's law with kc = √(β/ρ), sq0 = √A₀ precomputed, one
    square root: c = kc √A, Φ = 2 kc (√A − √A₀)."""
    if law == 0:
        sa = math.sqrt(a)
        return kc * sa, 2.0 * kc * (sa - sq0)
    return wave_speed(law, a, a0, b, rho), phi(law, a, a0, b, rho)


@njit(cache=True, inline="always", error_model="numpy")
def _trace(A, Q, j0, j1, sign, dt, r, law, a0, b, rho, kr, kc, sq0):
    """Outgoing invariant at an end node j0 (neighbour j1): W = u + sign·Φ traced back along
    λ = u + sign·c to time t_n and interpolated linearly between j0 and j1 (sign = −1 at the
    inlet: W₂ = u − Φ; +1 at the outlet: W₁ = u + Φ), plus the friction acting along the
    characteristic, dW/dt = −K_R u/A. r = Δt/Δx."""
    i0 = 1.0 / A[j0]
    i1 = 1.0 / A[j1]
    u0 = Q[j0] * i0
    u1 = Q[j1] * i1
    c0, f0 = _c_phi(law, A[j0], a0, b, rho, kc, sq0)
    _, f1 = _c_phi(law, A[j1], a0, b, rho, kc, sq0)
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
def _step(s, A, Q, lo, hi, n, dt, left, right, dx, a0, b, p_ref, law, rho, kr, ltype, rtype,
          wk, wk_state, sa, sb, Qh, F, S, check, traces, trow):
    """One time step of segment s (interior + both ends) to boundary values ``left`` (pressure
    or flow) and ``right`` (pressure) at t + Δt; returns a status code."""
    kc = math.sqrt(b / rho)
    sq0 = math.sqrt(a0)
    r = dt / dx                              # Courant ratio Δt/Δx, s/m
    w_in = _trace(A, Q, lo, lo + 1, -1.0, dt, r, law, a0, b, rho, kr, kc, sq0)
    w_out = _trace(A, Q, hi, hi - 1, 1.0, dt, r, law, a0, b, rho, kr, kc, sq0)
    traces[trow, 0] = w_in
    traces[trow, 1] = w_out
    _lw_interior(A, Q, lo, n, dt, r, law, a0, b, rho, kr, Qh, F, S)
    if ltype == J_TYPE:                      # set later by the junction solve
        pass
    elif ltype == P_TYPE:                      # inlet pressure: A from the tube law
        ab = area(law, left, a0, b, p_ref)
        A[lo] = ab
        Q[lo] = ab * (w_in + _c_phi(law, ab, a0, b, rho, kc, sq0)[1])
    else:                                    # inlet flow: A from Q = A (W₂ + Φ(A))
        ab = _solve_area(1, w_in, left, 0.0, 0.0, 0.0, law, a0, b, rho, p_ref, A[lo])
        if ab <= 0.0:
            return BAD_BC
        A[lo] = ab
        Q[lo] = left
    if rtype == J_TYPE:
        return OK
    if rtype == P_TYPE:                      # outlet pressure, optionally behind a stenosis
        if sa == 0.0 and sb == 0.0:
            ab = area(law, right, a0, b, p_ref)
        else:
            ab = _solve_area(0, w_out, right, 0.0, sa, sb, law, a0, b, rho, p_ref, A[hi])
        pc = 0.0
    else:                                    # Windkessel R₁ to the compliance pressure P_c
        pc = wk_state[s]
        ab = _solve_area(2, w_out, pc, wk[s, 0], 0.0, 0.0, law, a0, b, rho, p_ref, A[hi])
    if ab <= 0.0:
        return BAD_BC
    A[hi] = ab
    Q[hi] = ab * (w_out - _c_phi(law, ab, a0, b, rho, kc, sq0)[1])
    if rtype == WK_TYPE:                     # C dP_c/dt = Q − (P_c − P_out)/R₂
        wk_state[s] = pc + dt * (Q[hi] - (pc - wk[s, 3]) / wk[s, 1]) / wk[s, 2]
    if check:
        for j in range(lo, hi + 1):
            if not (A[j] > 0.0) or not math.isfinite(Q[j]):
                return BAD_AREA
    return OK


@njit(cache=True, error_model="numpy")
def _segment_cycle(s, A, Q, lo, n, dx, a0, b, p_ref, law, rho, kr, cfl, t_period, nt,
                   ltype, lrow, rtype, rrow, ptab, qtab, wk, wk_state, sa, sb,
                   qin, qout, qmid, amid, rint, vin, vout, steps, status):
    """Advance one independent segment over one period with its own CFL step, recording the
    samples t_k = k·T/nt and the cycle integrals (R_eff averaged over the samples, ∫Q_in dt,
    ∫Q_out dt). The wave speed is rescanned every CHECK_EVERY steps with a 5 % margin."""
    Qh = np.empty(n - 1)
    F = np.empty(n - 1)
    S = np.empty(n - 1)
    traces = np.empty((1, 2))
    hi = lo + n - 1
    mid = lo + (n - 1) // 2
    dts = t_period / nt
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
        q_in, q_out = Q[lo], Q[hi]
        w = (t + dt) / dts - (k - 1)            # position in the current sample interval
        code = _step(s, A, Q, lo, hi, n, dt, l0 + w * (l1 - l0), r0 + w * (r1 - r0), dx, a0, b,
                     p_ref, law, rho, kr, ltype, rtype, wk, wk_state, sa, sb, Qh, F, S, check,
                     traces, 0)
        if code != OK:
            status[s] = code
            return
        v_in += 0.5 * (q_in + Q[lo]) * dt
        v_out += 0.5 * (q_out + Q[hi]) * dt
        t += dt
        nstep += 1
    vin[s], vout[s] = v_in, v_out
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
    Qh = np.empty(nmax - 1)
    F = np.empty(nmax - 1)
    S = np.empty(nmax - 1)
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
            code = _step(s, A, Q, lo[s], h, n[s], dt, bnd[s, 0] + wpos * (bnd[s, 1] - bnd[s, 0]),
                         bnd[s, 2] + wpos * (bnd[s, 3] - bnd[s, 2]), dx[s], a0[s], b[s],
                         p_ref[s], law, rho, kr, ltype[s], rtype[s], wk, wk_state, sa[s], sb[s],
                         Qh, F, S, check, traces, s)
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
