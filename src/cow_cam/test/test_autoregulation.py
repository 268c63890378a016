"""CAM (Eq 5, 5b, 6): identity at the set-point, the compliance branches, the slope used by
the Newton step, the split over outlets, bad parameters, and the single-bed plateau."""
import numpy as np
import pytest
from scipy.optimize import brentq

from cow_cam import autoregulation as AR
from cow_cam.autoregulation import (Autoregulation, Eq6Iteration, compliance, eq5_residual,
                                    solve_outlet_pressure)
from cow_cam.territories import TABLE_A2, outlet_beds, split_weights, territory_parameters
from cow_interfaces.errors import ConfigError, NumericalError
from cow_interfaces.labels import EXTRACRANIAL_TERRITORIES

TERRS = ["RMCA", "RMCA", "RMCA", "LACA", "LACA", "RPCA"]
RADII = [1.0e-3, 0.8e-3, 0.6e-3, 0.9e-3, 0.7e-3, 0.75e-3]


@pytest.fixture
def beds():
    return outlet_beds(TERRS, RADII)


def test_identity_at_setpoint(beds):
    q0 = np.array([1.1, 0.6, 0.3, 0.8, 0.4, 0.5])
    auto = Autoregulation(beds, q0)
    upd = auto.update(q0)
    assert np.max(np.abs(upd.p_out - auto.p0)) < 1e-10
    assert np.allclose(upd.r_sa, beds.R_sa0, rtol=1e-10)
    assert np.allclose(upd.compliance, beds.C_a0)


def test_compliance_branches(beds):
    q0 = np.ones(len(beds))
    c_low = compliance(0.5 * q0, q0, beds)
    c_high = compliance(1.5 * q0, q0, beds)
    assert np.all(c_low > beds.C_a0) and np.all(c_high < beds.C_a0)   # dilation / constriction
    assert np.all(c_low < beds.C_a0 + 0.5 * beds.dC_plus)              # tanh saturation
    assert np.all(c_high >= beds.C_a0 - 0.5 * beds.dC_minus)
    eps = 1e-9                                                          # continuous at Q_0
    assert np.allclose(compliance((1 - eps) * q0, q0, beds),
                       compliance((1 + eps) * q0, q0, beds), atol=1e-7)


def test_root_is_unique_and_matches_brentq(beds):
    q0 = np.ones(len(beds))
    auto = Autoregulation(beds, q0)
    q = np.array([0.5, 0.8, 1.0, 1.2, 1.5, 2.0])
    c = compliance(q, q0, beds)
    p = solve_outlet_pressure(q, q0, auto.p0, beds, c)
    for j in range(len(q)):
        bj = outlet_beds([TERRS[j]], [RADII[j]])
        scale = beds.weight[j] / bj.weight[0]
        assert scale > 0
        f = lambda x: eq5_residual(np.array([x]), q[j:j + 1], c[j:j + 1], q0[j:j + 1],
                                   auto.p0[j:j + 1], _row(beds, j))[0]
        lo = beds.P_v[j] + q[j] * beds.R_v[j] + 1e-9
        assert p[j] == pytest.approx(brentq(f, lo, 1e5, xtol=1e-13), abs=1e-9)


def _row(beds, j):
    from dataclasses import fields, replace
    return replace(beds, **{f.name: getattr(beds, f.name)[j:j + 1] for f in fields(beds)})


def test_slope_matches_finite_difference(beds):
    q0 = (96.0 - 5.0) / beds.R_bed0            # each outlet's own baseline flow
    auto = Autoregulation(beds, q0)
    for x in (0.5, 0.9, 1.0, 1.1, 1.6):
        q = x * q0
        h = 1e-6
        fd = (auto.update(q + h).p_out - auto.update(q - h).p_out) / (2 * h)
        assert np.allclose(auto.update(q).slope, fd, rtol=1e-5)


def test_split_reproduces_territory(beds):
    # weights ∝ r³ within a territory; parallel resistances and summed volumes = Table A2
    w = split_weights([1.0, 0.8, 0.6])
    assert w.sum() == pytest.approx(1.0) and w[0] / w[1] == pytest.approx(1 / 0.8 ** 3)
    mca = [i for i, t in enumerate(TERRS) if t == "RMCA"]
    t = TABLE_A2["MCA"]
    assert 1 / np.sum(1 / beds.R_sa0[mca]) == pytest.approx(t.R_sa0)
    assert 1 / np.sum(1 / beds.R_v[mca]) == pytest.approx(t.R_v)
    assert np.sum(beds.V_sa0[mca]) == pytest.approx(t.V_sa0)
    assert np.sum(beds.C_a0[mca]) == pytest.approx(t.C_a0)
    # the split outlets at common pressure and relative flow behave as the territory bed
    terr = outlet_beds(["RMCA"], [1e-3])
    q0 = beds.weight[mca] * 2.0
    split = Autoregulation(_sub(beds, mca), q0)
    whole = Autoregulation(terr, np.array([2.0]))
    for x in (0.7, 1.0, 1.3):
        assert np.allclose(split.update(x * q0).p_out, whole.update(np.array([x * 2.0])).p_out,
                           rtol=1e-10)


def _sub(beds, idx):
    from dataclasses import fields, replace
    return replace(beds, **{f.name: getattr(beds, f.name)[idx] for f in fields(beds)})


def test_single_bed_plateau():
    """A single MCA bed behind 5 mmHg·s/mL: −12 %…+3 % of Q_0 for 60–120 mmHg (model-notes)."""
    bed = outlet_beds(["RMCA"], [1e-3])
    r_up, pa0 = 5.0, 95.0
    q0 = (pa0 - bed.P_v[0]) / (r_up + bed.R_bed0[0])
    auto = Autoregulation(bed, np.array([q0]))
    ratios = []
    for pa in (60.0, 80.0, 100.0, 120.0):
        g = lambda q: (pa - auto.update(np.array([q])).p_out[0]) / r_up - q
        ratios.append(brentq(g, 0.05 * q0, 3 * q0) / q0)
    assert 0.87 < ratios[0] < 0.92 and 1.0 < ratios[-1] < 1.06
    assert all(a < b for a, b in zip(ratios, ratios[1:]))


def test_fixed_bed_without_cam(beds):
    q0 = np.ones(len(beds))
    auto = Autoregulation(beds, q0, enabled=False)
    upd = auto.update(0.5 * q0)
    assert np.allclose(upd.p_out, beds.P_v + 0.5 * beds.R_bed0)
    assert np.allclose(upd.slope, beds.R_bed0)


def test_impaired_territory_is_fixed():
    b = outlet_beds(TERRS, RADII, {"RMCA": {"impaired": True}})
    auto = Autoregulation(b, np.ones(len(b)))
    upd = auto.update(0.5 * np.ones(len(b)))
    mca = np.array([t == "RMCA" for t in TERRS])
    assert np.allclose(upd.resistance[mca], b.R_bed0[mca])
    assert np.all(upd.resistance[~mca] < b.R_bed0[~mca])        # the others dilate


def test_a_fixed_outlet_model_beside_autoregulated_outlets_keeps_its_law():
    """An outlet with a fixed model (an external carotid's bed: C_a = 0, no Eq 5) beside
    autoregulated ones, away from the set-point: its law stays P_v + Q R, the others regulate
    exactly as without it (issue 18: Eq 5 was evaluated at the fixed outlet too and failed)."""
    models = [None] * len(TERRS) + [{"kind": "resistance", "R": 40.7, "P_v": 5.0}]
    b = outlet_beds(TERRS + ["RECA"], RADII + [1.5e-3], models=models)
    q0 = np.array([1.1, 0.6, 0.3, 0.8, 0.4, 0.5, 2.0])
    q = 0.7 * q0
    upd = Autoregulation(b, q0).update(q)
    assert upd.p_out[-1] == 5.0 + q[-1] * 40.7 and upd.slope[-1] == 40.7
    alone = Autoregulation(outlet_beds(TERRS, RADII), q0[:-1]).update(q[:-1])
    assert np.array_equal(upd.p_out[:-1], alone.p_out)
    assert np.array_equal(upd.resistance[:-1], alone.resistance)
    assert np.all(upd.resistance[:-1] < b.R_bed0[:-1])           # they dilate at 70 %


def test_an_autoregulated_bed_without_compliance_is_refused():
    b = outlet_beds(TERRS, RADII, {"RMCA": {"C_a0": 0.0, "dC_minus": 0.0}})
    with pytest.raises(ConfigError, match="territory RMCA: C_a0 = 0"):
        Autoregulation(b, np.ones(len(b)))


@pytest.mark.parametrize("override, problem", [
    ({"C_a0": -0.1}, "C_a0 must be >= 0"),
    ({"V_sa0": 0.0}, "V_sa0 must be > 0"),
    ({"dC_minus": 1.0}, "compliance would become negative"),
    ({"R_v": -1.0}, "R_v must be >= 0"),
    ({"gain": 1.0}, "unknown parameter"),
    ({"G_q": "high"}, "must be a number"),
    ({"impaired": "yes"}, "true/false"),
])
def test_bad_parameters(override, problem):
    with pytest.raises(ConfigError) as e:
        territory_parameters("RMCA", override, "scenario.yaml: cam")
    assert problem in str(e.value) and "RMCA" in str(e.value)


def test_pv_above_outlet_pressure_is_rejected():
    with pytest.raises(NumericalError, match="no Eq 5 root"):
        b = outlet_beds(["RMCA"], [1e-3])
        Autoregulation(b, np.array([1.0])).update(np.array([-0.5]))


def test_eq6_iteration_counts_and_converges(beds):
    # a single outlet behind a resistance: the Newton iteration with trust region converges
    b = outlet_beds(["RMCA"], [1e-3])
    r_up = 5.0
    q0 = np.array([(96.0 - 5.0) / (r_up + b.R_bed0[0])])
    it = Eq6Iteration(Autoregulation(b, q0), tolerance=1e-8)
    upd = it.initial()
    for _ in range(100):
        a = upd.p_out - upd.slope * upd.q
        q = (70.0 - a) / (r_up + upd.slope)             # network: P_up = 70 mmHg
        upd = it.step(q)
        if it.converged:
            break
    assert it.converged and it.k < 40
    assert 0.85 < upd.q[0] / q0[0] < 1.0


def _cam_adapter(setpoints):
    """A CamAdapter configured on the default network's topology (None: set-point mode)."""
    from cow_cam.adapter import CamAdapter
    from cow_interfaces import topics as T
    from cow_network.build import default_network_path
    from cow_network.conversions import topology_payload
    from cow_network.loader import load_network
    from cow_network.model import NetworkModel

    topo = topology_payload(NetworkModel(load_network(default_network_path())))
    a = CamAdapter()
    a.on_configure({"setpoints": setpoints}, {T.TOPOLOGY.name: topo})
    return a


def test_outlet_pressure_topic_carries_outlet_pressures_from_the_first_message():
    """/cow/cam/outlet_pressure (mmHg) at init: with the set-points known, P_0 = P_v + Q_0 R_0
    (the baseline outlet pressures); in set-point mode (Q_0 being determined) the fixed beds at
    zero flow, P_v — not the bed law at a placeholder 1 mL/s (220-833 mmHg before). The update
    after a network solve carries P_v + R Q at the network's flows."""
    from cow_interfaces import topics as T
    from cow_interfaces.arrays import encode

    def pressure(reply):
        return next(o.value for o in reply.outputs if o.topic == T.OUTLET_PRESSURE.name)

    a = _cam_adapter(None)
    init = pressure(a.on_init({}, {}))
    assert np.allclose(init, a.beds.P_v)
    n = a.n_outlets
    q = np.full(n, 0.25)
    state = encode(T.OUTLET_STATE.name, np.column_stack([q, a.beds.P_v + q * a.beds.R_bed0]), 1)
    upd = pressure(a.on_update({}, {T.OUTLET_STATE.name: state}))
    assert np.allclose(upd, a.beds.P_v + q * a.beds.R_bed0)
    brain = ~np.isin(a.beds.territory, EXTRACRANIAL_TERRITORIES)   # the ECA beds take more
    assert 20 < upd[brain].min() and upd.max() < 200
    q0 = np.full(n, 0.25)
    b = _cam_adapter(list(q0))
    init = pressure(b.on_init({}, {}))
    assert np.allclose(init, b.beds.P_v + q0 * (b.beds.R_sa0 + b.beds.R_v))


def test_cut_off_outlets_keep_a_fixed_bed_and_do_not_slow_the_others(beds):
    # outlet 0 behind an occlusion without collaterals (cut off): no flow reaches it. It keeps
    # the fixed bed (intercept P_v: its part of the network sits at P_v with zero flow), the
    # Eq 5 root is never asked of it at Q = 0, and the damping is set by the live outlets only.
    q0 = np.array([1.1, 0.6, 0.3, 0.8, 0.4, 0.5])
    cut = np.array([True, False, False, False, False, False])
    auto = Autoregulation(beds, q0, cut_off=cut)
    assert not auto.active[0] and auto.active[1:].all()
    it = Eq6Iteration(auto, tolerance=1e-10)
    first = it.initial()
    assert first.p_out[0] - first.slope[0] * first.q[0] == pytest.approx(beds.P_v[0])
    q = q0.copy()
    q[0] = -1e-17                                      # round-off of a part at rest
    q[1:] *= 1.02                                      # the live outlets within the trust region
    for _ in range(2 * AR.UNPERFUSED_STEPS):                      # no error for the cut outlet
        it.check_state(q, np.r_[beds.P_v[0], np.full(5, 80.0)])
    upd = it.step(q)
    assert it.theta == 1.0                             # not damped by the cut-off outlet
    assert upd.q[0] == 0.0 and np.all(upd.q[1:] == q[1:])
    same = Eq6Iteration(Autoregulation(beds, q0), tolerance=1e-10).step(np.r_[q0[0], q[1:]])
    assert np.array_equal(upd.p_out[1:], same.p_out[1:])     # live outlets: Eq 5 as before
    # a live outlet with neither pressure head nor forward flow is a passing state of the
    # linearisation for a few network solves (it recovers: the count starts again), and an
    # error of the run's state (not of its input) when it persists
    dead = (np.r_[0.0, 0.0, q0[2:]], np.r_[5.0, 4.0, np.full(4, 80.0)])
    for _ in range(AR.UNPERFUSED_STEPS - 1):
        it.check_state(*dead)
    it.check_state(q0, np.full(6, 80.0))
    for _ in range(AR.UNPERFUSED_STEPS - 1):
        it.check_state(*dead)
    with pytest.raises(NumericalError, match="venous pressure .* no blood flows in"):
        it.check_state(*dead)
