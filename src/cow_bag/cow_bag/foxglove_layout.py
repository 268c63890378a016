"""A Foxglove layout for a run's network (`cow foxglove --write-layout FILE`; the default
network's is shipped as ros2_ws/config/foxglove/cowsim_default.json): the network as a 3D
scene (/cow/scene/network), the Circle of Willis flows (/cow/scene/cow_flows), the outlet
pressures of the CAM (/cow/cam/outlet_pressure, one line per outlet, named by territory and
node) and the convergence of the loop (J_n and the CAM residual, /cow/network/convergence).

Load it in Foxglove (or Lichtblick) with Layouts → Import from file, then connect to the
bridge (`cow foxglove`, ws://127.0.0.1:8765) or to `cow bag play FILE --foxglove`. The panel
settings follow Foxglove's layout format (configById, layout); the Plot paths are message paths
into the topics above."""
from __future__ import annotations

from cow_bag.foxglove_scene import FLOWS_TOPIC, FRAME, TOPIC
from cow_interfaces.labels import COMMUNICATING, SEGMENTS

CONVERGENCE = "/cow/network/convergence"
OUTLET_PRESSURE = "/cow/cam/outlet_pressure"


def _plot(title, paths):
    return {"title": title, "paths": [{"value": v, "label": lab, "enabled": True,
                                       "timestampMethod": "receiveTime"} for lab, v in paths],
            "showLegend": True, "legendDisplay": "floating", "showXAxisLabels": True,
            "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp"}


def layout(topology) -> dict:
    """The layout of a network given its topology (the /cow/network/topology payload)."""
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
    tree = {"direction": "row", "splitPercentage": 45, "first": "3D!network",
            "second": {"direction": "column", "splitPercentage": 50,
                       "first": {"direction": "row", "first": "Plot!inflow",
                                 "second": "Plot!communicating"},
                       "second": {"direction": "row", "first": {
                           "direction": "column", "first": "Plot!circle",
                           "second": "Plot!outlets"}, "second": "Plot!convergence"}}}
    return {"configById": panels, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def scenario_topology(scenario="baseline") -> dict:
    """The topology a run of ``scenario`` (name or path) publishes: its network with the
    variant's edits and the collaterals."""
    import json

    from cow_network.build import network_for
    from cow_coordinator.scenario import load_scenario
    from cow_network.conversions import topology_payload
    from cow_network.model import NetworkModel

    scen = load_scenario(scenario)
    net = network_for(scen.anatomy, where=scen.path)
    return json.loads(json.dumps(topology_payload(NetworkModel(net))))


def write_layout(path, scenario="baseline") -> dict:
    import json

    doc = layout(scenario_topology(scenario))
    with open(path, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    return doc
