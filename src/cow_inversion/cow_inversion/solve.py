"""The sparse path-flow inversion (Eq 15), built once with cvxpy Parameters and re-solved.

    min_{x ≥ 0}  ½ ‖W x − b‖² + δ ‖x‖₁ + σ Σ_p R_p x_p²

Scaling: the problem is posed in one consistent unit system, flows in µL/s (mm³/s) and
resistances in mmHg·s/µL, so that δ and σ in the paper's range [0.01, 100] weigh the sparsity
and pumping-cost terms against a data term of O(10³–10⁶) and the solver sees O(1)–O(10³)
numbers. Results are returned in mL/s. With x ≥ 0, ‖x‖₁ = Σ x, so the problem is a QP; the
pumping-cost term is written as Σ R_p x_p² on x itself, so the solver sees x and the residual
W x − b as its only variables (the quadratic form keeps the compilation linear in the
number of paths; an elementwise square of x compiled nine times slower at 3,400 paths).

The problem is DPP-compliant in b, δ, σ (checked at construction): cvxpy compiles it once and
each solve only assigns the Parameters. Solver choice: CLARABEL (interior point, like the
paper's SDPT3) with OSQP and SCS as fall-backs; a failed solve reports the solver status.

Persistent Clarabel solver (``persistent=True``, used by the ensemble): the solver object is
kept between solves and each solve writes only the data that change into it (resolve.py:
Clarabel's data update, fed by cvxpy's compiled parameter maps; no new allocation, ordering or
symbolic factorisation). The update keeps the Ruiz equilibration of the data the solver was
created with, so that creation is always at the same nominal point — the system's own b with
δ = σ = 1, the geometric centre of the ensemble's ranges — and a given (b, δ, σ) gives the same
bits in any process and after any sequence of earlier solves. Clarabel's presolve (which would
forbid data updates) is off: it only removes rows with infinite bounds, and Eq 15 has none.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError, NumericalError
from cow_inversion.options import SOLVERS

UL_PER_ML = 1000.0
CLARABEL_OPTS = {"presolve_enable": False}     # presolve forbids the persistent data update


@dataclass
class InversionResult:
    x: np.ndarray               # path flows, mL/s
    status: str
    solver: str
    objective: float
    residual_rel: float         # ‖W x − b‖ / ‖b‖
    active_paths: int
    solve_s: float


def eq15_objective(x, W, b, delta, sigma, r_p):
    """Eq 15: ½ ‖W x − b‖² + δ Σ x + σ Σ_p R_p x_p² (x ≥ 0, so ‖x‖₁ = Σ x); b, δ, σ may be
    cvxpy Parameters or constants. Units: x and b in µL/s, R_p in mmHg·s/µL."""
    import cvxpy as cp
    import scipy.sparse as sp

    # diag(R_p) is PSD by construction (R_p ≥ 0): psd_wrap skips cvxpy's eigenvalue check
    return (0.5 * cp.sum_squares(W @ x - b) + delta * cp.sum(x)
            + sigma * cp.quad_form(x, cp.psd_wrap(sp.diags(r_p))))


class PathFlowProblem:
    """Eq 15 for one path system. ``parametric=True`` (the default): b, δ, σ are Parameters,
    compiled once and re-solved by assigning them. ``parametric=False``: a problem built with
    the data of one solve as constants (no DPP) — the baseline of the DPP benchmark, as a user
    without Parameters would rebuild it for every ensemble member. ``persistent`` (Clarabel
    only, for many re-solves): keep the solver and update its data between solves (module
    docstring); False = a new solver for every solve (no priming solve: the cheaper choice
    for a single solve)."""

    def __init__(self, system, solver="CLARABEL", parametric=True, persistent=False):
        if solver not in SOLVERS:
            raise ConfigError(f"inversion.solver must be one of {', '.join(SOLVERS)}")
        import cvxpy as cp   # imported on first use: ~0.7 s, paid by the node's warm-up

        self.system = system
        self.solver = solver
        self.parametric = parametric
        self.persistent = persistent and parametric and solver == "CLARABEL"
        self._direct = None                      # the persistent solver (resolve.py), once made
        self.not_persistent_because = None
        m = system.W.shape[1]
        self.x = cp.Variable(m)       # x ≥ 0 as a constraint: cvxpy keeps x itself in its program
        self._r_p = system.R_p / UL_PER_ML                 # mmHg·s/µL
        self.problem = None                                # (built per solve otherwise)
        if parametric:
            self.b = cp.Parameter(system.W.shape[0])
            self.delta = cp.Parameter(nonneg=True)
            self.sigma = cp.Parameter(nonneg=True)
            self.problem = cp.Problem(cp.Minimize(eq15_objective(
                self.x, system.W, self.b, self.delta, self.sigma, self._r_p)), [self.x >= 0])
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
        if self.persistent and self._direct is None:
            self._prime()
        values = (b_ml * UL_PER_ML, float(delta), float(sigma))
        if not self.parametric:
            self.problem = cp.Problem(cp.Minimize(eq15_objective(
                self.x, self.system.W, b_ml * UL_PER_ML, float(delta), float(sigma),
                self._r_p)), [self.x >= 0])
        order = [self.solver] + [s for s in SOLVERS if s != self.solver]
        last = None
        for name in order:
            try:
                x_ul, status, value = self._solve_with(name, values)
            except (cp.error.SolverError, ValueError) as exc:
                last = f"{name}: {exc}"
                continue
            if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and x_ul is not None:
                x = np.maximum(np.asarray(x_ul, float), 0.0) / UL_PER_ML
                w = self.system.W
                res = np.linalg.norm(w @ x - b_ml) / max(np.linalg.norm(b_ml), 1e-300)
                tol = 1e-6 * max(x.max(), 1e-12)
                return InversionResult(x, status, name, float(value), float(res),
                                       int(np.sum(x > tol)), time.perf_counter() - t0)
            last = f"{name}: status {status}"
        raise NumericalError(f"inversion: the QP could not be solved ({last})")

    def _solve_with(self, name, values):
        """One solve at ``values`` = (b in µL/s, δ, σ): (x in µL/s or None, cvxpy status,
        objective). Clarabel with a persistent solver: its data update (resolve.py), the
        Parameters untouched. Otherwise cvxpy's solve with a fresh solver state
        (warm_start=False), so a member gives the same bits wherever it is solved; a fall-back
        solve leaves the persistent solver as it is."""
        if self._direct is not None and name == "CLARABEL":
            return self._direct.solve(values)
        if self.parametric:                  # (cvxpy validates a value on assignment: ~0.3 ms)
            self.b.value, self.delta.value, self.sigma.value = values
        opts = CLARABEL_OPTS if name == "CLARABEL" else {}
        self.problem.solve(solver=name, warm_start=False, **opts)
        return self.x.value, self.problem.status, self.problem.value

    def _prime(self):
        """Create the persistent Clarabel solver at the nominal point (b of the system,
        δ = σ = 1), whose equilibration every later data update keeps. If it cannot be made,
        solves go through cvxpy with a fresh solver (the member's own solve reports a failure),
        and ``not_persistent_because`` says why."""
        from cow_inversion.resolve import DirectResolve

        self.b.value = self.system.b * UL_PER_ML
        self.delta.value = 1.0
        self.sigma.value = 1.0
        try:
            self._direct = DirectResolve(self.problem, (self.b, self.delta, self.sigma),
                                         self.x, CLARABEL_OPTS)
        except (ValueError, KeyError, AttributeError, NumericalError) as exc:
            # e.g. another cvxpy whose compiled program differs: the same Eq 15 through cvxpy
            self.persistent = False
            self.not_persistent_because = str(exc) or type(exc).__name__


def warm_up():
    """cvxpy's first compilation and solve (lazy imports, solver set-up) on a 2-path problem."""
    import scipy.sparse as sp

    from cow_inversion.system import PathSystem

    w = sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 0.0]]))
    PathFlowProblem(PathSystem(w, np.array([2.0, 1.0]), np.array([1.0, 1.0]),
                               np.array([0, 1]), 2, 0, 0)).solve()
