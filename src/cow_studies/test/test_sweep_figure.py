"""The sweep figure (issue 20): titled with the segment and the severities, bisection runs
marked, no line through levels that were not computed."""
import pytest

from cow_studies.figures import sweep_figure


def _entry(level, acoa, rpcoa, rev):
    return {"level": level, "communicating": {"ACoA": {"mean_flow_ml_s": acoa},
                                              "RPCoA": {"mean_flow_ml_s": rpcoa}},
            "reversed": {"ACoA": rev, "RPCoA": rev}}


def test_sweep_figure_axes_labels_and_markers(tmp_path):
    entries = [_entry(0, -0.05, -0.1, False), _entry(50, 0.1, 0.3, True),
               _entry(24, -0.01, -0.02, False), _entry(25, 0.01, 0.01, True),
               _entry(80, 0.3, 0.9, True)]
    thresholds = {"ACoA": {"reverses": True, "level_pct": 25.0},
                  "RPCoA": {"reverses": True, "level_pct": 25.0}}
    path = tmp_path / "sweep.png"
    drawn = sweep_figure(entries, "RP1", str(path), "baseline", requested=[0, 50, 80],
                         thresholds=thresholds)
    assert path.stat().st_size > 5000
    assert drawn["title"] == "baseline: RP1 stenosis at 0, 50, 80 %"
    assert drawn["xlabel"] == "stenosis severity R_s of RP1 (%)"
    assert "mean flow (mL/s)" in drawn["ylabel"]
    assert drawn["legend"] == ["ACoA", "RPCoA", "LPCoA", "bisection run",
                               "↻ reversed against 0 %"]           # the marker explained
    assert drawn["data_lines"] == []                 # markers only
    drawn = sweep_figure(entries[:2], "RP1", str(path), "baseline", requested=[0, 50])
    assert "bisection run" not in drawn["legend"]
    drawn = sweep_figure(entries[:1], "RP1", str(path), "baseline", requested=[0])
    assert "↻ reversed against 0 %" not in drawn["legend"]       # nothing reversed
    # a level whose run failed: marked as such, its (absent) flows not drawn
    failed = {"level": 90, "communicating": {}, "reversed": {}, "status": "failed"}
    drawn = sweep_figure(entries[:2] + [failed], "RP1", str(path), "baseline",
                         requested=[0, 50, 90])
    assert drawn["legend"][-1] == "run failed"


def test_autoregulation_figure_draws_every_territory_with_and_without_cam(tmp_path):
    from cow_studies.figures import autoregulation_figure
    from cow_interfaces.labels import TERRITORIES

    rows = [{"p_mmHg": p, **{f"{t}_cam": 1.0 + 0.001 * p for t in TERRITORIES},
             **{f"{t}_nocam": p / 100 for t in TERRITORIES}} for p in (60, 100, 140)]
    drawn = autoregulation_figure(rows, 0.15, [60, 120], str(tmp_path / "a.png"), "x", 140)
    assert drawn["curves"] == list(TERRITORIES)
    assert drawn["legend"] == [f"{t} CAM" for t in TERRITORIES] + ["no CAM (passive beds)"]
    assert (tmp_path / "a.png").stat().st_size > 10000


def test_collateral_figure_bars_the_occluded_territory_against_grade(tmp_path):
    from cow_studies.collaterals import equivalent_diameter_mm
    from cow_studies.figures import collateral_figure
    from cow_network.collaterals import GRADES

    rows = [{"grade": g, "RMCA": k, "RACA": 1.0 - 0.01 * g, "RMCA_via": 1.0, "RACA_via": 0.0}
            for g, k in zip(range(5), (0.0, 0.01, 0.09, 0.4, 0.83))]
    doc = {"affected_territories": ["RMCA"], "ischaemic_threshold": 0.3, "occluded": ["RMCA"],
           "grade_table": {g: {"anastomoses_per_zone": GRADES[g][0],
                               "diameter_mm": GRADES[g][1]} for g in range(5)}}
    path = tmp_path / "c.png"
    d = collateral_figure(rows, doc, str(path), "m1")
    assert path.stat().st_size > 10000
    assert d["bars"] == ["RMCA"] and "RMCA (occluded side)" in d["legend"] and "RACA" in d["legend"]
    # the anastomoses of two zones as one vessel, (2 n d⁴)^¼: 20 of 0.4 mm ≈ one of 0.846 mm
    assert equivalent_diameter_mm(3, 2) == pytest.approx(0.8459, abs=1e-4)
    assert equivalent_diameter_mm(0, 2) == 0.0


def test_communicating_bars_mark_reversals_and_thresholds_by_variant_draw_each_artery(tmp_path):
    import pandas as pd

    from cow_studies.cohort.figures import thresholds_by_variant
    from cow_studies.figures import communicating_bars

    d = communicating_bars([("baseline", {"ACoA": -0.05, "RPCoA": -0.12, "LPCoA": -0.14}),
                            ("80 %", {"ACoA": 0.31, "RPCoA": 0.90, "LPCoA": -0.40})],
                           str(tmp_path / "c.png"), "RP1 stenosis")
    (ax,) = d["axes"]
    assert ax["legend"] == ["baseline", "80 %"] and "↻ reversed vs baseline" in ax["title"]
    assert ax["ylabel"].startswith("mean flow (mL/s)")
    df = pd.DataFrame({"subject": [0, 1, 2, 3], "variant": ["complete", "complete", "fetal_R",
                                                              "fetal_R"],
                       "thr_ACoA_pct": [28.0, 30.0, 10.0, 12.0],
                       "thr_RPCoA_pct": [25.0, 27.0, 5.0, 6.0]})
    d = thresholds_by_variant(df, str(tmp_path / "t.png"))
    assert [a["title"] for a in d["axes"]] == ["ACoA: reversal threshold (%)",
                                               "RPCoA: reversal threshold (%)"]
    assert (tmp_path / "t.png").stat().st_size > 5000
