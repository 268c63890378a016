"""Run figures checked for what they draw (issue 20)."""
import numpy as np

from cow_coordinator.figures import attribution_heatmap, path_name


def test_attribution_heatmap_labels_every_outlet_and_fits_its_scale(tmp_path):
    topo = {"sinks": [{"node": "o1", "territory": "RMCA", "label": None},
                      {"node": "o2", "territory": "RCER", "label": "RSCA"},
                      {"node": "o3", "territory": "RACA", "label": None},
                      {"node": "o4", "territory": "RMCA", "label": "M2a"}]}
    theta = np.array([[0.9, 0.1, 0, 0], [0, 0, 0.5, 0.3], [0.6, 0.4, 0, 0], [0.7, 0.2, 0, 0]])
    path = tmp_path / "att.png"
    d = attribution_heatmap(topo, theta, str(path), "t", ["RICA", "LICA", "RVA", "LVA"])
    assert path.stat().st_size > 3000
    assert d["rows"] == ["o3", "o1", "M2a", "RSCA"]          # RACA, RMCA × 2, then RCER
    assert d["groups"] == ["RACA", "RMCA", "RCER"]           # beyond the six: kept
    assert d["vmin"] == 0.0 and d["vmax"] == 0.9             # the data's range, not [0, 1]
    d = attribution_heatmap(topo, theta - 0.5, str(path), "t", ["RICA", "LICA", "RVA", "LVA"],
                            center=True)
    assert d["vmin"] == -0.5 and d["vmax"] == 0.5


def test_ensemble_paths_are_named_by_their_vessels():
    topo = {"segments": [{"id": "s1", "label": "RVA"}, {"id": "s2", "label": "BA"},
                         {"id": "s3", "label": "RP1"}, {"id": "s4", "label": "RPCoA"},
                         {"id": "s5", "label": None}, {"id": "s6", "label": "RMCA"},
                         {"id": "s7", "label": "RMa"}]}
    p = {"id": "p00007", "source": "RVA", "sink": "RMaab", "territory": "RMCA",
         "segments": ["s1", "s2", "s3", "s4", "s5", "s6", "s7"]}
    assert path_name(p, topo) == "RVA→BA→RP1→RPCoA→RMCA ⇒ RMaab"


def _circle_topology():
    """A square 'circle' of four canonical segments, one reversed, one occluded, and a distal
    branch far away (as the default network's ACA tree is)."""
    nodes = {"a": (-10, 0, 0), "b": (10, 0, 0), "c": (10, 20, 0), "d": (-10, 20, 0),
             "far": (0, 150, 0), "o": (12, 22, 0)}
    segs = [("s1", "a", "b", "RP1", "1d"), ("s2", "b", "c", "RPCoA", "1d"),
            ("s3", "c", "d", "ACoA", "1d"), ("s4", "d", "a", "LPCoA", "occluded"),
            ("s5", "d", "far", None, "1d"), ("s6", "c", "o", "RMCA", "1d")]
    topo = {"nodes": [{"id": k, "xyz": list(v)} for k, v in nodes.items()],
            "segments": [{"id": i, "from": a, "to": b, "label": lab, "model": m,
                          "radius_mm": 1.0} for i, a, b, lab, m in segs],
            "sinks": [{"node": "o", "territory": "RMCA"}, {"node": "far", "territory": "LACA"}]}
    return topo, np.array([1.0, -0.5, 0.25, 0.0, 2.0, 1.5])


def test_network_map_enlarges_the_circle_with_values_arrows_and_reversals(tmp_path):
    from cow_coordinator.figures import ORIENTATION, network_map

    topo, q = _circle_topology()
    path = tmp_path / "map.png"
    d = network_map(topo, q, str(path), "t", reversed_ids={"s2"})
    assert path.stat().st_size > 20000
    assert d["labels"] == ["RP1 +1.00", "RPCoA -0.50 ↻", "ACoA +0.25", "RMCA +1.50",
                           "LPCoA occluded"]
    assert all("patient's right" in x for x in d["xlabels"])
    assert all("anterior" in y for y in d["ylabels"])
    assert "neurological convention" in ORIENTATION


def test_collateral_map_labels_each_territory_with_its_retained_perfusion(tmp_path):
    from cow_coordinator.figures import collateral_map

    topo, _ = _circle_topology()
    topo["segments"].append({"id": "LMA_1", "from": "far", "to": "o", "label": "LMA_1",
                             "model": "collateral", "radius_mm": 0.2})
    block = {"grade": 3, "links": [{"label": "LMA_1", "mean_flow_ml_s": 0.1}],
             "territories": {"RMCA": {"retained": 0.4}, "LACA": {"retained": 0.99}}}
    path = tmp_path / "col.png"
    d = collateral_map(topo, block, str(path), "m1")
    assert path.stat().st_size > 10000
    assert d["territories"] == {"RMCA": "RMCA 40 %", "LACA": "LACA 99 %"}
    assert "collateral grade 3" in d["title"] and "patient's right" in d["xlabel"]


def test_the_run_figures_draw_their_axes_labels_and_legends(tmp_path):
    """Every figure of a run, drawn from a real run (0D + CAM, closed-loop heart, inversion with
    a small Appendix B ensemble), with the axes and labels it is meant to have."""
    import cowsim
    from cow_coordinator.figures import (ensemble_figure, heart_figures, path_name,
                                         velocity_waveforms, zarrinkoob_bars)

    res = cowsim.simulate("fetal_pca", oned={"enabled": False}, figures=False,
                          inversion={"ensemble": {"members": 12, "workers": 1}})
    assert res.converged, res.message
    rec, summ = res.record, res.summary
    d = zarrinkoob_bars(summ["zarrinkoob"], str(tmp_path / "z.png"), "fetal")
    (ax,) = d["axes"]
    assert ax["ylabel"] == "% of inlet / outlet total" and "within mean ± SD" in ax["title"]
    assert ax["legend"] == ["model", "Zarrinkoob 2015 mean ± SD"]
    d = heart_figures(rec.heart["waveforms"], str(tmp_path), "heart")
    assert [a["xlabel"] for a in d["axes"]] == ["volume (mL)", "time in cycle (s)"]
    assert d["axes"][0]["legend"] == ["left ventricle", "right ventricle"]
    assert d["axes"][1]["legend"] == ["aorta", "left ventricle", "left atrium"]
    names = [path_name(p, rec.topology) for p in rec.inversion["path_list"]]
    d = ensemble_figure(rec.inversion["ensemble_stats"], names, str(tmp_path / "e.png"), "ens")
    assert d["axes"][0]["ylabel"] == "path flow x_p (mL/s)" and d["suptitle"] == "ens"
    assert "stability score" in d["axes"][1]["title"]
    d = velocity_waveforms(rec, summ, str(tmp_path / "v.png"), "velocities")
    (ax,) = d["axes"]
    assert ax["xlabel"] == "time in the cycle (s)" and "Q/A (cm/s)" in ax["ylabel"]
    assert any(e.startswith("RMCA (0D cycle)  PI ") for e in ax["legend"])   # 1D off: the 0D cycle
    for f in ("z.png", "heart.png", "e.png", "v.png"):
        assert (tmp_path / f).stat().st_size > 10000, f
