"""Eq 15's DPP re-solve on a persistent Clarabel solver, fed from cvxpy's compiled maps.

DPP compiles Eq 15 once into a parametrised cone program: every entry of the solver's data
(P, q, A, b of  min ½ zᵀPz + qᵀz  s.t.  A z + s = b, s ∈ K) is a fixed linear function of the
parameter vector θ = [b; δ; σ; 1], a sparse tensor T with data = T θ. cvxpy's own re-solve
evaluates these maps, assembles scipy matrices, splits the offset column, takes triu(P), hands
all four to Clarabel, then maps the solution back through its reduction chain and evaluates the
objective's expression tree: about half of a 2.6 ms re-solve on the default network.

``DirectResolve`` takes the same tensors once from the compiled program (``get_problem_data``)
and per solve computes only the entries that change — the nonzeros of triu(P) (they hold σ),
q (δ) and the right-hand side b (the data b); the rows of T that feed A have no parameter
column here, and any that did would be updated too — and writes them into the persistent
solver as value vectors (Clarabel's data update: no allocation, ordering or symbolic
factorisation). At construction the data it builds at the nominal point are checked equal, bit
for bit, to the matrices cvxpy hands its own Clarabel call, and the solver is created from
cvxpy's data there; the path flows are the slice of Clarabel's primal z that cvxpy maps to x.

Units: those of the problem (flows in µL/s, resistances in mmHg·s/µL; solve.py).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cow_interfaces.errors import NumericalError


class DirectResolve:
    """The compiled data maps of one cvxpy Problem and a Clarabel solver kept across solves.

    ``problem`` is DPP with Parameters ``params`` (their values set: the nominal point, where
    the solver is created and equilibrated) and variable ``x``; ``opts`` are Clarabel settings
    (presolve must be off: it forbids data updates)."""

    def __init__(self, problem, params, x, opts):
        import clarabel
        import cvxpy as cp
        from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import (
            CLARABEL, dims_to_solver_cones)

        data, _, _ = problem.get_problem_data(cp.CLARABEL, solver_opts=opts)
        prog = data["param_prob"]
        self._cols = [(prog.param_id_to_col[p.id], p.size) for p in params]
        const = prog.param_id_to_col[-1]                       # the constant column of θ
        self._theta = np.zeros(prog.total_param_size + 1)
        self._theta[const] = 1.0
        self._x = slice(prog.var_id_to_col[x.id], prog.var_id_to_col[x.id] + x.size)
        self._status = CLARABEL.STATUS_MAP
        n = prog.x.size

        prog.reduced_P.cache()
        prog.reduced_A.cache()
        t_p = sp.csr_matrix(prog.reduced_P.reduced_mat)
        rows, indptr, shape = prog.reduced_P.problem_data_index
        cols = np.repeat(np.arange(shape[1]), np.diff(indptr))
        upper = rows <= cols                                   # triu(P), in CSC order
        self._p = t_p[np.flatnonzero(upper)]
        p_index = (rows[upper], np.concatenate([[0], np.cumsum(np.bincount(
            cols[upper], minlength=shape[1]))]))
        self._q = sp.csr_matrix(prog.q)                        # q and the objective offset
        t_a = sp.csr_matrix(prog.reduced_A.reduced_mat)
        a_rows, a_ptr, a_shape = prog.reduced_A.problem_data_index
        self._a = -t_a[:a_ptr[n]]                              # solver A = −A of the program
        self._b = t_a[a_ptr[n]:a_ptr[n + 1]]                   # the offset column: solver b
        self._b_rows = a_rows[a_ptr[n]:a_ptr[n + 1]]
        self._m = a_shape[0]
        # a part without a parameter column is evaluated once, here, not at every solve
        self._a_fixed = None if self._a.nnz > self._a[:, [const]].nnz else self._a @ self._theta
        self._p_fixed = None if self._p.nnz > self._p[:, [const]].nnz else self._p @ self._theta

        mine = self.data([p.value for p in params])
        p_data = sp.triu(data["P"]).tocsc()
        checks = {"P": (mine["P"], p_data.data),
                  "P's pattern": (np.concatenate(p_index), np.concatenate(
                      [p_data.indices, p_data.indptr])),
                  "q": (mine["q"], data["c"]), "A": (mine["A"], data["A"].data),
                  "A's pattern": (np.concatenate([a_rows[:a_ptr[n]], a_ptr[:n + 1]]),
                                  np.concatenate([data["A"].indices, data["A"].indptr])),
                  "b": (mine["b"], data["b"])}
        for name, (a, c) in checks.items():
            if a.shape != c.shape or not np.array_equal(a, c):
                raise NumericalError(f"inversion: the compiled Eq 15 data ({name}) differ from "
                                     "cvxpy's at the nominal point")
        settings = CLARABEL.parse_solver_opts(False, opts)
        self.solver = clarabel.DefaultSolver(p_data, data["c"], data["A"], data["b"],
                                             dims_to_solver_cones(data["dims"]), settings)

    def data(self, values) -> dict:
        """The solver's data at the parameter ``values`` (in the order of ``params``): q, b,
        the nonzeros of triu(P) and of A in Clarabel's CSC order, and the objective offset."""
        for (c, size), v in zip(self._cols, values):
            self._theta[c:c + size] = np.ravel(v)
        q = self._q @ self._theta
        b = np.zeros(self._m)
        b[self._b_rows] = self._b @ self._theta
        p = self._p @ self._theta if self._p_fixed is None else self._p_fixed
        a = self._a @ self._theta if self._a_fixed is None else self._a_fixed
        return {"P": p, "q": q[:-1], "A": a, "b": b, "offset": float(q[-1])}

    def solve(self, values):
        """Re-solve at the parameter ``values``: (x, cvxpy status, objective value). Only the
        data that depend on a parameter are written into the solver."""
        d = self.data(values)
        self.solver.update(q=d["q"], b=d["b"], **({"P": d["P"]} if self._p_fixed is None else {}),
                           **({"A": d["A"]} if self._a_fixed is None else {}))
        sol = self.solver.solve()
        status = self._status.get(str(sol.status), "solver_error")
        return np.asarray(sol.x)[self._x], status, float(sol.obj_val) + d["offset"]
