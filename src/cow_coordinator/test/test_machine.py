"""The Fig. 2 state machine alone, against a scripted fake transport (milliseconds, no ROS 2,
no model): its phases, each convergence test, failures and timeouts, checkpoints and resume."""
import numpy as np
import pytest

from cow_coordinator.machine import Condition, Phase, Plan, RunFailed, RunMachine
from cow_coordinator.transport import Store, Transport
from cow_interfaces import arrays
from cow_interfaces import topics as T

N_OUT, NT = 3, 8


class FakeTransport(Transport):
    """Answers every request like the nodes would, from a script: ``cam_updates`` CAM updates
    until converged, the J_n sequence ``J``, the relative change of the heart's P_ao per
    exchange ``heart_changes`` (closed loop)."""

    def __init__(self, J=(0.5, 0.05, 0.005), cam_updates=2, heart_changes=(0.1, 1e-4),
                 fail=None):
        self.store = Store()
        self.sent = []                 # (phase value, target, node phase, inputs, params)
        self.J = list(J)
        self.cam_updates = cam_updates
        self.heart_changes = list(heart_changes)
        self.fail = fail               # (target, node phase) that raises RunFailed
        self._cam_k = 0
        self._p_ao = 100.0

    def _put(self, topic, rid, values, period=None):
        self.store.put(topic, rid, arrays.encode(topic, values, rid, "", period))

    def round_trip(self, req, machine):
        self.sent.append((machine.phase.value, req.target, req.phase, dict(req.inputs),
                          dict(req.params)))
        if self.fail == (req.target, req.phase):
            raise RunFailed(f"phase {machine.phase.value}: {req.target} node did not answer "
                            f"{req.phase!r} (request {req.request_id}) within "
                            f"{req.timeout_s:g} s")
        rid = req.request_id
        if (req.target, req.phase) == ("network", "configure"):
            self.store.put(T.TOPOLOGY.name, rid, {"sinks": [{"node": f"o{i}"} for i in
                                                            range(N_OUT)]})
        elif (req.target, req.phase) == ("heart", "cycle"):
            if T.CEREBRAL_INFLOW.name in req.inputs and self.heart_changes:
                self._p_ao *= 1.0 + self.heart_changes.pop(0)
            self._put(T.AORTIC_PRESSURE.name, rid, np.full(NT, self._p_ao), 1.0)
        elif req.target == "cam" and req.phase in ("init", "update"):
            self._cam_k = 0 if req.phase == "init" else self._cam_k + 1
            self._put(T.OUTLET_PRESSURE.name, rid, np.full(N_OUT, 50.0))
            self._put(T.OUTLET_BED.name, rid, np.ones((N_OUT, 3)))
            self._put(T.OUTLET_COMPLIANCE.name, rid, np.full(N_OUT, 0.01))
            if req.phase == "update":
                return {"k": self._cam_k, "residual": 10.0 ** -self._cam_k,
                        "converged": self._cam_k >= self.cam_updates, "worst_outlet": "o1"}
        elif (req.target, req.phase) == ("network", "solve_mean"):
            self._put(T.OUTLET_STATE.name, rid, np.column_stack([np.arange(1.0, N_OUT + 1),
                                                                 np.full(N_OUT, 60.0)]))
        elif (req.target, req.phase) == ("network", "solve_cycle"):
            for t in (T.SEGMENT_FLOW.name, T.NODE_PRESSURE.name):
                self._put(t, rid, np.ones((4, NT)), 1.0)
            self._put(T.CEREBRAL_INFLOW.name, rid, np.ones(NT), 1.0)
            self._put(T.SEGMENT_RESISTANCE.name, rid, np.ones(4))
        elif (req.target, req.phase) == ("network", "solve_1d"):
            self._put(T.CONVERGENCE.name, rid, [req.params["n"], self.J.pop(0), 0, 0, 0])
        return {}


def plan(conditions=1, oned=True, closed_loop=False, max_outer=10, checkpoints=False,
         inversion=True, phase_timeout_s=42.0, cam_compliance=False):
    conds = [Condition("baseline", {"net": 1}, {"mode": "m"}, {"enabled": False}, True, oned,
                       cam_compliance)]
    if conditions == 2:
        conds.append(Condition("scenario", {"net": 2}, {"mode": "m"}, {"enabled": True}, False,
                               oned, cam_compliance))
    return Plan(conds, {"lambda1": 1.0, "ensemble": {"members": 0}} if inversion else None,
                max_outer=max_outer,
                oned_tolerance=0.01, closed_loop=closed_loop, heart_tolerance=1e-3,
                cam_max_iterations=5, phase_timeout_s=phase_timeout_s, checkpoints=checkpoints)


def run(p, transport, **kw):
    m = RunMachine(p, transport.store)
    return m.drive(transport, **kw), transport


def test_phases_of_one_condition_follow_fig2():
    m, t = run(plan(), FakeTransport(J=(0.5, 0.005), cam_updates=2))
    assert m.phase is Phase.FINALIZE and m.error is None
    steps = [(s[0], s[1], s[2]) for s in t.sent]
    configure = [("configure", n, "configure") for n in ("heart", "network", "cam", "inversion")]
    outer = [("heart", "heart", "cycle"), ("cam_init", "cam", "init"),
             ("network_mean", "network", "solve_mean"), ("cam_update", "cam", "update"),
             ("network_mean", "network", "solve_mean"), ("cam_update", "cam", "update"),
             ("network_cycle", "network", "solve_cycle"), ("oned", "network", "solve_1d")]
    assert steps == configure + outer + outer + [("inversion", "inversion", "solve")]
    r = m.scenario_result
    assert r.converged and r.outer_iterations == 2 and r.J == [0.5, 0.005]
    assert r.cam_iterations == [2, 2] and m.inversion_rid == len(t.sent)
    # every request carries the plan's phase timeout
    assert all(req.timeout_s == 42.0 for req in [m.pending])


def test_inputs_name_the_request_ids_they_read():
    m, t = run(plan(inversion=False), FakeTransport(J=(0.001,), cam_updates=1))
    by = {(s[1], s[2]): s for s in t.sent}
    heart_rid = next(i + 1 for i, s in enumerate(t.sent) if s[2] == "cycle")
    cam_init_rid = next(i + 1 for i, s in enumerate(t.sent) if s[2] == "init")
    mean = by[("network", "solve_mean")]
    assert mean[3] == {T.AORTIC_PRESSURE.name: heart_rid, T.OUTLET_PRESSURE.name: cam_init_rid,
                       T.OUTLET_BED.name: cam_init_rid}
    assert by[("cam", "configure")][3] == {T.TOPOLOGY.name: 2}      # the network's configure


def test_the_coupled_network_reads_the_cams_compliances_from_the_same_request():
    """oned.mode network with bed_compliance cam: the network's solves name
    /cow/cam/outlet_compliance of the CAM request that gave the bed law, and the machine waits
    for it; without, a CAM that publishes only the bed law and pressures (protocol 1) will do."""
    m, t = run(plan(inversion=False, cam_compliance=True),
               FakeTransport(J=(0.001,), cam_updates=1))
    by = {(s[1], s[2]): s for s in t.sent}
    cam_rid = max(i + 1 for i, s in enumerate(t.sent) if s[1] == "cam")
    assert by[("network", "solve_cycle")][3][T.OUTLET_COMPLIANCE.name] == cam_rid


def test_without_1d_one_outer_iteration_converges():
    m, t = run(plan(oned=False, inversion=False), FakeTransport(cam_updates=1))
    assert m.scenario_result.converged and m.scenario_result.outer_iterations == 1
    assert not any(s[2] == "solve_1d" for s in t.sent)


def test_J_above_tolerance_until_max_outer_is_not_converged():
    m, _ = run(plan(max_outer=3, inversion=False), FakeTransport(J=(0.5, 0.4, 0.3)))
    r = m.scenario_result
    assert m.error is None and not r.converged and r.outer_iterations == 3
    assert m.phase is Phase.FINALIZE


def test_closed_loop_needs_the_heart_exchange_to_settle():
    # J converges at once, but the aortic pressure changes by 10 % in the first exchange
    m, t = run(plan(closed_loop=True, inversion=False),
               FakeTransport(J=(0.001, 0.001, 0.001), heart_changes=(0.1, 1e-4)))
    r = m.scenario_result
    assert r.converged and r.outer_iterations == 3
    assert r.heart_changes == pytest.approx([0.1, 1e-4])
    # from the second exchange on, the heart reads the last network cycle's inflow
    cycles = [s for s in t.sent if s[2] == "cycle"]
    assert cycles[0][3] == {} and T.CEREBRAL_INFLOW.name in cycles[1][3]


def test_cam_not_converging_fails_the_run_naming_the_outlet():
    m, _ = run(plan(), FakeTransport(cam_updates=99))
    assert m.phase is Phase.FAILED
    assert m.error.startswith("phase cam_update: CAM did not converge in 5 iterations")
    assert "at outlet o1" in m.error


def test_a_timeout_of_the_transport_fails_the_run():
    m, _ = run(plan(), FakeTransport(fail=("network", "solve_1d")))
    assert m.phase is Phase.FAILED and "network node did not answer 'solve_1d'" in m.error
    assert "within 42 s" in m.error


def test_two_conditions_pass_the_set_points_on():
    m, t = run(plan(conditions=2, inversion=False), FakeTransport(J=(0.001, 0.001)))
    assert [r.name for r in m.results] == ["baseline", "scenario"]
    cam_cfg = [s[4] for s in t.sent if (s[1], s[2]) == ("cam", "configure")]
    assert cam_cfg[0]["setpoints"] is None                     # set-point mode: fixed beds
    assert cam_cfg[1]["setpoints"] == [1.0, 2.0, 3.0]           # the baseline's outlet flows
    assert m.setpoints.tolist() == [1.0, 2.0, 3.0]


def test_resume_from_a_checkpoint_continues_the_same_run():
    script = dict(J=(0.5, 0.2, 0.05, 0.005), cam_updates=1)
    full, tf = run(plan(checkpoints=True), FakeTransport(**script),
                   save_checkpoint=lambda m: None)
    saved = []
    part = RunMachine(plan(checkpoints=True), Store())
    tp = FakeTransport(**script)
    part.store = tp.store

    def save(m):
        saved.append(m.state())
        if len(saved) == 2:                                    # "killed" after the 2nd
            raise RunFailed("interrupted")
    part.drive(tp, save_checkpoint=save)
    assert part.phase is Phase.FAILED and saved[-1]["tag"] == "c0i2"
    assert [s[2] for s in tf.sent].count("checkpoint") == 2 * 3   # heart and network, 3 times
    resumed = RunMachine(plan(checkpoints=True), Store())
    tr = FakeTransport(J=script["J"][2:], cam_updates=1)
    resumed.store = tr.store
    resumed.restore(saved[-1])
    resumed.drive(tr, resume=True, save_checkpoint=lambda m: None)
    steps = [(s[1], s[2]) for s in tr.sent]
    assert steps[:4] == [("heart", "configure"), ("network", "configure"),
                         ("cam", "configure"), ("inversion", "configure")]
    assert steps[4:6] == [("heart", "restore"), ("network", "restore")]
    a, b = full.scenario_result, resumed.scenario_result
    assert b.converged and b.outer_iterations == a.outer_iterations == 4 and b.J == a.J
    # after the restore the requests are those of the uninterrupted run from iteration 3 on
    tail = [(s[1], s[2]) for s in tf.sent]
    first = next(i for i, s in enumerate(tf.sent) if s[2] == "checkpoint" and
                 s[4]["tag"] == "c0i2")
    assert steps[6:] == tail[first + 2:]
