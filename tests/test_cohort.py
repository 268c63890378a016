"""Virtual cohorts on Dask (`cow cohort`, docs/cohorts.md) and `cow sensitivity`: the spec's
checks, deterministic sampling, the same rows on every engine and worker count, a SIGKILLed
worker survived, resume, Ctrl-C, failing subjects as rows, and Sobol indices of a function
with known ones."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cowtest import COW, ROOT, cow
from cow_interfaces.errors import ConfigError
from cow_studies.cohort.run import run_cohort
from cow_studies.cohort.sampling import lognormal_factor, sample_subject
from cow_studies.cohort.spec import DEFAULT_MIX, parse_spec

BASE = os.path.join(ROOT, "tests", "data", "cohort_base.yaml")
# Dask clusters of several processes: not beside the concurrency test (tests/conftest.py)
pytestmark = [pytest.mark.loads_machine, pytest.mark.xdist_group("cohort")]
DASK = os.path.join(os.path.dirname(sys.executable), "dask")


def spec(**kw):
    doc = {"subjects": 20, "seed": 7, "scenario": BASE, "variants": "default", "studies": []}
    doc.update(kw)
    return parse_spec(doc, "cohort-test.yaml")


def table(out):
    return pd.read_parquet(os.path.join(out, "cohort.parquet"))


def assert_same_rows(reference, out):
    """The two cohorts' tables are identical; when not, the rows that failed in either are
    named first (a failed row's status and message say why, which a dtype mismatch does not)."""
    a, b = table(reference), table(out)
    for name, t in (("reference", a), (str(out), b)):
        bad = t[t["status"] != "converged"]
        assert bad.empty, f"{name}: rows not converged:\n" + bad[
            ["subject", "study", "level", "status", "message"]].to_string()
    pd.testing.assert_frame_equal(a, b)


# ------------------------------------------------------------------------------ the spec
@pytest.mark.parametrize("doc,problem", [
    ({"subjects": 5, "colour": 1}, "unknown field 'colour'"),
    ({"variants": {"complete": 0.5, "no_ACoA": 0.4}}, "sum to 0.9, not 1"),
    ({"variants": {"complete": 0.5, "no_ACoB": 0.5}}, "'variants.no_ACoB': unknown variant"),
    ({"radius_cov": {"ICAX": 0.1}}, "unknown vessel group"),
    ({"heart_rate_bpm": {"mean": 70, "spread": 3}}, "unknown key 'heart_rate_bpm.spread'"),
    ({"studies": [{"stenosis": {"segment": "LICA", "levels": [0, 70], "typo": 1}}]},
     "unknown key 'studies[0].stenosis.typo'"),
    ({"subjects": 0}, "'subjects' = 0 outside"),
])
def test_bad_specs_are_one_line_errors(doc, problem):
    with pytest.raises(ConfigError) as e:
        parse_spec({"scenario": BASE, **doc}, "bad.yaml")
    assert problem in str(e.value) and str(e.value).startswith("bad.yaml") \
        and "\n" not in str(e.value)


def test_a_variant_that_disconnects_a_territory_is_refused_before_any_work(tmp_path):
    s = spec(variants={"complete": 0.5, "no_right_posterior": {
        "prevalence": 0.5, "edits": [{"remove": "RP1"}, {"remove": "RPCoA"}]}})
    with pytest.raises(ConfigError) as e:
        run_cohort(s, tmp_path / "out", workers=1, quiet=True)
    assert "variant 'no_right_posterior'" in str(e.value) and "disconnected" in str(e.value)
    assert not (tmp_path / "out").exists()


def test_a_scheduler_that_does_not_answer_is_a_one_line_error(tmp_path):
    (tmp_path / "spec.yaml").write_text(f"subjects: 2\nscenario: {BASE}\n")
    t0 = time.monotonic()
    p = cow("cohort", str(tmp_path / "spec.yaml"), "--out", str(tmp_path / "out"),
            "--scheduler", "tcp://127.0.0.1:9", timeout=120)
    assert p.returncode == 2 and time.monotonic() - t0 < 60
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and "no Dask scheduler answers" in err[0], p.stderr
    assert not os.path.exists(tmp_path / "out" / "cohort.parquet")


def test_default_mix_sums_to_one_and_every_variant_applies():
    assert abs(sum(DEFAULT_MIX.values()) - 1.0) < 1e-12
    from cow_network.build import network_document
    from cow_coordinator.scenario import load_scenario
    from cow_studies.cohort.spec import check_against_network
    scen = load_scenario(BASE)
    check_against_network(spec(), scen, network_document(scen.network, scen.path)[2])


# ------------------------------------------------------------------------------ sampling
def test_a_subject_depends_only_on_the_seed_and_its_index():
    s = spec(heart_rate_bpm={"mean": 70, "sd": 10, "lo": 45, "hi": 110},
             map_mmHg={"mean": 93, "sd": 9})
    labels = [("RICA", "ICA"), ("BA", "BA"), ("RPCoA", "PCoA")]
    a = [sample_subject(s, i, labels) for i in range(50)]
    b = [sample_subject(s, i, labels) for i in reversed(range(50))][::-1]
    assert a == b
    assert sample_subject(s, 3, labels[:1])["r_RICA"] == a[3]["r_RICA"]   # not the label set
    assert sample_subject(spec(seed=8), 3, labels) != a[3]
    assert all(45 <= x["hr_bpm"] <= 110 for x in a)


def test_radius_factors_have_mean_one_and_the_stated_cov():
    z = np.random.default_rng(1).standard_normal(200000)
    f = np.array([lognormal_factor(x, 0.2) for x in z])
    assert f.mean() == pytest.approx(1.0, abs=3e-3)
    assert f.std() / f.mean() == pytest.approx(0.2, rel=0.02)


def test_the_variant_mix_drawn_follows_the_prevalences():
    s = spec(subjects=4000)
    drawn = pd.Series([sample_subject(s, i, [])["variant"] for i in range(4000)]) \
        .value_counts(normalize=True)
    for name, p in DEFAULT_MIX.items():
        assert drawn.get(name, 0.0) == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / 4000)
                                                      + 1e-3), name


# ------------------------------------------------------------------------------ engines
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """20 subjects on the embedded cluster with two workers."""
    out = str(tmp_path_factory.mktemp("cohort") / "two")
    meta = run_cohort(spec(), out, workers=2, quiet=True, dashboard=None)
    assert meta["status"] == "complete"
    return out


def test_embedded_cluster_writes_the_table_figures_and_cohort_json(reference):
    df = table(reference)
    assert len(df) == 20 and list(df["subject"]) == list(range(20))
    assert (df["status"] == "converged").all()
    # every subject's inflow equals its outflow (mass), flows positive where they must be
    inflow = df[["q_RICA_ml_s", "q_LICA_ml_s", "q_RVA_ml_s", "q_LVA_ml_s"]].sum(axis=1)
    assert np.allclose(inflow, df["tcbf_ml_s"], rtol=1e-6)
    assert (df["q_BA_ml_s"] > 0).all()
    # a missing vessel has no flow, a present one has
    no_rpcoa = df["variant"].isin(["no_RPCoA", "no_RPCoA_fetal_L"])
    assert df.loc[no_rpcoa, "q_RPCoA_ml_s"].isna().all()
    assert df.loc[~no_rpcoa, "q_RPCoA_ml_s"].notna().all()
    meta = json.load(open(os.path.join(reference, "cohort.json")))
    assert meta["schema"] == "cowsim.cohort/1" and meta["counts"]["finished"] == 20
    assert meta["cluster"]["kind"] == "local" and meta["cluster"]["workers"] == 2
    assert set(meta["columns"]) == set(df.columns)
    assert sum(meta["counts"]["variants_drawn"].values()) == 20
    for f in ("flows_by_variant.png", "variant_mix.png"):
        assert os.path.getsize(os.path.join(reference, "figures", f)) > 5000


def test_one_worker_and_batched_tasks_give_the_same_rows(reference, tmp_path):
    run_cohort(spec(), str(tmp_path / "one"), workers=1, quiet=True, dashboard=None, batch=3)
    assert_same_rows(reference, tmp_path / "one")
    meta = json.load(open(tmp_path / "one" / "cohort.json"))
    assert meta["timing"]["batch"] == 3 and len(meta["timing"]["completed_at_s"]) == 20


def _start_cluster(tmp_path, workers=2):
    """`dask scheduler` and `dask worker` processes on localhost; (address, procs)."""
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    for _ in range(200):
        if sched_file.exists() and sched_file.stat().st_size:
            break
        time.sleep(0.1)
    address = json.loads(sched_file.read_text())["address"]
    for _ in range(workers):
        procs.append(subprocess.Popen([DASK, "worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard",
                                       "--host", "127.0.0.1"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env=env))
    from distributed import Client
    with Client(address, timeout="20s") as c:
        c.wait_for_workers(workers, timeout=60)
    return address, procs


def _stop(procs):
    for p in procs[::-1]:
        p.terminate()
    for p in procs:
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            p.kill()


@pytest.mark.slow
def test_a_real_scheduler_and_two_worker_processes_give_the_same_rows(reference, tmp_path):
    address, procs = _start_cluster(tmp_path)
    try:
        meta = run_cohort(spec(), str(tmp_path / "ext"), scheduler=address, quiet=True)
    finally:
        _stop(procs)
    assert meta["cluster"]["kind"] == "external" and meta["cluster"]["workers"] == 2
    assert_same_rows(reference, tmp_path / "ext")


@pytest.mark.slow
def test_a_sigkilled_worker_is_survived_and_the_result_is_identical(reference, tmp_path):
    from distributed import Client

    address, procs = _start_cluster(tmp_path)
    out = tmp_path / "killed"
    try:
        (tmp_path / "spec.yaml").write_text(
            f"subjects: 20\nseed: 7\nscenario: {BASE}\nvariants: default\nstudies: []\n")
        run = subprocess.Popen([COW, "cohort", str(tmp_path / "spec.yaml"), "--out", str(out),
                                "--scheduler", address, "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               cwd=ROOT)
        parts = out / "parts"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (
                parts.is_dir() and len(list(parts.glob("*.parquet"))) >= 3):
            time.sleep(0.05)
        with Client(address, timeout="10s") as c:
            pids = list(c.run(os.getpid).values())
        os.kill(pids[0], signal.SIGKILL)          # the worker process (its nanny restarts it)
        finished_at_kill = len(list(parts.glob("*.parquet")))
        _, err = run.communicate(timeout=300)
    finally:
        _stop(procs)
    assert run.returncode == 0, err
    assert finished_at_kill < 20                  # it died mid-cohort
    assert_same_rows(reference, out)


def test_resume_skips_finished_subjects_and_completes_the_same_table(reference, tmp_path):
    import shutil

    out = tmp_path / "resumed"
    shutil.copytree(reference, out)
    for i in (3, 11, 19):
        os.remove(out / "parts" / f"subject-{i:06d}.parquet")
    os.remove(out / "cohort.parquet")
    meta = run_cohort(spec(), str(out), workers=1, resume=True, quiet=True, dashboard=None)
    assert meta["counts"]["resumed_from"] == 17 and meta["timing"]["subjects_this_run"] == 3
    assert_same_rows(reference, out)
    with pytest.raises(ConfigError, match="spec differs"):
        run_cohort(spec(seed=8), str(out), workers=1, resume=True, quiet=True)
    with pytest.raises(ConfigError, match="already there"):
        run_cohort(spec(), str(out), workers=1, quiet=True)


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_leaves_what_finished_readable(tmp_path):
    import psutil

    (tmp_path / "spec.yaml").write_text(
        f"subjects: 400\nseed: 7\nscenario: {BASE}\nstudies: []\n")
    out = tmp_path / "out"
    run = subprocess.Popen([COW, "cohort", str(tmp_path / "spec.yaml"), "--out", str(out),
                            "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, cwd=ROOT)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
            (out / "parts").is_dir() and len(list((out / "parts").glob("*.parquet"))) >= 4):
        time.sleep(0.05)
    children = psutil.Process(run.pid).children(recursive=True)
    assert children                                 # the embedded cluster's processes
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 130, err
    meta = json.load(open(out / "cohort.json"))
    assert meta["status"] == "interrupted"
    df = table(out)
    assert 4 <= df["subject"].nunique() < 400 and (df["status"] == "converged").all()
    gone, alive = psutil.wait_procs(children, timeout=20)
    assert not alive, [p.pid for p in alive]


def test_failing_subjects_are_rows_and_studies_give_rows_per_level(tmp_path):
    """A stenosis on RP1 fails in the fetal subjects (their RP1 is gone): rows with that
    status and message; the others give one row per level, reversal flags, thresholds and the
    relative territory flows; the figures of a stenosis study are written."""
    s = spec(subjects=6, variants={"complete": 0.5, "fetal_R": 0.5},
             studies=[{"stenosis": {"segment": "RP1", "levels": [0, 50, 90], "bisect": True}}])
    meta = run_cohort(s, str(tmp_path / "st"), workers=2, quiet=True, dashboard=None)
    df = table(tmp_path / "st")
    fetal = df["variant"] == "fetal_R"
    assert fetal.any() and (~fetal).any()
    assert (df.loc[fetal, "status"] == "failed").all()
    assert df.loc[fetal, "message"].str.contains("RP1").all()
    ok = df[~fetal]
    assert (ok["status"] == "converged").all()
    assert (ok.groupby("subject")["level"].apply(list) == pd.Series(
        {i: [0.0, 50.0, 90.0] for i in ok["subject"].unique()})).all()
    assert not ok.loc[ok["level"] == 0, "rev_RPCoA"].any()
    assert ok.loc[ok["level"] == 0, "t_RPCA_rel"].eq(1.0).all()
    assert (ok.loc[ok["level"] == 90, "t_RPCA_rel"] < 1.0).all()
    thr = ok.groupby("subject")["thr_RPCoA_pct"].nunique(dropna=False)
    assert (thr == 1).all()                        # one threshold per subject, on every row
    assert meta["status"] == "complete" and meta["counts"]["rows_by_status"]["failed"] >= 1
    assert (df.loc[fetal, "failure"] == "input").all() and ok["failure"].isna().all()
    assert meta["counts"]["failures_by_kind"]["input"] == fetal.sum()
    for f in ("reversal_probability.png", "reversal_thresholds.png"):
        assert os.path.getsize(tmp_path / "st" / "figures" / f) > 5000


def test_a_failed_level_keeps_the_converged_ones_and_is_classified(tmp_path):
    """Issue 32.6: no ACoA and no left PCoA, a 99 % left ICA stenosis — the left anterior
    circulation is all but cut off and the CAM's Eq 6 does not converge in its 100 iterations
    (a failure of the model's numbers; at 90 % it converges, the left ACA and MCA at 0.09 and
    0.14 mL/s, since the CAM no longer stops at the linearisation's first outlet below P_v).
    The subject's 0, 50 and 90 % levels are kept as converged rows, the 99 % row says why,
    its failure is 'numerical' (not a configuration error), and cohort.json counts the kinds;
    the estimate of the cohort's time is printed before it starts."""
    import io

    s = spec(subjects=2, variants={"no_ACoA_no_LPCoA": 1.0}, radius_cov={},
             studies=[{"stenosis": {"segment": "LICA", "levels": [0, 50, 90, 99]}}])
    err = io.StringIO()
    meta = run_cohort(s, str(tmp_path / "f"), workers=1, dashboard=None, stream=err)
    df = table(tmp_path / "f")
    assert list(df["level"]) == [0.0, 50.0, 90.0, 99.0] * 2
    ok, bad = df[df["level"] < 99], df[df["level"] == 99]
    assert (ok["status"] == "converged").all() and ok["q_LICA_ml_s"].notna().all()
    assert (bad["status"] == "failed").all() and (bad["failure"] == "numerical").all()
    assert bad["message"].str.contains("CAM did not converge in 100 iterations").all()
    assert not bad["message"].str.contains("ConfigError").any()
    assert bad["q_LICA_ml_s"].isna().all()
    assert meta["counts"]["failures_by_kind"] == {"input": 0, "numerical": 2, "contract": 0,
                                                 "internal": 0, "lost": 0}
    est = meta["estimate"]
    assert est["runs_per_subject"] == 4 and est["run_s"] > 0 and est["workers"] == 1
    line = next(ln for ln in err.getvalue().splitlines() if "estimate" in ln)
    assert line.startswith("cohort: estimate ~") and "2 subjects × ~4 runs" in line


def test_runs_per_subject_counts_every_study_kind():
    from cow_studies.cohort.run import BISECTED_ARTERIES, runs_per_subject

    assert runs_per_subject([]) == 1
    assert runs_per_subject([{"kind": "cam"}]) == 2
    assert runs_per_subject([{"kind": "autoregulation", "levels": [60, 100, 140]}]) == 6
    st = {"kind": "stenosis", "levels": [50, 70], "bisect": False}
    assert runs_per_subject([st]) == 3
    # bisecting the widest gap, 50 %, to 1 %: six halvings per artery chased
    assert runs_per_subject([{**st, "bisect": True}]) == 3 + BISECTED_ARTERIES * 6


# ------------------------------------------------------------------------------ sensitivity
def test_sobol_indices_of_the_ishigami_function_through_the_dask_engine(tmp_path):
    from cow_studies.sensitivity import ishigami_indices, parse_spec as sens_spec, \
        run_sensitivity

    pi = math.pi
    s = sens_spec({"method": "sobol", "samples": 1024, "seed": 3, "model": "ishigami",
                   "parameters": {f"x{i}": [-pi, pi] for i in (1, 2, 3)}}, "ishigami.yaml")
    doc = run_sensitivity(s, str(tmp_path / "sens"), workers=2, quiet=True, dashboard=None)
    s1, st = ishigami_indices()
    got = pd.read_csv(tmp_path / "sens" / "sensitivity.csv").set_index("parameter")
    assert doc["evaluations"] == 1024 * 5
    assert np.allclose(got["S1"], s1, atol=0.05) and np.allclose(got["ST"], st, atol=0.05)
    assert (got["S1_conf"] > 0).all() and (got["S1_conf"] < 0.1).all()
    assert os.path.getsize(tmp_path / "sens" / "figures" / "sensitivity.png") > 5000
    from cow_studies.sensitivity import figure
    rows = pd.read_csv(tmp_path / "sens" / "sensitivity.csv").to_dict("records")
    (ax,) = figure(s, rows, str(tmp_path / "again.png"))["axes"]
    assert ax["ylabel"] == "Sobol index" and ax["legend"] == ["first order S1", "total ST"]
    assert ax["title"] == "ishigami"


def test_bad_sensitivity_specs_are_one_line_errors():
    from cow_studies.sensitivity import parse_spec as sens_spec, prepare

    with pytest.raises(ConfigError, match="unknown field"):
        sens_spec({"method": "sobol", "parameters": {"a": [0, 1]}, "colour": 2}, "s.yaml")
    with pytest.raises(ConfigError, match="low < high"):
        sens_spec({"parameters": {"radius:RPCoA": [1.0, 0.5]}, "outputs": ["ACoA"]}, "s.yaml")
    for junk in (3.5, {"a": 1}, ""):                # found by fuzzing: was an internal error
        with pytest.raises(ConfigError, match="s.yaml: field 'scenario'"):
            sens_spec({"scenario": junk, "parameters": {"map_mmHg": [70, 110]},
                       "outputs": ["ACoA"]}, "s.yaml")
    s = sens_spec({"scenario": BASE, "parameters": {"radius:NOPE": [0.5, 1.0]},
                   "outputs": ["ACoA"]}, "s.yaml")
    with pytest.raises(ConfigError, match="NOPE"):
        prepare(s)
    s = sens_spec({"scenario": BASE, "parameters": {"map_mmHg": [70, 110]},
                   "outputs": ["XYZ"]}, "s.yaml")
    with pytest.raises(ConfigError, match="'XYZ' is not a segment label"):
        prepare(s)


def test_cam_and_autoregulation_studies_and_kept_runs(tmp_path):
    """CAM on/off rows and autoregulation rows per pressure; with CAM the territory flows stay
    nearer their baseline at low and high pressure than without (the autoregulation plateau);
    --keep-runs writes each subject's run directories."""
    s = spec(subjects=2, variants={"fetal_R": 1.0},
             studies=[{"cam": {}}, {"autoregulation": {"pressures": [60, 100, 140]}}])
    run_cohort(s, str(tmp_path / "au"), workers=1, quiet=True, dashboard=None, keep_runs=True)
    df = table(tmp_path / "au")
    assert (df["status"] == "converged").all()
    assert list(df.groupby("subject").size()) == [2 + 6, 2 + 6]
    cam = df[df["study"] == "cam"]
    assert sorted(cam["cam"].tolist()) == [False, False, True, True]
    # the fetal variant against its complete circle: CAM moves the flows back towards Q0
    on, off = (cam[cam["cam"] == v].set_index("subject") for v in (True, False))
    assert (on["rev_RPCoA"] == off["rev_RPCoA"]).all()
    assert ((on["t_RPCA_ml_s"] - off["t_RPCA_ml_s"]).abs() > 1e-4).all()
    au = df[df["study"] == "autoregulation"]
    for p in (60.0, 140.0):
        with_cam = au[(au["level"] == p) & au["cam"]]["t_RMCA_rel"].to_numpy()
        without = au[(au["level"] == p) & ~au["cam"]]["t_RMCA_rel"].to_numpy()
        assert np.all(np.abs(with_cam - 1) < np.abs(without - 1))
    runs = tmp_path / "au" / "runs" / "subject-000000"
    assert (runs / "cam-on" / "summary.json").is_file()
    assert (runs / "cam-off" / "summary.json").is_file()
    assert (runs / "autoregulation" / "autoregulation.csv").is_file()
