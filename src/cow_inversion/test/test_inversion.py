"""Path-flow inversion (Eq 13–16, Appendix B)."""
import numpy as np
import pytest

from cow_inversion.attribution import sink_source_flows, theta
from cow_inversion.paths import PathLimitError, count_paths, enumerate_paths
from cow_inversion.solve import PathFlowProblem
from cow_inversion.system import build_system


def loop_network():
    """Two sources, a communicating segment (a loop through the aorta), three sinks.

        AO ─S1→ N1 ─a→ o1                 paths: S1→o1 (x=3), S1→c→o2 (x=2),
               N1 ─c→ N2 ─d→ o2                  S2→o3 (x=1.5), S2→e→o2 (x=2.5)
        AO ─S2→ N3 ─b→ o3
               N3 ─e→ N2
    Flows merge at N2 but do not split after it, so the path flows are unique."""
    nodes = ["AO", "N1", "N2", "N3", "o1", "o2", "o3"]
    segs = [("S1", "AO", "N1"), ("S2", "AO", "N3"), ("a", "N1", "o1"), ("c", "N1", "N2"),
            ("d", "N2", "o2"), ("b", "N3", "o3"), ("e", "N3", "N2")]
    flows = np.array([5.0, 4.0, 3.0, 2.0, 4.5, 1.5, 2.5])
    topo = {"nodes": [{"id": n, "xyz": [0, 0, 0]} for n in nodes], "aortic_node": "AO",
            "segments": [{"id": s, "label": s, "from": a, "to": b, "model": "1d"}
                         for s, a, b in segs],
            "sources": [{"segment": "S1", "label": "RICA", "node": "AO"},
                        {"segment": "S2", "label": "LICA", "node": "AO"}],
            "sinks": [{"node": "o1", "territory": "RMCA"}, {"node": "o2", "territory": "RACA"},
                      {"node": "o3", "territory": "LMCA"}]}
    exact = {("RICA", "o1"): 3.0, ("RICA", "o2"): 2.0, ("LICA", "o3"): 1.5,
             ("LICA", "o2"): 2.5}
    return topo, flows, np.array([3.0, 4.5, 1.5]), exact


def test_hand_built_loop_recovered():
    topo, q, q_out, exact = loop_network()
    paths = enumerate_paths(topo, q)
    assert paths.n_paths == 4
    system = build_system(paths, topo, q, np.ones(len(q)), q_out)
    res = PathFlowProblem(system).solve(delta=1e-6, sigma=1e-6)
    src = [s["label"] for s in topo["sources"]]
    for p in range(paths.n_paths):
        key = (src[paths.source_of[p]], topo["sinks"][paths.sink_of[p]]["node"])
        assert abs(res.x[p] - exact[key]) / exact[key] < 1e-3
    assert res.residual_rel < 1e-5
    th = theta(sink_source_flows(paths, res.x, 3, 2))
    assert np.allclose(th.sum(axis=1), 1.0)
    assert th[1] == pytest.approx([2.0 / 4.5, 2.5 / 4.5], rel=1e-3)


def test_flow_directions_and_threshold():
    topo, q, q_out, _ = loop_network()
    q = q.copy()
    q[3] = 0.0                       # the communicating segment carries nothing
    paths = enumerate_paths(topo, q, threshold=1e-9)
    assert paths.excluded == ["c"] and paths.n_paths == 3
    q[3] = -2.0                      # reversed: c is now traversed N2 → N1
    assert count_paths(topo, q) == 4         # S1→a, S2→b, S2→e→d and S2→e→c→a
    paths = enumerate_paths(topo, q)
    segs = {tuple(topo["segments"][i]["id"] for i in paths.segments_of(p))
            for p in range(paths.n_paths)}
    assert ("S2", "e", "c", "a") in segs


def test_path_limit_message():
    topo, q, _, _ = loop_network()
    with pytest.raises(PathLimitError) as e:
        enumerate_paths(topo, q, max_paths=3)
    assert "4 paths" in str(e.value) and "flow_threshold" in str(e.value)


def test_dpp_compiled_once_and_resolved():
    topo, q, q_out, _ = loop_network()
    paths = enumerate_paths(topo, q)
    system = build_system(paths, topo, q, np.ones(len(q)), q_out)
    prob = PathFlowProblem(system)
    assert prob.problem.is_dcp(dpp=True)
    r1 = prob.solve(delta=1e-6, sigma=1e-6)
    cache = prob.problem._cache.param_prog
    assert cache is not None                       # the parametrised program was built
    r2 = prob.solve(system.b * 1.1, delta=1e-6, sigma=1e-6)
    assert prob.problem._cache.param_prog is cache  # and reused: not compiled again
    assert np.allclose(r2.x, 1.1 * r1.x, rtol=1e-3)


def test_persistent_solver_is_updated_and_history_free():
    # one Clarabel solver object serves every solve (data update), and a member's result does
    # not depend on what was solved before it, nor on a fall-back solve in between
    topo, q, q_out, _ = loop_network()
    paths = enumerate_paths(topo, q)
    system = build_system(paths, topo, q, np.linspace(1.0, 2.0, len(q)), q_out)
    members = [(system.b * f, d, s) for f, d, s in ((1.05, 0.3, 2.0), (0.9, 20.0, 0.05),
                                                     (1.1, 0.01, 60.0))]
    prob = PathFlowProblem(system, persistent=True)
    first = [prob.solve(*m).x for m in members]
    solver = prob._direct.solver
    assert prob.not_persistent_because is None
    again = [prob.solve(*m).x for m in reversed(members)][::-1]
    assert prob._direct.solver is solver                          # updated, not rebuilt
    assert prob.solve(*members[0]).solver == "CLARABEL"
    prob._solve_with("OSQP", (members[2][0] * 1e3, *members[2][1:]))     # a fall-back solve
    after = prob.solve(*members[1]).x
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    assert np.array_equal(after, first[1])
    fresh = [PathFlowProblem(system).solve(*m).x for m in members]
    for a, b in zip(first, fresh):            # the same optimum, within the solver tolerance
        assert np.allclose(a, b, rtol=1e-5, atol=1e-7 * system.b.max())


def test_direct_resolve_data_are_cvxpys_at_any_parameter_point():
    # the persistent solver's data come from cvxpy's compiled maps: at a point other than the
    # nominal one they equal, entry by entry, what cvxpy itself would hand Clarabel
    import cvxpy as cp
    import scipy.sparse as sp

    topo, q, q_out, _ = loop_network()
    paths = enumerate_paths(topo, q)
    system = build_system(paths, topo, q, np.linspace(1.0, 2.0, len(q)), q_out)
    prob = PathFlowProblem(system, persistent=True)
    prob.solve()
    values = (system.b * np.linspace(0.9, 1.1, len(system.b)) * 1e3, 3.7, 0.02)
    mine = prob._direct.data(values)
    prob.b.value, prob.delta.value, prob.sigma.value = values
    data, _, _ = prob.problem.get_problem_data(cp.CLARABEL, solver_opts={"presolve_enable": False})
    assert np.array_equal(mine["P"], sp.triu(data["P"]).tocsc().data)
    assert np.array_equal(mine["q"], data["c"]) and np.array_equal(mine["b"], data["b"])
    assert np.array_equal(mine["A"], data["A"].data)
    res = prob.solve(values[0] / 1e3, *values[1:])
    prob.problem.solve(solver="CLARABEL", presolve_enable=False)
    assert res.status == prob.problem.status == "optimal"
    assert res.objective == pytest.approx(prob.problem.value, rel=1e-9)
    assert np.allclose(res.x * 1e3, prob.x.value, rtol=1e-6, atol=1e-9 * system.b.max())


def test_constant_data_problem_solves_the_same_eq15():
    # the DPP benchmark's baseline: Eq 15 built with constants, not a different problem
    topo, q, q_out, _ = loop_network()
    paths = enumerate_paths(topo, q)
    system = build_system(paths, topo, q, np.ones(len(q)), q_out)
    b = system.b * 1.05
    const = PathFlowProblem(system, parametric=False)
    rc = const.solve(b, delta=0.3, sigma=2.0)
    rp = PathFlowProblem(system).solve(b, delta=0.3, sigma=2.0)
    assert not const.problem.parameters() and rc.x.max() > 0.1 * system.b.max()
    assert rc.status == rp.status == "optimal"
    assert np.allclose(rc.x, rp.x, rtol=1e-6, atol=1e-9)
    assert abs(rc.objective - rp.objective) <= 1e-6 * abs(rp.objective)


def collateral_network():
    """One source feeding an ACA outlet o1 and, through an occluded M1 (no flow), nothing of an
    MCA outlet o2; a pial anastomosis o1 → o2 carries what o2 receives.

        AO ─S→ J ─a→ o1 ─LMA→ o2        S = 5, a = 5, LMA = 2: o1's bed takes 3, o2's 2
               J ─m→ o2 (occluded, 0)
    Paths: S→a ending at o1, and S→a→LMA ending at o2 (it crosses the collateral)."""
    segs = [("S", "AO", "J", "1d"), ("a", "J", "o1", "1d"), ("m", "J", "o2", "occluded"),
            ("LMA", "o1", "o2", "collateral")]
    topo = {"nodes": [{"id": n, "xyz": [0, 0, 0]} for n in ("AO", "J", "o1", "o2")],
            "aortic_node": "AO",
            "segments": [{"id": s, "label": s, "from": a, "to": b, "model": m}
                         for s, a, b, m in segs],
            "sources": [{"segment": "S", "label": "RICA", "node": "AO"}],
            "sinks": [{"node": "o1", "territory": "RACA"}, {"node": "o2", "territory": "RMCA"}]}
    return topo, np.array([5.0, 5.0, 0.0, 2.0]), np.array([3.0, 2.0])


def test_paths_cross_territories_through_a_collateral():
    from cow_inversion.attribution import collateral_share

    topo, q, q_out = collateral_network()
    assert count_paths(topo, q) == 2
    paths = enumerate_paths(topo, q)
    assert paths.n_paths == 2
    ends = sorted((topo["sinks"][paths.sink_of[p]]["node"],
                   tuple(topo["segments"][i]["id"] for i in paths.segments_of(p)))
                  for p in range(2))
    assert ends == [("o1", ("S", "a")), ("o2", ("S", "a", "LMA"))]
    system = build_system(paths, topo, q, np.ones(len(q)), q_out)
    res = PathFlowProblem(system).solve(delta=1e-6, sigma=1e-6)
    x = {topo["sinks"][paths.sink_of[p]]["node"]: res.x[p] for p in range(2)}
    assert x["o1"] == pytest.approx(3.0, rel=1e-3) and x["o2"] == pytest.approx(2.0, rel=1e-3)
    share = collateral_share(paths, res.x, topo)
    assert share["RMCA"] == pytest.approx(1.0) and share["RACA"] == 0.0
