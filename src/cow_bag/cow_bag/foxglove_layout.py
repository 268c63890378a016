"""A Foxglove layout for a run's network (`cow foxglove --write-layout FILE`; the default
network's is shipped as ros2_ws/config/foxglove/cowsim_default.json): the network as a 3D
scene (/cow/scene/network), the Circle of Willis flows (/cow/scene/cow_flows), the outlet
pressures of the CAM (/cow/cam/outlet_pressure, one line per outlet, named by territory and
node), the convergence of the loop (J_n and the CAM residual, /cow/network/convergence) and,
with 1D on, the pressure and velocity waveforms of the last 1D cycle at the middle of the CCA,
ICA, MCA and basilar (/cow/network/oned_waveforms; x: the sample of the cycle).

Load it in Foxglove (or Lichtblick) with Layouts → Import from file, then connect to the
bridge (`cow foxglove`, ws://127.0.0.1:8765) or to `cow bag play FILE --foxglove`. The panel
settings follow Foxglove's layout format (configById, layout); the Plot paths are message paths
into the topics above."""
from __future__ import annotations

from cow_bag.foxglove_scene import FLOWS_TOPIC, FRAME, TOPIC
from cow_interfaces.labels import COMMUNICATING, SEGMENTS

CONVERGENCE = "/cow/network/convergence"
OUTLET_PRESSURE = "/cow/cam/outlet_pressure"
ONED_WAVEFORMS = "/cow/network/oned_waveforms"
#: the vessels whose 1D waveforms the layout plots, and the array's layout (the topic's axes:
#: segment_1d × place {inlet, middle, outlet} × field {P, Q, A, U} × time)
WAVE_VESSELS = ("RCCA", "RICA", "RMCA", "BA")
MIDDLE, P_FIELD, U_FIELD, PLACES, FIELDS = 1, 0, 3, 3, 4


def _plot(title, paths):
    return {"title": title, "paths": [{"value": v, "label": lab, "enabled": True,
                                       "timestampMethod": "receiveTime"} for lab, v in paths],
            "showLegend": True, "legendDisplay": "floating", "showXAxisLabels": True,
            "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp"}


def _waveform_plot(title, topology, field, samples):
    """A Plot of one field of /cow/network/oned_waveforms at the middle of WAVE_VESSELS over the
    last 1D cycle (x: array index, the cycle's sample; Foxglove's slices include both ends)."""
    rows = [i for i, s in enumerate(topology["segments"]) if s.get("oned")]
    paths = []
    for lab in WAVE_VESSELS:
        i = next((k for k in rows if topology["segments"][k].get("label") == lab), None)
        if i is None:
            continue
        first = ((rows.index(i) * PLACES + MIDDLE) * FIELDS + field) * samples
        paths.append((lab, f"{ONED_WAVEFORMS}.data[{first}:{first + samples - 1}]"))
    if not paths:
        return None
    plot = _plot(title, paths)
    plot["xAxisVal"] = "index"
    plot["isSynced"] = False
    return plot


def layout(topology, samples=100) -> dict:
    """The layout of a network given its topology (the /cow/network/topology payload) and the
    run's samples per cycle."""
    labels = [s["label"] for s in topology["segments"] if s.get("label") in SEGMENTS]
    inflow = [lab for lab in labels if lab in ("RICA", "LICA", "RVA", "LVA", "BA")]
    comm = [lab for lab in labels if lab in COMMUNICATING]
    rest = [lab for lab in labels if lab not in inflow and lab not in comm]
    outlets = [(f"{k['territory']} {k['node']}", f"{OUTLET_PRESSURE}.data[{j}]")
               for j, k in enumerate(topology["sinks"])]
    panels = {
        "3D!network": {"followTf": FRAME, "scene": {"enableStats": False},
                       "topics": {TOPIC: {"visible": True}},
                       "cameraState": {"distance": 0.35, "perspective": True, "phi": 40,
                                       "thetaOffset": 0, "targetOffset": [0, 0.03, 0]}},
        "Plot!inflow": _plot("inflow arteries, mean flow (mL/s)",
                             [(lab, f"{FLOWS_TOPIC}.{lab}") for lab in inflow]),
        "Plot!communicating": _plot("communicating arteries, mean flow (mL/s; ACoA + left→right, "
                                    "PCoA + anterior→posterior)",
                                    [(lab, f"{FLOWS_TOPIC}.{lab}") for lab in comm]),
        "Plot!circle": _plot("A1, A2, M1, P1, P2, mean flow (mL/s)",
                             [(lab, f"{FLOWS_TOPIC}.{lab}") for lab in rest]),
        "Plot!outlets": _plot("outlet pressures P_outlet (mmHg)", outlets),
        "Plot!convergence": _plot("convergence: J_n (Eq 10) and CAM residual (mmHg)",
                                  [("J_n", f"{CONVERGENCE}.data[1]"),
                                   ("CAM residual", f"{CONVERGENCE}.data[3]")]),
    }
    pressure = _waveform_plot("1D pressure at the vessels' middle, last cycle (mmHg; x: "
                              "sample)", topology, P_FIELD, samples)
    velocity = _waveform_plot("1D mean velocity Q/A at the vessels' middle, last cycle "
                              "(cm/s; x: sample)", topology, U_FIELD, samples)
    right = {"direction": "row", "first": {"direction": "column", "first": "Plot!circle",
                                           "second": "Plot!outlets"},
             "second": "Plot!convergence"}
    if pressure is not None:
        panels["Plot!oned_pressure"], panels["Plot!oned_velocity"] = pressure, velocity
        right = {"direction": "column", "first": right,
                 "second": {"direction": "row", "first": "Plot!oned_pressure",
                            "second": "Plot!oned_velocity"}}
    tree = {"direction": "row", "splitPercentage": 45, "first": "3D!network",
            "second": {"direction": "column", "splitPercentage": 35,
                       "first": {"direction": "row", "first": "Plot!inflow",
                                 "second": "Plot!communicating"},
                       "second": right}}
    return {"configById": panels, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def scenario_topology(scenario="baseline") -> dict:
    """The topology a run of ``scenario`` (name or path) publishes: its network with the
    variant's edits and the collaterals, and the segments its 1D coupling resolves."""
    import json

    from cow_network.build import network_for
    from cow_coordinator.scenario import load_scenario
    from cow_network.conversions import topology_payload
    from cow_network.model import NetworkModel

    scen = load_scenario(scenario)
    net = network_for(scen.anatomy, where=scen.path)
    model = NetworkModel(net)
    oned = None
    if scen.oned.enabled and scen.oned.mode == "network":
        from cow_network.network_coupling import NetworkCoupling
        oned = NetworkCoupling(model, scen.oned)
    elif scen.oned.enabled:
        from cow_network.coupling import OneDCoupling
        oned = OneDCoupling(model, scen.oned)
    return json.loads(json.dumps(topology_payload(model, oned=oned)))


def write_layout(path, scenario="baseline") -> dict:
    import json

    from cow_coordinator.scenario import load_scenario

    doc = layout(scenario_topology(scenario), load_scenario(scenario).samples_per_cycle)
    with open(path, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    return doc
