"""The svOneDSolver side by side (cow_studies.peer_1d) without the peer's binary: its input file
states the same case (vessels, joints, tube law, Windkessels, inflow), the patches apply to a
source tree and refuse another version, a result file is read at a segment's middle."""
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
    """svOneDSolver's text output: one row per element node, one column per saved step."""
    case = load_case(case_path("cca"))
    steps = 8
    nodes = np.linspace(0.0, 1.0, 5)[:, None]
    p_dyn = (100.0 + 10 * nodes + np.arange(steps)[None, :]) * 133.322387415 * 10
    q = 5.0 + nodes + 0.0 * np.arange(steps)[None, :]
    np.savetxt(tmp_path / f"{case.name}_S0_pressure.dat", p_dyn)
    np.savetxt(tmp_path / f"{case.name}_S0_flow.dat", q)
    p, qq, change = P.read_sv_site(str(tmp_path), case, 0, 0.5, 4)
    assert np.allclose(p, 105.0 + np.arange(4, 8)) and np.allclose(qq, 5.5)
    assert change == pytest.approx(4 / 112, rel=1e-12)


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
           "svonedsolver_cycles": 12, "svonedsolver_dt_s": 5e-4,
           "svonedsolver_last_change": 1e-4, "svonedsolver_wall_s": 100.0, "speedup": 100.0,
           "rows": [row]}
    text = P.table([res], "1")
    line = [x for x in text.splitlines() if x.startswith("| v |")][0]
    assert line.endswith("| 0.40 % | 0.60 % | 0.90 % | 1.10 % |")
    head = [x for x in text.splitlines() if x.startswith("| vessel")][0]
    assert head.count("|") == line.count("|")
