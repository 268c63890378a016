"""The path-flow inversion (Eq 13–16, Appendix B) on the default network's 0D flows — the
baseline and a fetal-type PCA, from the in-process loop (CAM on, 1D off)."""
import numpy as np
import pytest

import cowsim
from cow_inversion.attribution import sink_source_flows, territory_attribution
from cow_inversion.ensemble import run_ensemble, statistics
from cow_inversion.options import EnsembleOptions
from cow_inversion.paths import enumerate_paths
from cow_inversion.solve import PathFlowProblem
from cow_inversion.system import build_system

ZEROD = {"heart": {"mode": "prescribed"}, "oned": {"enabled": False},
         "inversion": {"enabled": False}}


@pytest.fixture(scope="module")
def default_runs():
    base = cowsim.simulate("baseline", **ZEROD).raise_for_status()
    out = {}
    for name, edits in (("baseline", []), ("fetal_pca", [{"remove": "RP1"},
                        {"scale_radius": {"segment": "RPCoA", "factor": 1.4}}])):
        r = cowsim.simulate("baseline", variant=edits, baseline=base, **ZEROD)
        rec = r.raise_for_status().record
        topo, q = rec.topology, rec.mean_flow
        paths = enumerate_paths(topo, q)
        system = build_system(paths, topo, q, rec.segment_resistance, rec.outlet_flow)
        res = PathFlowProblem(system).solve(delta=1e-3, sigma=1e-3)
        terr = territory_attribution(sink_source_flows(paths, res.x, len(topo["sinks"]), 4),
                                     topo)
        out[name] = (topo, paths, system, res, terr)
    return out


def test_default_baseline_conservation_and_pattern(default_runs):
    topo, paths, system, res, terr = default_runs["baseline"]
    assert res.residual_rel < 1e-2
    for side in "RL":
        assert terr[f"{side}MCA"][f"{side}ICA"] >= 0.8          # MCA ← ipsilateral ICA
        pca = terr[f"{side}PCA"]
        assert pca["RVA"] + pca["LVA"] >= 0.8                  # PCA ← vertebrals
    for t, d in terr.items():
        assert sum(d.values()) == pytest.approx(1.0)
    aca_from = {s: terr["RACA"][s] + terr["LACA"][s] for s in ("RICA", "LICA")}
    assert min(aca_from.values()) > 0.5                        # ACA draw on both ICAs
    assert max(terr["RACA"]["LICA"], terr["LACA"]["RICA"]) > 0.01   # … across the ACoA


def test_fetal_pca_fed_by_ipsilateral_ica(default_runs):
    _, _, _, res, terr = default_runs["fetal_pca"]
    rpca = terr["RPCA"]
    assert rpca["RICA"] > 0.5 and rpca["RICA"] > rpca["RVA"] + rpca["LVA"]
    assert res.residual_rel < 1e-2


def test_ensemble_serial_equals_parallel(default_runs):
    _, _, system, _, _ = default_runs["baseline"]
    spec = EnsembleOptions(40, seed=7)
    serial, _ = run_ensemble(system, spec, workers=1)
    parallel, _ = run_ensemble(system, spec, workers=2)
    assert np.array_equal(serial, parallel)
    stats = statistics(serial)
    top = np.argsort(-stats["mean"])[:20]
    assert np.all((stats["score"][top] > 0) & (stats["score"][top] <= 1))
    assert np.all(stats["q1"] <= stats["median"]) and np.all(stats["median"] <= stats["q3"])
    assert np.all(stats["whisker_lo"] <= stats["q1"] + 1e-12)
    # a different seed gives a different ensemble
    other, _ = run_ensemble(system, EnsembleOptions(40, seed=8), workers=1)
    assert not np.array_equal(serial, other)
