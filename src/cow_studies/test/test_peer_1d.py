"""The svOneDSolver side by side (cow_studies.peer_1d) without the peer's binary: its input file
states the same case (vessels, joints, tube law, Windkessels, inflow), the patches apply to a
source tree and refuse another version, a result file is read at a segment's middle."""
import json
import math
import os

import numpy as np
import pytest

from cow_interfaces.errors import ConfigError
from cow_network.openbf import case_path, load_case, radii, thickness
from cow_studies import peer_1d as P


def _records(text, kind):
    return [line.split() for line in text.splitlines() if line.startswith(kind + " ")]


@pytest.mark.parametrize("name", ["ibif", "cow"])
def test_the_input_file_states_the_case(name):
    case = load_case(case_path(name))
    text, seg_id = P.sv_input(case, 5e-4, 3, 2, dx=2e-3)
    segs, mats = _records(text, "SEGMENT"), _records(text, "MATERIAL")
    assert len(segs) == len(mats) == len(case.vessels) == len(seg_id)
    for i, v in enumerate(case.vessels):
        s, m = segs[seg_id[i]], mats[seg_id[i]]
        rp, rd = radii(v)
        assert float(s[3]) == pytest.approx(float(v["L"]) * 100, rel=1e-9)        # cm
        assert float(s[3]) / int(s[4]) <= 0.2 + 1e-9 and int(s[4]) % 2 == 0   # ≤ 2 mm, even
        assert float(s[7]) == pytest.approx(math.pi * rp ** 2 * 1e4, rel=1e-9)   # cm²
        assert float(s[8]) == pytest.approx(math.pi * rd ** 2 * 1e4, rel=1e-9)
        # the √A law: EHR = (4/3) E h / r₀ (dyn/cm²), at the vessel's mean radius
        ehr = 4 / 3 * float(v["E"]) * thickness(v) / (0.5 * (rp + rd)) * 10
        assert m[2] == "LINEAR" and float(m[7]) == pytest.approx(ehr, rel=1e-9)
        assert float(m[6]) == 2.0                                    # profile exponent γ
    # a joint at every node with segments on both sides, every segment in or out once
    joints = _records(text, "JOINTINLET") + _records(text, "JOINTOUTLET")
    listed = sorted(int(x) for j in joints for x in j[3:])
    assert len(set(listed)) == len(case.vessels)
    # the inflow table is the case's, closed over the period (mL/s)
    table = text.split("DATATABLE INFLOW LIST\n")[1].split("ENDDATATABLE")[0].split()
    q = np.array(table, float).reshape(-1, 2)
    assert q[-1, 0] == pytest.approx(case.period) and q[-1, 1] == q[0, 1]
    assert np.allclose(q[:-1, 1], case.q * 1e6, rtol=1e-9)
    # three-element Windkessels at the outlets
    assert text.count("DATATABLE RCR") == sum(1 for s in segs if s[-2] == "RCR") > 0
    assert _records(text, "SOLVEROPTIONS")[0][3] == str(int(round(3 * case.period / 5e-4)))


def _tree(tmp_path, files):
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return str(tmp_path)


def test_the_patches_apply_once_and_refuse_another_version(tmp_path):
    originals = {rel: f"// before\n{old}// after\n" for rel, old, _ in (*P.PATCHES, P.LEAK_FIX)}
    src = _tree(tmp_path / "src", originals)
    done = P.patch_source(src)
    assert sorted(done) == sorted(originals)
    for rel, old, new in (*P.PATCHES, P.LEAK_FIX):
        text = open(os.path.join(src, rel)).read()
        assert new in text and (old not in text or old in new)
    assert P.patch_source(src) == []                     # already patched: left as it is
    # as built (α = 4/3): the friction and the leak fix only
    plain = _tree(tmp_path / "plain", originals)
    assert P.PATCHES[1][0] not in P.patch_source(plain, alpha=False)
    other = _tree(tmp_path / "other", {rel: "// another version\n" for rel in originals})
    with pytest.raises(ConfigError, match="the line to patch .* is not there"):
        P.patch_source(other)


def test_a_site_is_read_at_the_fraction_of_its_length(tmp_path):
    """svOneDSolver's text output: one row per element node, one column per saved step, the
    initial state (t = 0) first. Two cycles of 4 saved steps: 9 columns, t = 0 … 8; the last
    cycle at phases 0, 1/4, 2/4, 3/4 is t = 4 … 7 (t = 8 is the phase 0 of a next cycle)."""
    case = load_case(case_path("cca"))
    steps = 9
    nodes = np.linspace(0.0, 1.0, 5)[:, None]
    p_dyn = (100.0 + 10 * nodes + np.arange(steps)[None, :]) * 133.322387415 * 10
    q = 5.0 + nodes + np.arange(steps)[None, :] ** 2
    np.savetxt(tmp_path / f"{case.name}_S0_pressure.dat", p_dyn)
    np.savetxt(tmp_path / f"{case.name}_S0_flow.dat", q)
    p, qq, change = P.read_sv_site(str(tmp_path), case, 0, 0.5, 4)
    assert np.allclose(p, 105.0 + np.arange(4, 8)) and np.allclose(qq, 5.5 + np.arange(4, 8) ** 2)
    assert change == pytest.approx(4 / 112, rel=1e-12)
    with pytest.raises(ConfigError, match="9 saved steps, fewer than two cycles of 5"):
        P.read_sv_site(str(tmp_path), case, 0, 0.5, 5)


def test_the_peer_is_read_at_the_phases_of_its_saved_steps(tmp_path):
    """A waveform svOneDSolver saved every 2 steps of 0.5 ms over 3 cycles of 10 ms (column k
    at t = k ms), read back at the phases i/10 of the cycle, is the waveform at t = i ms."""
    case = load_case(case_path("cca"))
    t = np.arange(31) * 1e-3
    wave = lambda t: 100.0 + 10.0 * np.sin(2.0 * np.pi * t / 0.01)   # noqa: E731
    np.savetxt(tmp_path / f"{case.name}_S0_pressure.dat",
               np.tile(wave(t) * P.MMHG_PA * P.DYN, (2, 1)))
    np.savetxt(tmp_path / f"{case.name}_S0_flow.dat", np.tile(t, (2, 1)))
    p, q, change = P.read_sv_site(str(tmp_path), case, 0, 0.5, 10)
    assert np.allclose(p, wave(np.arange(10) * 1e-3), rtol=0, atol=1e-9)
    assert np.allclose(q, 0.02 + np.arange(10) * 1e-3) and change < 1e-12


def test_an_earlier_run_of_the_same_input_is_reused(tmp_path):
    """The peer takes 10–40 minutes a case: a directory that holds the same input file, every
    segment's outputs and the recorded wall time is reused; another input runs the binary."""
    case = load_case(case_path("cca"))
    text, _ = P.sv_input(case, 5e-4, 3, 2, dx=2e-3)
    run = tmp_path / "cca"
    run.mkdir()
    (run / f"{case.name}.in").write_text(text)
    for k in range(len(case.vessels)):
        for kind in ("pressure", "flow"):
            (run / f"{case.name}_S{k}_{kind}.dat").write_text("0\n")
    (run / "wall_s").write_text("123.5\n")
    failing = tmp_path / "OneDSolver"                # a binary that would fail if it ran
    failing.write_text("#!/bin/sh\necho 'not run'\nexit 3\n")
    failing.chmod(0o755)
    assert P.run_sv(str(failing), case, str(run), 5e-4, 3, 2, 2e-3)[1] == 123.5
    with pytest.raises(ConfigError, match="exit 3"):           # another step: run again
        P.run_sv(str(failing), case, str(run), 1e-3, 3, 1, 2e-3)
    # that run wrote its input and did not complete: neither input's outputs are there
    for dt, every in ((1e-3, 1), (5e-4, 2)):
        with pytest.raises(ConfigError, match="exit 3"):
            P.run_sv(str(failing), case, str(run), dt, 3, every, 2e-3)


def test_the_extrapolated_columns_are_tabled():
    row = {"vessel": "v", **{k: [1.0, 1.0] for k in ("P_mean", "P_max", "P_min", "Q_mean",
                                                    "Q_max")},
           "dP_max_mmHg": 0.5, "dP_pct_pulse": 1.5, "dQ_max_ml_s": 0.1, "dQ_pct_range": 2.5,
           "sv_step_dP_pct_pulse": 0.4, "sv_step_dQ_pct_range": 0.6,
           "dP_pct_pulse_extrapolated": 0.9, "dQ_pct_range_extrapolated": 1.1}
    res = {"case": "c", "cells": 10, "cowsim_cycles": 3, "cowsim_wall_s": 1.0,
           "svonedsolver_cycles": 12, "svonedsolver_dt_s": 5e-4, "svonedsolver_dx_m": 1e-3,
           "svonedsolver_last_change": 1e-4, "svonedsolver_wall_s": 100.0, "speedup": 100.0,
           "rows": [row]}
    text = P.table([res], "1")
    assert "(elements ≤ 1 mm, dt 0.0005 s" in text             # the peer's grid is stated
    line = [x for x in text.splitlines() if x.startswith("| v |")][0]
    assert line.endswith("| 0.40 % | 0.60 % | 0.90 % | 1.10 % |")
    head = [x for x in text.splitlines() if x.startswith("| vessel")][0]
    assert head.count("|") == line.count("|")


@pytest.mark.parametrize("given", ["name", "file"])
def test_refine_compares_cowsim_at_half_the_cell_with_the_same_peer_runs(tmp_path, given):
    """``--refine``: cowsim again at Δx/2 against the same (here reused) peer runs, the peer
    read at the fine grid's middle nodes; its columns are the differences of that run and
    appear in the table. The peer's outputs are a waveform uniform along the segment, so the
    expected differences follow from cowsim's own runs at Δx and Δx/2. The case by its name
    or as an openBF file of another project name (``--case FILE``: its runs under that name)."""
    import shutil

    from cow_network.openbf import run_case

    src = case_path("cca")
    if given == "file":
        (tmp_path / "mine").mkdir()
        with open(src) as f:
            text = f.read().replace("project_name: cca", "project_name: my_carotid")
        (tmp_path / "mine" / "my_carotid.yaml").write_text(text)
        shutil.copy(os.path.join(os.path.dirname(src), "cca_inlet.dat"), tmp_path / "mine")
        src = str(tmp_path / "mine" / "my_carotid.yaml")
    case = load_case(src)
    dt, every, dx = 5e-4, 2, 2e-3
    per_cycle = int(round(case.period / dt / every))
    phase = np.arange(3 * per_cycle + 1) / per_cycle * 2.0 * np.pi   # t = 0 … 3T, saved
    p_mmhg = 95.0 + 20.0 * np.sin(phase)
    runs = []
    for sub, step, ev, shift in ((case.name, dt, every, 0.0),
                                 (f"{case.name}_2dt", 2 * dt, every // 2, 1.0)):
        run = tmp_path / sub
        run.mkdir()
        text, _ = P.sv_input(case, step, 3, ev, dx=2e-3)
        (run / f"{case.name}.in").write_text(text)
        n = int(round(case.period / step / ev))
        ph = np.arange(3 * n + 1) / n * 2.0 * np.pi
        for k in range(len(case.vessels)):
            np.savetxt(run / f"{case.name}_S{k}_pressure.dat",
                       np.tile((95.0 + shift + 20.0 * np.sin(ph)) * P.MMHG_PA * P.DYN, (3, 1)))
            np.savetxt(run / f"{case.name}_S{k}_flow.dat", np.tile(5.0 + np.cos(ph), (3, 1)))
        (run / "wall_s").write_text("10.0\n")
        runs.append(run)
    binary = tmp_path / "OneDSolver"                   # never run: both runs are reused
    binary.write_text("#!/bin/sh\nexit 3\n")
    binary.chmod(0o755)
    res = P.compare("cca" if given == "name" else src, str(binary), str(tmp_path), dt, 3,
                    every, dx=dx, extrapolate=True, refine=True)
    assert res["case"] == case.name
    fine = run_case(src, dx_max=0.5 * dx)
    assert res["refined_cells"] == fine.cells > res["cells"]
    row = res["rows"][0]
    j = fine.segments.index(row["vessel"])
    peer = P.resample(p_mmhg[-per_cycle - 1:-1], 1000)          # the last cycle, t = 2T … 3T⁻
    expect = 100.0 * np.max(np.abs(fine.mid_pressure_mmhg[j] - peer)) / np.ptp(peer)
    assert row["refined_dP_pct_pulse"] == pytest.approx(expect, rel=1e-9)
    # the extrapolation 2P(Δt) − P(2Δt) is the Δt waveform 1 mmHg lower
    expect = 100.0 * np.max(np.abs(fine.mid_pressure_mmhg[j] - (peer - 1.0))) / np.ptp(peer)
    assert row["refined_dP_pct_pulse_extrapolated"] == pytest.approx(expect, rel=1e-9)
    assert row["dP_pct_pulse"] != row["refined_dP_pct_pulse"]           # another grid
    text = P.table([res], "1")
    assert res["svonedsolver_dx_m"] == 2e-3 and "(elements ≤ 2 mm," in text
    assert f"cowsim at Δx/2 ({fine.cells} cells" in text
    line = [x for x in text.splitlines() if x.startswith(f"| {row['vessel']} |")][0]
    assert line.endswith(f" {row['refined_dQ_pct_range_extrapolated']:.2f} % |")
    assert line.count("|") == 1 + 8 + 4 + 4


def test_a_run_of_one_case_keeps_the_others_record(tmp_path):
    """peer_1d.json after a run of some cases: the earlier results of the other cases stay
    (with the machine and date of their own run), those of the cases run are replaced; an
    earlier file of another α is not mixed in."""
    path = tmp_path / "peer_1d.json"
    old = {"svonedsolver_alpha": "1 (patched)", "measured": {"date": "then"},
           "results": [{"case": "cow", "rows": [1]}, {"case": "adan56", "rows": [2]}]}
    path.write_text(json.dumps(old))
    new = [{"case": "cow", "rows": [3], "measured": {"date": "now"}}]
    out = P.merged(str(path), new, "1 (patched)")
    assert out == [{"case": "adan56", "rows": [2], "measured": {"date": "then"}}, new[0]]
    assert P.merged(str(path), new, "4/3 (as built)") == new
    assert P.merged(str(tmp_path / "none.json"), new, "1 (patched)") == new


def test_the_benchmark_table_quotes_each_case_with_its_own_date(tmp_path):
    """`cow bench`'s rows of peer_1d.json: each case with the machine and date of its own run,
    the extrapolated and the refined comparison when recorded."""
    from cow_studies.bench import _peer_rows

    row = {"dP_pct_pulse": 1.5, "dQ_pct_range": 2.5, "sv_step_dP_pct_pulse": 0.4,
           "dP_pct_pulse_extrapolated": 0.9, "dQ_pct_range_extrapolated": 1.1,
           "refined_dP_pct_pulse": 1.4, "refined_dP_pct_pulse_extrapolated": 0.7}
    res = {"cells": 10, "cowsim_wall_s": 1.0, "cowsim_cycles": 3, "svonedsolver_wall_s": 100.0,
           "svonedsolver_cycles": 12, "speedup": 100.0, "refined_cells": 20}
    doc = {"measured": {"cpu": "X", "date": "late"},
           "results": [{**res, "case": "cow", "rows": [row],
                        "measured": {"cpu": "Y", "date": "early"}},
                       {**res, "case": "adan56", "rows": [{k: row[k] for k in list(row)[:2]}]}]}
    (tmp_path / "peer_1d").mkdir()
    (tmp_path / "peer_1d" / "peer_1d.json").write_text(json.dumps(doc))
    cow, adan = _peer_rows(str(tmp_path))
    assert "Y, early" in cow and "extrapolation 0.90 %" in cow
    assert "cowsim at Δx/2 (20 cells): 0.70 % of the pulse" in cow
    assert "X, late" in adan and "Δx/2" not in adan and "≥ 100×" in adan


def test_the_output_interval_is_passed_on_and_checked(tmp_path, monkeypatch, capsys):
    """``--save-every N`` reaches both peer runs (the 2Δt run writes every N/2 steps, at the
    same times: an earlier Δt run's directory can serve as a later run's 2Δt one); an odd N
    with ``--extrapolate`` is refused with a one-line error before anything runs."""
    binary = tmp_path / "OneDSolver"
    binary.write_text("#!/bin/sh\nexit 3\n")
    binary.chmod(0o755)
    seen = []

    def compare(name, binary, out_dir, dt, cycles, save_every=2, **kw):
        seen.append((name, dt, save_every, kw["sv_dx"], kw["extrapolate"]))
        raise P.ConfigError("stop here")
    monkeypatch.setattr(P, "compare", compare)
    argv = ["--svonedsolver", str(binary), "--case", "cow", "--out", str(tmp_path / "o"),
            "--dt", "2.5e-4", "--sv-dx", "1e-3", "--extrapolate"]
    assert P.main(argv + ["--save-every", "4"]) == 2
    assert seen == [("cow", 2.5e-4, 4, 1e-3, True)]
    assert "stop here" in capsys.readouterr().err
    assert P.main(argv + ["--save-every", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("cow: error: --save-every 3:")
    assert len(seen) == 1
