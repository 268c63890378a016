"""Topic names and layouts: the contract between cowsim nodes (docs/topics.md).

Every topic lives under ``/cow``. Array topics are ``std_msgs/msg/Float64MultiArray`` whose
``layout.dim`` labels name the axes and units (see :mod:`cow_interfaces.arrays`); JSON topics are
``std_msgs/msg/String`` holding one JSON object with ``version`` and ``request_id``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

PROTOCOL_VERSION = 1
NAMESPACE = "/cow"

FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"



@dataclass(frozen=True)
class Axis:
    """One array axis. ``unit`` is the unit of the axis coordinate (``time`` in s); a field axis
    lists its fields as (name, unit) pairs, e.g. outlet_state's {Q[mL/s], P[mmHg]}."""

    name: str
    unit: str = ""
    fields: tuple = ()


@dataclass(frozen=True)
class ArrayTopic:
    name: str
    axes: tuple
    unit: str            # unit of the values ("" when the last axis is a field axis)
    sign: str            # "any" | "nonneg" | "positive" | "unit_interval"
    description: str
    transient_local: bool = False
    msg_type: str = FLOAT64_ARRAY


@dataclass(frozen=True)
class JsonTopic:
    name: str
    description: str
    required: tuple = field(default_factory=tuple)   # keys that must be present
    transient_local: bool = False
    msg_type: str = STRING


TIME = Axis("time", "s")

TOPOLOGY = JsonTopic(
    "/cow/network/topology",
    "network description: nodes, segments, sources, sinks, territories, labels, units",
    required=("network", "nodes", "segments", "sources", "sinks", "units"),
    transient_local=True)
COMMAND = JsonTopic(
    "/cow/coordinator/command",
    "phase command: target node, phase, iteration, request id, input request ids, parameters",
    required=("target", "phase"))
STATUS = JsonTopic(
    "/cow/coordinator/status",
    "run status: phase, iteration, residuals, progress, errors",
    required=("phase",))
PATHS = JsonTopic(
    "/cow/inversion/paths",
    "feasible path set: per path id, source, sink, segment ids",
    required=("paths",))
HEART_METRICS = JsonTopic(
    "/cow/heart/metrics",
    "heart figures of the last cycle: cardiac output, aortic pressures, ejection fraction",
    required=("mode",))


def node_status_topic(node: str) -> str:
    """Heartbeat / acknowledgement / error topic of one node."""
    return f"{NAMESPACE}/{node}/status"


def node_status(node: str) -> JsonTopic:
    """The spec of a node's status topic (the nodes are named in :mod:`cow_interfaces.registry`)."""
    return JsonTopic(node_status_topic(node),
                     f"{node} node heartbeat, acknowledgements, errors and compute time",
                     required=("node", "state"))


def status_owner(name: str) -> str | None:
    """The node of a node status topic /cow/<node>/status (not the coordinator's)."""
    parts = name.split("/")
    if (len(parts) == 4 and parts[0] == "" and "/" + parts[1] == NAMESPACE and parts[3] == "status"
            and parts[2] and parts[2] != "coordinator"):
        return parts[2]
    return None

AORTIC_PRESSURE = ArrayTopic(
    "/cow/heart/aortic_pressure", (TIME,), "mmHg", "positive",
    "P_ao(t) over one cardiac cycle")
CEREBRAL_INFLOW = ArrayTopic(
    "/cow/network/cerebral_inflow", (TIME,), "mL/s", "any",
    "flow drawn by the cerebral network from the aortic compartment over one cycle")
OUTLET_STATE = ArrayTopic(
    "/cow/network/outlet_state",
    (Axis("outlet"), Axis("field", fields=(("Q", "mL/s"), ("P", "mmHg")))), "", "any",
    "cycle-mean outlet flow and pressure")
OUTLET_PRESSURE = ArrayTopic(
    "/cow/cam/outlet_pressure", (Axis("outlet"),), "mmHg", "nonneg",
    "P_outlet,k of Eq 5 (cycle mean): the outlet pressure of the bed law at its linearisation "
    "flow (a venous pressure may be 0)")
OUTLET_BED = ArrayTopic(
    "/cow/cam/outlet_bed",
    (Axis("outlet"), Axis("field", fields=(("dPdQ", "mmHg*s/mL"), ("R", "mmHg*s/mL"),
                                           ("Q", "mL/s")))), "",
    "nonneg",
    "per outlet: the bed law linearised at flow Q (P = P_outlet + dPdQ (Q' - Q): the Newton "
    "step of the Eq 6 iteration) and the bed's instantaneous resistance R = R_sa + R_v")
OUTLET_COMPLIANCE = ArrayTopic(
    "/cow/cam/outlet_compliance", (Axis("outlet"),), "mL/mmHg", "nonneg",
    "per outlet: the bed's arteriolar compliance C_a (Eq 5b; 0 for a fixed outlet model), with "
    "/cow/cam/outlet_bed (same request id); the coupled 1D network's outlet Windkessels use it")
CAM_SETPOINT = ArrayTopic(
    "/cow/cam/setpoint", (Axis("outlet"),), "mL/s", "positive",
    "Q_outlet,0: autoregulation set-point flow per outlet (baseline run)")
SEGMENT_FLOW = ArrayTopic(
    "/cow/network/segment_flow", (Axis("segment"), TIME), "mL/s", "any",
    "Q_ij(t) per segment (Eq 7), positive from 'from' to 'to' node")
NODE_PRESSURE = ArrayTopic(
    "/cow/network/node_pressure", (Axis("node"), TIME), "mmHg", "any",
    "P_i(t) per network node")
SEGMENT_RESISTANCE = ArrayTopic(
    "/cow/network/segment_resistance", (Axis("segment"),), "mmHg*s/mL", "positive",
    "current 0D resistance per segment (Eq 1, 9, 11)")
CONVERGENCE = ArrayTopic(
    "/cow/network/convergence",
    (Axis("field", fields=(("n", "1"), ("J", "1"), ("cam_iterations", "1"),
                           ("cam_residual", "mmHg"), ("stenosis_iterations", "1"))),),
    "", "nonneg",
    "outer iteration n, J_n of Eq 10, CAM iterations and residual of the last inner loop")
#: the places of /cow/network/oned_waveforms
PLACES = ("inlet", "middle", "outlet")
ONED_WAVEFORMS = ArrayTopic(
    "/cow/network/oned_waveforms",
    (Axis("segment_1d"), Axis("place", fields=tuple((p, "1") for p in PLACES)),
     Axis("field", fields=(("P", "mmHg"), ("Q", "mL/s"), ("A", "mm^2"), ("U", "cm/s"))), TIME),
    "", "any",
    "P(t), Q(t), A(t) and the cross-sectional mean velocity U = Q/A at the inlet, middle and "
    "outlet node of every 1D segment (rows: the topology's segments marked oned, in order) "
    "over the last 1D cycle (Eq 8)")
PATH_FLOW = ArrayTopic(
    "/cow/inversion/path_flow", (Axis("path"),), "mL/s", "nonneg",
    "x_p of Eq 15")
ATTRIBUTION = ArrayTopic(
    "/cow/inversion/attribution", (Axis("sink"), Axis("source")), "1", "unit_interval",
    "theta_ij of Eq 16 (rows: sinks in topology order)")
ENSEMBLE = ArrayTopic(
    "/cow/inversion/ensemble",
    (Axis("path"), Axis("field", fields=(("median", "mL/s"), ("q1", "mL/s"), ("q3", "mL/s"),
                                         ("whisker_lo", "mL/s"), ("whisker_hi", "mL/s"),
                                         ("mean", "mL/s"), ("sd", "mL/s"), ("score", "1")))),
    "", "nonneg", "Appendix B ensemble statistics per path")

ARRAY_TOPICS = {t.name: t for t in (
    AORTIC_PRESSURE, CEREBRAL_INFLOW, OUTLET_STATE, OUTLET_PRESSURE, OUTLET_BED, OUTLET_COMPLIANCE,
    CAM_SETPOINT,
    SEGMENT_FLOW, NODE_PRESSURE, SEGMENT_RESISTANCE, CONVERGENCE, ONED_WAVEFORMS, PATH_FLOW, ATTRIBUTION,
    ENSEMBLE)}
#: the fixed JSON topics; every node's status topic is one more (:func:`node_status`)
JSON_TOPICS = {t.name: t for t in (TOPOLOGY, COMMAND, STATUS, PATHS, HEART_METRICS)}
ALL_TOPICS = {**ARRAY_TOPICS, **JSON_TOPICS}


def topic_spec(name: str):
    """The spec of a contract topic (a node status topic included); None outside the
    contract."""
    spec = ALL_TOPICS.get(name)
    if spec is None and status_owner(name) is not None:
        spec = node_status(status_owner(name))
    return spec


def json_spec(name: str):
    """The spec of a JSON topic of the contract, or None."""
    spec = topic_spec(name)
    return spec if isinstance(spec, JsonTopic) else None
