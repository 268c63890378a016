"""The sparse path-flow inversion (Eq 15), built once with cvxpy Parameters and re-solved.

    min_{x ≥ 0}  ½ ‖W x − b‖² + δ ‖x‖₁ + σ Σ_p R_p x_p²

Scaling: the problem is posed in one consistent unit system, flows in µL/s (mm³/s) and
resistances in mmHg·s/µL, so that δ and σ in the paper's range [0.01, 100] weigh the sparsity
and pumping-cost terms against a data term of O(10³–10⁶) and the solver sees O(1)–O(10³)
numbers. Results are returned in mL/s. With x ≥ 0, ‖x‖₁ = Σ x, so the problem is a QP.

The problem is DPP-compliant in b, δ, σ (checked at construction): cvxpy compiles it once and
each solve only assigns the Parameters. Solver choice: CLARABEL (interior point, like the
paper's SDPT3) with OSQP and SCS as fall-backs; a failed solve reports the solver status.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError

UL_PER_ML = 1000.0
SOLVERS = ("CLARABEL", "OSQP", "SCS")


@dataclass
class InversionResult:
    x: np.ndarray               # path flows, mL/s
    status: str
    solver: str
    objective: float
    residual_rel: float         # ‖W x − b‖ / ‖b‖
    active_paths: int
    solve_s: float


def eq15_objective(x, W, b, delta, sigma, sqrt_r):
    """Eq 15: ½ ‖W x − b‖² + δ Σ x + σ Σ_p (√R_p x_p)² (x ≥ 0, so ‖x‖₁ = Σ x); b, δ, σ may
    be cvxpy Parameters or constants. Units: x and b in µL/s, √R_p in √(mmHg·s/µL)."""
    import cvxpy as cp

    return (0.5 * cp.sum_squares(W @ x - b) + delta * cp.sum(x)
            + sigma * cp.sum_squares(cp.multiply(sqrt_r, x)))


class PathFlowProblem:
    """Eq 15 for one path system. ``parametric=True`` (the default): b, δ, σ are Parameters,
    compiled once and re-solved by assigning them. ``parametric=False``: a problem built with
    the data of one solve as constants (no DPP) — the baseline of the DPP benchmark, as a user
    without Parameters would rebuild it for every ensemble member."""

    def __init__(self, system, solver="CLARABEL", parametric=True):
        if solver not in SOLVERS:
            raise ConfigError(f"inversion.solver must be one of {', '.join(SOLVERS)}")
        import cvxpy as cp   # imported on first use: ~0.7 s, paid by the node's warm-up

        self.system = system
        self.solver = solver
        self.parametric = parametric
        m = system.W.shape[1]
        self.x = cp.Variable(m, nonneg=True)
        self._sqrt_r = np.sqrt(system.R_p / UL_PER_ML)    # mmHg·s/µL
        self.problem = None                                # (built per solve otherwise)
        if parametric:
            self.b = cp.Parameter(system.W.shape[0])
            self.delta = cp.Parameter(nonneg=True)
            self.sigma = cp.Parameter(nonneg=True)
            self.problem = cp.Problem(cp.Minimize(eq15_objective(
                self.x, system.W, self.b, self.delta, self.sigma, self._sqrt_r)))
            if not self.problem.is_dcp(dpp=True):
                raise NumericalError("inversion: the problem is not DPP-compliant")

    def solve(self, b=None, delta=1e-3, sigma=1e-3) -> InversionResult:
        import time

        import cvxpy as cp

        b_ml = self.system.b if b is None else np.asarray(b, float)
        if not np.all(np.isfinite(b_ml)):
            raise NumericalError(f"inversion: non-finite data b at row "
                                 f"{int(np.flatnonzero(~np.isfinite(b_ml))[0])} (NaN/inf flow)")
        t0 = time.perf_counter()
        if self.parametric:
            self.b.value = b_ml * UL_PER_ML
            self.delta.value = float(delta)
            self.sigma.value = float(sigma)
        else:
            self.problem = cp.Problem(cp.Minimize(eq15_objective(
                self.x, self.system.W, b_ml * UL_PER_ML, float(delta), float(sigma),
                self._sqrt_r)))
        order = [self.solver] + [s for s in SOLVERS if s != self.solver]
        last = None
        for name in order:
            try:
                # warm_start=False: a fresh solver state each time (the DPP compilation stays
                # cached), so a member gives the same bits wherever it is solved
                self.problem.solve(solver=name, warm_start=False)
            except (cp.error.SolverError, ValueError) as exc:
                last = f"{name}: {exc}"
                continue
            status = self.problem.status
            if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and self.x.value is not None:
                x = np.maximum(np.asarray(self.x.value, float), 0.0) / UL_PER_ML
                w = self.system.W
                res = np.linalg.norm(w @ x - b_ml) / max(np.linalg.norm(b_ml), 1e-300)
                tol = 1e-6 * max(x.max(), 1e-12)
                return InversionResult(x, status, name, float(self.problem.value),
                                       float(res), int(np.sum(x > tol)),
                                       time.perf_counter() - t0)
            last = f"{name}: status {status}"
        raise NumericalError(f"inversion: the QP could not be solved ({last})")


def warm_up():
    """cvxpy's first compilation and solve (lazy imports, solver set-up) on a 2-path problem."""
    import scipy.sparse as sp

    from cow_inversion.system import PathSystem

    w = sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 0.0]]))
    PathFlowProblem(PathSystem(w, np.array([2.0, 1.0]), np.array([1.0, 1.0]),
                               np.array([0, 1]), 2, 0, 0)).solve()
