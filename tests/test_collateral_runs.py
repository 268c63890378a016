"""Leptomeningeal collaterals and occlusion through the whole loop (in process, 0D + CAM +
closed-loop heart + inversion; the full model with 1D runs in the shipped occlusion scenarios,
tests/test_shipped_scenarios_e2e.py): monotone in the grade, occlusion as the limit of a
stenosis, mass conservation, cut-off territories, attribution through collaterals, and nothing
changed while the key is absent."""
import numpy as np
import pytest

import cowsim

ZEROD = {"oned": {"enabled": False}}
M1 = [{"occlude": "RMCA"}]


def _run(**kw):
    res = cowsim.simulate("baseline", **ZEROD, figures=False, **kw)
    assert res.converged, res.message
    return res.summary


@pytest.fixture(scope="module")
def grades():
    return {g: _run(variant=M1, collaterals={"grade": g}) for g in range(5)}


def test_retained_flow_is_monotone_in_the_grade(grades):
    kept = [grades[g]["collaterals"]["territories"]["RMCA"]["retained"] for g in range(5)]
    assert kept[0] < 1e-12                  # round-off of a part at rest
    assert all(b > a for a, b in zip(kept, kept[1:])), kept
    assert kept[4] > 0.5 > kept[2]          # good collaterals keep most, poor ones little
    for g in range(1, 5):
        t = grades[g]["collaterals"]["territories"]["RMCA"]
        assert t["fed_by_neighbours"] and t["collateral_inflow_ml_s"] > 0
        assert t["via_collaterals"] == pytest.approx(1.0, abs=1e-6)   # M1 carries nothing
        assert abs(grades[g]["vessels"]["RMCA"]["mean_flow_ml_s"]) < 1e-12
        into = [ln for ln in grades[g]["collaterals"]["links"] if ln["to_territory"] == "RMCA"]
        assert all(ln["flows_into"] == "RMCA" and ln["mean_flow_ml_s"] > 0 for ln in into)
        # the neighbours' own autoregulation holds their flow within a few per cent
        assert grades[g]["collaterals"]["territories"]["RACA"]["retained"] > 0.95


def test_grade_zero_cuts_the_territory_off(grades):
    c = grades[0]["collaterals"]
    assert c["cut_off_territories"] == ["RMCA"] and c["links"] == []
    assert abs(c["territories"]["RMCA"]["mean_flow_ml_s"]) < 1e-9
    assert c["occluded"] == ["RMCA"]


def test_occlusion_is_the_limit_of_a_stenosis(grades):
    occ = grades[3]["collaterals"]["territories"]["RMCA"]["retained"]
    gaps = []
    for sev in (90, 98, 99):
        s = _run(stenosis=[{"segment": "RMCA", "severity_pct": sev}], collaterals={"grade": 3})
        gaps.append(s["collaterals"]["territories"]["RMCA"]["retained"] - occ)
    assert all(a > b > 0 for a, b in zip(gaps, gaps[1:])), gaps
    assert gaps[-1] < 1e-3


def test_mass_is_conserved_with_collaterals(grades):
    for g in (1, 4):
        s = grades[g]
        assert s["mass_residual"] < 1e-10
        beds = sum(t["mean_flow_ml_s"] for t in s["collaterals"]["territories"].values())
        assert beds == pytest.approx(s["total_cerebral_flow_ml_s"], rel=1e-10)
        inflow = sum(s["vessels"][v]["mean_flow_ml_s"] for v in ("RICA", "LICA", "RVA", "LVA"))
        assert inflow == pytest.approx(s["total_cerebral_flow_ml_s"], rel=1e-8)


def test_off_by_default():
    plain = _run()
    assert "collaterals" not in plain
    res = cowsim.simulate("baseline", **ZEROD, figures=False)
    assert not (res.segments["model"] == "collateral").any()
    zero = _run(collaterals={"grade": 0})
    for key in ("vessels", "territories", "communicating", "attribution", "J",
                "total_cerebral_flow_ml_s", "cam_setpoints"):
        assert zero[key] == plain[key], key
    on = _run(collaterals={"grade": 2})           # switched on, the numbers do move
    assert on["territories"] != plain["territories"]
    assert np.isclose(on["total_cerebral_flow_ml_s"], plain["total_cerebral_flow_ml_s"],
                      rtol=1e-2)


def test_bad_collateral_blocks_are_one_line_errors():
    with pytest.raises(cowsim.ConfigError, match="field 'collaterals.grade' = 7 outside 0..4"):
        cowsim.simulate("baseline", collaterals={"grade": 7})
    with pytest.raises(cowsim.ConfigError, match="field 'collaterals.grade' must be an integer"):
        cowsim.simulate("baseline", collaterals={"grade": 2.5})
    with pytest.raises(cowsim.ConfigError, match="variant.*'NOPE' is not in network"):
        cowsim.simulate("baseline", variant=[{"occlude": "NOPE"}])


def test_collateral_curve_writes_its_table_figure_and_verdict(tmp_path):
    out = str(tmp_path / "curve")
    curve = cowsim.collateral_curve("m1_occlusion_grade3", grades=(0, 3), out=out)
    doc = curve.doc
    assert doc["affected_territories"] == ["RMCA"] and doc["occluded"] == ["RMCA"]
    kept = doc["verdicts"]["RMCA"]["retained"]
    assert kept[0] < 1e-12 < kept[3]
    assert doc["verdicts"]["RMCA"]["first_grade_above_threshold"] == (
        3 if kept[3] >= 0.3 else None)
    assert list(curve.table.index) == [0, 3]
    import os
    for f in ("collaterals.csv", "collaterals.json", "figures/collaterals.png",
              "runs/grade3/figures/collateral_status.png"):
        assert os.path.getsize(os.path.join(out, f)) > 0, f
    with pytest.raises(cowsim.ConfigError, match="occludes nothing"):
        cowsim.collateral_curve("baseline", grades=(0,))
