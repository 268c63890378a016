"""Robustness ensemble (Appendix B).

Member k solves Eq 15 with b' = b (1 + η_k ξ_k), ξ_k ~ U[−1, 1] per entry, η_k ~ U[η_lo, η_hi],
and δ_k, σ_k log-uniform in their ranges (default [0.01, 100]). All random numbers are drawn up
front from one seeded generator, so the members are the same whether they are solved in this
process or spread over a process pool — and each worker compiles the DPP problem once per
system and re-solves it for its members with one persistent Clarabel solver (created at the
nominal point, so a member's bits do not depend on the worker or on the members before it). The
pool is spawned once per process and reused. Per path: median, quartiles, Tukey whiskers (most
extreme member within 1.5 IQR of the box), mean μ_p, standard deviation σ_p, and the stability
score score_p = 1/(1 + σ_p/μ_p) (0 for a path that never carries flow).
"""
from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from cow_inversion.options import EnsembleOptions
from cow_inversion.solve import PathFlowProblem

_WORKER = {}
_POOL = {}          # persistent worker pools by size (spawned once per process)
CHUNKS_PER_WORKER = 4


def draw(spec: EnsembleOptions, n_b: int):
    """(b factors (members × n_b), δ (members,), σ (members,), η (members,))."""
    rng = np.random.default_rng(spec.seed)
    eta = rng.uniform(spec.eta[0], spec.eta[1], spec.members)
    xi = rng.uniform(-1.0, 1.0, (spec.members, n_b))
    lo, hi = np.log10(spec.delta_range)
    delta = 10.0 ** rng.uniform(lo, hi, spec.members)
    lo, hi = np.log10(spec.sigma_range)
    sigma = 10.0 ** rng.uniform(lo, hi, spec.members)
    return 1.0 + eta[:, None] * xi, delta, sigma, eta


def system_key(system, solver) -> str:
    """Content hash of a system: a worker recompiles only for a different system."""
    import hashlib

    h = hashlib.sha1()
    for arr in (system.W.indptr, system.W.indices, system.W.data, system.b, system.R_p):
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(solver.encode())
    return h.hexdigest()


def _problem(system, solver, key):
    """The worker's compiled problem for this system (compiled once per system)."""
    if _WORKER.get("key") != key:
        _WORKER["problem"] = PathFlowProblem(system, solver, persistent=True)
        _WORKER["key"] = key
    return _WORKER["problem"]


def _solve_chunk(args):
    system, solver, key, b_rows, deltas, sigmas = args
    prob = _problem(system, solver, key)
    return np.array([prob.solve(b, d, s).x for b, d, s in zip(b_rows, deltas, sigmas)])


def pool(workers: int) -> ProcessPoolExecutor:
    """A persistent pool of ``workers`` spawned processes (never fork a process that runs
    DDS threads); created on first use and reused by later ensembles."""
    if workers not in _POOL:
        _POOL[workers] = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))
    return _POOL[workers]


def shutdown_pools():
    for p in _POOL.values():
        p.shutdown(cancel_futures=True)
    _POOL.clear()


def run_ensemble(system, spec: EnsembleOptions, solver="CLARABEL", workers=1, rebuild=None):
    """x of every member (members × paths) and the wall time.

    ``rebuild`` (the baselines of the DPP benchmark, serial): "parametric" builds the
    Parameter problem anew for every member (compiled every time, one fresh solver), "constant"
    builds it with the member's data as constants (no DPP)."""
    factors, delta, sigma, _ = draw(spec, len(system.b))
    b = system.b[None, :] * factors
    key = system_key(system, solver)
    t0 = time.perf_counter()
    if rebuild is not None:
        xs = np.array([PathFlowProblem(system, solver, parametric=rebuild == "parametric")
                       .solve(b[k], delta[k], sigma[k]).x for k in range(spec.members)])
    elif workers <= 1:
        xs = _solve_chunk((system, solver, key, b, delta, sigma))
    else:
        # more chunks than workers: a worker that is slowed (a shared core) takes fewer; a
        # member's bits do not depend on which worker solves it
        chunks = [c for c in np.array_split(np.arange(spec.members), CHUNKS_PER_WORKER * workers)
                  if len(c)]
        parts = list(pool(workers).map(
            _solve_chunk, [(system, solver, key, b[c], delta[c], sigma[c]) for c in chunks]))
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
