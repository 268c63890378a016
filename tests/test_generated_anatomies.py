"""Any anatomy that validates runs the full model in both 1D modes (issue 30.3): the default
network tapered by up to 3× along every 1D segment (widening and narrowing along the flow),
communicating arteries shorter than one cell or 0.3 mm in radius, the Circle's centerlines
reversed, every 1D segment shortened, thinned and tapered at random. Closed-loop heart, CAM on,
1D on at Δx ≤ 2 mm (half the default's cells: the suite's time; the anatomies are what is
tested); what the coupled network lumps it says before the run starts."""
import numpy as np
import pytest

import cowsim
import generated

MODES = ("segments", "network")
INFLOW = ("RICA", "LICA", "BA", "RMCA", "LMCA", "RA2", "LA2")


def simulate(doc, mode, quiet=True):
    return cowsim.simulate("baseline", network=doc, oned={"mode": mode, "dx_max_mm": 2.0},
                           inversion={"enabled": False}, quiet=quiet)


def check_physics(res, mode):
    assert res.status == "converged", res.message
    s = res.summary
    # mass at every node: every sample (0D, per-segment 1D), the cycle means (the coupled
    # network's compliant segments store volume within the cycle; what the last cycle leaves
    # stored is its departure from periodicity, oned.periodic_tolerance 10⁻³)
    assert s["mass_residual"] < (1e-9 if mode == "segments" else 2e-3)
    for v in INFLOW:                          # the canonical direction, whatever the file's
        assert s["vessels"][v]["mean_flow_ml_s"] > 0.3, v
    assert 9.0 < s["total_cerebral_flow_ml_s"] < 12.0
    wf = s["waveforms"]
    assert wf["RMCA"]["model"] == "1d"
    if mode == "network":                     # a pulse wave: downstream later, pulsatile
        assert 0.4 < wf["RMCA"]["pi"] < 1.6
        assert wf["RCCA"]["transit_time_s"] < wf["RMCA"]["transit_time_s"]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", ["tapered", "short", "thin"])
def test_a_generated_anatomy_runs_the_full_model(kind, mode, capsys):
    res = simulate(generated.KINDS[kind](), mode, quiet=False)
    check_physics(res, mode)
    err = capsys.readouterr().err.splitlines()
    said = [k for k, line in enumerate(err) if line.startswith("cow: note: ")]
    assert [err[k][len("cow: note: "):] for k in said] == res.notes
    assert said == list(range(len(said)))           # before anything else the run says
    if mode == "segments":
        assert res.notes == []
    elif kind == "short":                     # below oned.lumped_below_mm: lumped, said
        assert len(res.notes) == 3
        assert all("0.5 mm long" in n and "lower oned.lumped_below_mm" in n for n in res.notes)
    elif kind == "tapered":                   # the steepest tapers (> 5°): lumped, said
        assert res.notes and all("raise oned.taper_max_angle_deg" in n for n in res.notes)
    else:
        assert res.notes == []


@pytest.mark.parametrize("mode", MODES)
def test_reversed_centerlines_give_the_same_flows(mode):
    """The Circle's seven segments (tapered) with their centerlines the other way: the
    topology marks them against the canonical direction, and every vessel's flow is the
    forward file's (the 1D march mirrored: to 10⁻⁴)."""
    forward = simulate(generated.tapered(1.5, 2), mode)
    back = simulate(generated.reversed_centerlines(generated.tapered(1.5, 2)), mode)
    check_physics(back, mode)
    signs = {s["label"]: s.get("canonical_sign") for s in back.record.topology["segments"]}
    assert all(signs[lab] == -1 for lab in generated.CIRCLE)
    for lab, v in forward.summary["vessels"].items():
        assert back.summary["vessels"][lab]["mean_flow_ml_s"] == pytest.approx(
            v["mean_flow_ml_s"], rel=1e-4, abs=1e-6), lab


def test_a_shrunk_anatomy_runs_in_both_couplings(capsys):
    """Every 1D segment of the default network shortened (×0.05–2), thinned (×0.3–1, radii ≥
    0.3 mm) and tapered by up to 2.75× (generated.shrunk): 27 of its segments lumped, the
    rest short steep tapers side by side. The coupled network ran away in cycle 1 ('segment
    LMabb: non-positive area') until the tapered ends traced their invariants at the
    neighbour's total pressure; now both couplings converge, their cycle means agree (the
    network's are what the 0D surrogate solves with its secant resistances), and the coupled
    one is a pulse wave. The anatomy is so thin that the CAM cannot restore the flows: a
    total of 4.6 mL/s, not the 9–12 of check_physics."""
    doc = generated.shrunk()
    seg, net = simulate(doc, "segments"), simulate(doc, "network", quiet=False)
    for res, mode in ((seg, "segments"), (net, "network")):
        assert res.status == "converged", res.message
        assert res.summary["mass_residual"] < (1e-9 if mode == "segments" else 2e-3)
    notes = [line for line in capsys.readouterr().err.splitlines()
             if line.startswith("cow: note: ")]
    assert len(net.notes) == len(notes) > 10
    assert all("oned.mode network: segment" in n for n in net.notes)
    for v in INFLOW:
        a = seg.summary["vessels"][v]["mean_flow_ml_s"]
        assert a > 0.1, v
        assert net.summary["vessels"][v]["mean_flow_ml_s"] == pytest.approx(a, rel=0.03), v
    assert net.summary["total_cerebral_flow_ml_s"] == pytest.approx(
        seg.summary["total_cerebral_flow_ml_s"], rel=0.02)
    wf = net.summary["waveforms"]
    assert wf["RCCA"]["transit_time_s"] < wf["RMCA"]["transit_time_s"]
    assert wf["RMCA"]["pi"] > 0.2


def test_a_stenosis_that_nearly_cuts_off_a_territory_converges():
    """An 81 % stenosis on a shrunk anatomy's 0.34 mm PCA branch (the throat 0.065 mm): one
    outlet behind it draws under a hundredth of the median outlet's flow. The CAM's first
    linearised bed law takes that outlet below P_v with a slight backflow for two network
    solves; the run stopped there
    ('venous pressure P_v = 5 mmHg is not below the outlet pressure −12.18 mmHg') until such a
    state had to persist (cow_cam.autoregulation.UNPERFUSED_STEPS). Now it converges, every
    outlet perfused from the network. The CAM's iteration is the same with 1D on or off (the
    transient is the 0D mean solve's); the test runs 1D off, 1 s instead of 22 (with 1D on,
    both couplings converge: docs/validation.md)."""
    doc = generated.reversed_centerlines(generated.shrunk(330852, 2.84))
    res = cowsim.simulate("baseline", network=doc, oned={"enabled": False},
                          stenosis=[{"segment": "RPb", "severity_pct": 81, "length_mm": 1.5}],
                          inversion={"enabled": False}, quiet=True)
    assert res.status == "converged", res.message
    q, p = res.record.outlet_flow, res.record.outlet_pressure
    assert 0.0 < q.min() < 1e-2 * np.median(q)          # the nearly cut-off outlet
    assert p.min() > 5.0                                  # every outlet above P_v
    assert min(t["mean_flow_ml_s"] for t in res.summary["territories"].values()) > 0.1
    assert res.summary["mass_residual"] < 1e-9


def test_static_junctions_that_run_away_say_what_to_change():
    """Static-pressure continuity creates kinetic energy where a branch enters a thinner end
    (docs/validation.md, "Junctions"); on a shrunk anatomy (the draw below, the same that total
    pressure runs to convergence in the fuzz of docs/validation.md) it runs away within the
    first milliseconds. The failure is one line that names the node and the option to change."""
    doc = generated.shrunk(903511, 2.76)
    res = cowsim.simulate("baseline", network=doc,
                          oned={"mode": "network", "junction": "static", "dx_max_mm": 2.0},
                          inversion={"enabled": False}, quiet=True)
    assert res.status == "failed"
    assert "\n" not in res.message
    assert "1D network: node '" in res.message and "in cycle 1" in res.message
    assert res.message.endswith("oned.junction total conserves it")
