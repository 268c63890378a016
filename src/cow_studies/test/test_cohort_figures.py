"""The cohort's figures say what they draw (issue 32.8): a point and n per variant, a variant
whose subjects all failed shown as such, reversal fractions at the levels that were run (with
their n) and from the bisected thresholds, never a line through levels that were not run."""
import numpy as np
import pandas as pd

from cow_studies.cohort.figures import flows_by_variant, reversal_probability


def _rows():
    rows = []
    for subj, (variant, status) in enumerate([("complete", "converged")] * 3
                                             + [("fetal_R", "converged"), ("no_RA1", "failed")]):
        for level in (0.0, 50.0, 90.0):
            ok = status == "converged"
            rows.append({"subject": subj, "variant": variant, "study": "stenosis:RP1",
                         "level": level, "status": status, "cam": True,
                         "q_ACoA_ml_s": 0.1 * subj - 0.2 if ok else np.nan,
                         "t_RMCA_ml_s": 2.5 + 0.01 * subj if ok else np.nan,
                         "rev_RPCoA": (level >= 50 and subj % 2 == 0) if ok else None,
                         "thr_RPCoA_pct": (33.0 + subj if subj % 2 == 0 else np.nan)
                         if ok else np.nan})
    return pd.DataFrame(rows)


def test_flows_by_variant_has_n_and_the_failed_variant(tmp_path):
    d = flows_by_variant(_rows(), str(tmp_path / "f.png"))
    assert d["n"] == {"complete": 3, "fetal_R": 1, "no_RA1": 0}
    assert d["failed"] == {"no_RA1": 1}
    assert "a point per subject" in d["suptitle"] and "n per variant" in d["suptitle"]
    assert (tmp_path / "f.png").stat().st_size > 10000


def test_reversal_probability_marks_runs_and_steps_through_the_thresholds(tmp_path):
    d = reversal_probability(_rows(), str(tmp_path / "r.png"))
    (ax,) = d["axes"]
    assert ax["legend"] == ["RPCoA (runs)", "RPCoA (bisected thresholds, 4 subjects)"]
    assert "of the n converged" in ax["ylabel"] and d["step_lines"] == 1
    df = _rows()
    del df["thr_RPCoA_pct"]
    d = reversal_probability(df, str(tmp_path / "r2.png"))
    assert d["axes"][0]["legend"] == ["RPCoA (runs)"] and d["step_lines"] == 0
