"""Robustness ensemble (Appendix B).

Member k solves Eq 15 with b' = b (1 + η_k ξ_k), ξ_k ~ U[−1, 1] per entry, η_k ~ U[η_lo, η_hi],
and δ_k, σ_k log-uniform in their ranges (default [0.01, 100]). All random numbers are drawn
up front from one seeded generator, so the members are the same whether they are solved in
this process or spread over a process pool — and each worker compiles the DPP problem once and
re-solves it for its members. Per path: median, quartiles, Tukey whiskers (most extreme member
within 1.5 IQR of the box), mean μ_p, standard deviation σ_p, and the stability score
score_p = 1/(1 + σ_p/μ_p) (0 for a path that never carries flow).
"""
from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from cow_inversion.solve import PathFlowProblem

_WORKER = {}


@dataclass
class EnsembleSpec:
    members: int
    eta: tuple = (0.05, 0.10)
    delta_range: tuple = (0.01, 100.0)
    sigma_range: tuple = (0.01, 100.0)
    seed: int = 2025


def draw(spec: EnsembleSpec, n_b: int):
    """(b factors (members × n_b), δ (members,), σ (members,), η (members,))."""
    rng = np.random.default_rng(spec.seed)
    eta = rng.uniform(spec.eta[0], spec.eta[1], spec.members)
    xi = rng.uniform(-1.0, 1.0, (spec.members, n_b))
    lo, hi = np.log10(spec.delta_range)
    delta = 10.0 ** rng.uniform(lo, hi, spec.members)
    lo, hi = np.log10(spec.sigma_range)
    sigma = 10.0 ** rng.uniform(lo, hi, spec.members)
    return 1.0 + eta[:, None] * xi, delta, sigma, eta


def _init(system, solver):
    _WORKER["problem"] = PathFlowProblem(system, solver)


def _solve_chunk(args):
    b_rows, deltas, sigmas = args
    prob = _WORKER["problem"]
    return np.array([prob.solve(b, d, s).x for b, d, s in zip(b_rows, deltas, sigmas)])


def run_ensemble(system, spec: EnsembleSpec, solver="CLARABEL", workers=1, rebuild=False):
    """x of every member (members × paths) and the wall time."""
    factors, delta, sigma, _ = draw(spec, len(system.b))
    b = system.b[None, :] * factors
    t0 = time.perf_counter()
    if rebuild:        # the baseline for the DPP benchmark: a new problem per member
        xs = np.array([PathFlowProblem(system, solver).solve(b[k], delta[k], sigma[k]).x
                       for k in range(spec.members)])
    elif workers <= 1:
        _init(system, solver)
        xs = _solve_chunk((b, delta, sigma))
    else:
        chunks = np.array_split(np.arange(spec.members), workers)
        ctx = mp.get_context("spawn")     # never fork a process that runs DDS threads
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init,
                                 initargs=(system, solver)) as pool:
            parts = list(pool.map(_solve_chunk, [(b[c], delta[c], sigma[c]) for c in chunks]))
        xs = np.vstack(parts)
    return xs, time.perf_counter() - t0


def statistics(xs: np.ndarray) -> dict:
    """Per-path ensemble statistics (arrays over paths)."""
    q1, med, q3 = np.percentile(xs, [25, 50, 75], axis=0)
    iqr = q3 - q1
    lo_lim, hi_lim = q1 - 1.5 * iqr, q3 + 1.5 * iqr
    inside_lo = np.where(xs >= lo_lim, xs, np.inf).min(axis=0)
    inside_hi = np.where(xs <= hi_lim, xs, -np.inf).max(axis=0)
    mean = xs.mean(axis=0)
    sd = xs.std(axis=0)
    score = np.divide(1.0, 1.0 + np.divide(sd, mean, out=np.full_like(sd, np.inf),
                                           where=mean > 0), out=np.zeros_like(sd),
                      where=mean > 0)
    return {"median": med, "q1": q1, "q3": q3, "whisker_lo": inside_lo, "whisker_hi": inside_hi,
            "mean": mean, "sd": sd, "score": score}
