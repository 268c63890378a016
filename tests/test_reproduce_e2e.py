"""`cow reproduce --quick`: every condition, one offline report whose numbers are the runs' own
(issue 6). The runs go through the in-process loop (`--transport inprocess`: the same numbers
as over ROS 2, tests/test_shipped_scenarios_e2e.py; `cow reproduce` runs over ROS 2 by
default)."""
import csv
import json
import os
import re
import html

import pytest

from cowtest import cow, load_summary

# one worker runs the module: its module-scoped runs are made once
pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.xdist_group("reproduce")]

RUNS = ("baseline", "baseline_nocam", "fetal_pca", "fetal_pca_nocam", "hypoplastic_a1",
        "hypoplastic_a1_nocam")
FIGURES = ("fig3a", "fig3b", "fig3c", "fig4a", "fig4b", "fig4c", "fig5a", "fig5b", "fig5c",
           "fig6b", "fig7", "fig8a", "fig8b", "fig8c", "figB1_baseline", "figB1_fetal_pca",
           "figB1_hypoplastic_a1", "velocity")
TABLES = ("zarrinkoob.csv", "zarrinkoob_absolute.csv", "communicating.csv", "attribution.csv",
          "claims.csv", "timing.csv", "tcd.csv", "modes.csv")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("reproduce") / "rep")
    proc = cow("reproduce", "--quick", "--out", out, "--transport", "inprocess", timeout=1800)
    assert proc.returncode == 0, proc.stderr
    with open(os.path.join(out, "report.html")) as f:
        page = f.read()
    data = json.loads(html.unescape(re.search(
        r'<script type="application/json" id="report-data">(.*?)</script>', page, re.S)[1]))
    return out, page, data, proc


def _csv(out, name):
    with open(os.path.join(out, "tables", name)) as f:
        return list(csv.DictReader(f))


def test_progress_and_claims_printed(report):
    _, _, data, proc = report
    assert "runs," in proc.stderr and "ETA" in proc.stderr        # overall bar
    for name in RUNS:
        assert f"| {name} done in" in proc.stderr
    assert "claims hold" in proc.stdout
    for c in data["claims"]:
        assert c["id"] in proc.stdout


def test_every_figure_and_table_exists_and_is_embedded(report):
    out, page, _, _ = report
    figs = os.listdir(os.path.join(out, "figures"))
    for key in FIGURES:
        match = [f for f in figs if f.startswith(key + "_") or f == key + ".png"]
        assert match, key
        path = os.path.join(out, "figures", match[0])
        assert os.path.getsize(path) > 5000
        assert f'alt="{match[0]}"' in page                          # embedded, base64
    for name in TABLES:
        assert len(_csv(out, name)) > 0, name
    assert "<script src" not in page and "http://" not in page and "https://" not in page
    assert page.count("data:image/png;base64,") >= len(FIGURES)


def test_claims_table_has_every_claim(report):
    out, _, data, _ = report
    ids = [c["id"] for c in data["claims"]]
    assert ids == [f"C{i}" for i in range(1, 21)]
    rows = _csv(out, "claims.csv")
    assert [r["id"] for r in rows] == ids
    assert {r["result"] for r in rows} <= {"PASS", "WEAK", "FAIL", "NOT RUN"}
    # a pass that rests on less than 1 percentage point is marked, not passed silently
    for c in data["claims"]:
        assert c["weak"] == (c["pass"] is True and next(
            r for r in rows if r["id"] == c["id"])["result"] == "WEAK")
    # --quick runs no 20 % level: that claim is reported as not run rather than guessed
    assert next(r for r in rows if r["id"] == "C15")["result"] == "NOT RUN"
    # claims that only need the six condition runs are all decided
    assert all(r["result"] != "NOT RUN" for r in rows if int(r["id"][1:]) <= 14)


def test_report_numbers_are_the_runs_numbers(report):
    out, _, data, _ = report
    for name in RUNS:
        s = load_summary(os.path.join(out, "runs", name))
        rep = data["summaries"][name]
        assert rep["zarrinkoob"] == s["zarrinkoob"]
        assert rep["zarrinkoob_absolute"] == s["zarrinkoob_absolute"]
        assert rep["communicating"] == s["communicating"]
        assert rep["vessels"] == s["vessels"]
        assert rep.get("attribution") == s.get("attribution")
    z = _csv(out, "zarrinkoob.csv")
    for r in z:
        name = r["condition"] + ("" if r["cam"] == "on" else "_nocam")
        s = load_summary(os.path.join(out, "runs", name))
        row = s["zarrinkoob"]["rows"][r["vessel"]]
        assert float(r["model_pct"]) == pytest.approx(row["model_pct"], abs=0.05)   # 1 decimal
        assert (r["within"] == "PASS") == row["within"]
    absolute = _csv(out, "zarrinkoob_absolute.csv")
    assert {r["vessel"] for r in absolute} >= {"tCBF", "RICA", "RVA", "BA", "RMCA", "RA1", "RP2"}
    for r in absolute:
        row = load_summary(os.path.join(out, "runs", r["condition"]))[
            "zarrinkoob_absolute"]["rows"][r["vessel"]]
        assert float(r["model_ml_min"]) == pytest.approx(row["model_ml_min"], abs=0.01)
        assert (r["within"] == "PASS") == row["within"] and r["confidence"] in "ABC"
    for r in _csv(out, "communicating.csv"):
        if r["condition"] in RUNS:
            s = load_summary(os.path.join(out, "runs", r["condition"]))
            assert float(r["mean_flow_ml_s"]) == pytest.approx(
                s["communicating"][r["artery"]]["mean_flow_ml_s"], abs=1e-6)
    sweep = json.load(open(os.path.join(out, "runs", "sweep_rp1", "sweep.json")))
    assert data["sweep"]["levels"] == sweep["levels"]
    # claim C1 quotes the baseline Zarrinkoob count from the baseline run
    b = load_summary(os.path.join(out, "runs", "baseline"))
    assert data["claims"][0]["measured"].startswith(f"{b['zarrinkoob']['passed']}/10")


def test_runs_are_full_model_runs(report):
    out, _, data, _ = report
    assert data["transport"] == "inprocess"
    for name in RUNS:
        s = load_summary(os.path.join(out, "runs", name))
        assert s["converged"] and s["oned"] and s["heart_mode"] == "model"
        assert s["run"]["mode"] == "in-process" and s["model"]["inversion"]
        assert os.path.getsize(os.path.join(out, "runs", name, "topology.json")) > 0
    ens = load_summary(os.path.join(out, "runs", "baseline"))["inversion"]["ensemble"]
    assert ens["members"] == 20                             # --quick


def test_the_tcd_table_compares_the_baseline_with_published_normals(report):
    """Issue 18: the report compares the baseline's velocities with normal TCD; the table's
    numbers are the baseline run's own (its summary.json waveforms)."""
    out, page, data, _ = report
    base = load_summary(os.path.join(out, "runs", "baseline"))
    rows = _csv(out, "tcd.csv")
    assert {(r["vessel"], r["source"]) for r in rows} >= {("RMCA", "HEN"), ("LMCA", "AAS"),
                                                           ("BA", "HEN"), ("RP1", "AAS")}
    for r in rows:
        w = base["waveforms"][r["vessel"]]
        assert float(r["v_mean_cm_s"]) == round(w["v_mean_cm_s"], 1)
        assert float(r["pi"]) == round(w["pi"], 2) and r["model"] == w["model"]
        lo, hi = w["v_mean_cm_s"], 2 * w["v_mean_cm_s"]
        m, sd = float(r["normal_mean_cm_s"]), float(r["normal_sd_cm_s"])
        assert (r["band_meets_normal"] == "PASS") == (lo <= m + sd and hi >= m - sd)
    assert base["waveforms"]["RMCA"]["model"] == "1d"
    assert base["waveforms"]["RMCA"]["waveform"].startswith("1D middle node")
    assert "Velocities against normal TCD" in page and len(data["tcd"]) == len(rows)


def test_both_1d_couplings_side_by_side(report):
    """Issue 30.6: the reproduction of the coupled network (oned.mode network; its runs under
    network/runs) beside the per-segment mode's, in tables/modes.csv and report.json, each
    row its own runs' numbers."""
    out, page, data, _ = report
    rows = {r["oned.mode"]: r for r in _csv(out, "modes.csv")}
    assert set(rows) == {"segments", "network"}
    for mode, sub in (("segments", ""), ("network", "network")):
        passed = total = 0
        for name in RUNS:
            s = load_summary(os.path.join(out, sub, "runs", name))
            assert s["converged"], (mode, name)
            if not name.endswith("_nocam"):
                passed += s["zarrinkoob"]["passed"]
                total += s["zarrinkoob"]["total"]
        assert rows[mode]["Zarrinkoob fractions within (with CAM)"] == f"{passed}/{total}"
        base = load_summary(os.path.join(out, sub, "runs", "baseline"))
        assert float(rows[mode]["MCA PI"]) == round(base["waveforms"]["RMCA"]["pi"], 2)
    for mode, sub in (("segments", ""), ("network", "network")):      # each named, whatever
        for name in RUNS:                                                 # the default
            assert load_scenario_of(os.path.join(out, sub, "runs", name))["oned"]["mode"] == \
                mode, (mode, name)
    # the coupled network's pulsatility is in the normal TCD range, the per-segment mode's not
    assert float(rows["segments"]["MCA PI"]) < 0.6 < float(rows["network"]["MCA PI"]) < 1.1
    assert rows["network"]["plateau with CAM (mmHg)"] == "not run"          # --quick
    assert "The 1D couplings side by side" in page
    assert [m["mode"] for m in data["modes"]] == ["segments", "network"]


def load_scenario_of(run_dir):
    import yaml

    with open(os.path.join(run_dir, "scenario.yaml")) as f:
        return yaml.safe_load(f)
