"""The nodes of a run, each named once: what it reads and writes, where its physics is, how its
process is started and called (docs/topics.md, "Nodes").

Everything that needs the node set reads it here: the ROS 2 node shell (its subscriptions and
publishers), the in-process transport (which adapter answers which command), the launcher
(process entry module, process name, the modules to import before forking), the coordinator's
start-up check (the links that must be matched), the Fig. 2 machine (the configure order, the
phases each node answers, which nodes carry state from one outer iteration to the next), the
coordinator's validation of a scenario before any node starts (each node's ``validate`` hook),
``cow bag retest`` (a node's inputs and outputs) and the topic table of docs/topics.md
(producer → consumers, tested against it).

Classes are named by ``module:attribute`` strings and imported on demand, so this module — the
contract — imports no model package."""
from __future__ import annotations

import importlib
from dataclasses import dataclass

from cow_interfaces import topics as T


class Phases:
    """The phases a node answers (the ``phase`` of a command, ``on_<phase>`` of its adapter;
    checkpoint and restore are the node shell's, for a stateful node)."""

    CONFIGURE = "configure"
    CYCLE = "cycle"                 # heart: P_ao(t) of one cycle
    INIT = "init"                   # cam: the bed law of iteration 0
    UPDATE = "update"               # cam: one Eq 5 step of the Eq 6 iteration
    SOLVE_MEAN = "solve_mean"       # network: the cycle-mean solve
    SOLVE_CYCLE = "solve_cycle"     # network: the pulsatile solve
    SOLVE_1D = "solve_1d"           # network: one 1D cycle
    SOLVE = "solve"                 # inversion
    CHECKPOINT = "checkpoint"
    RESTORE = "restore"
    FLUSH = "flush"                 # recorder: everything received so far onto disk


@dataclass(frozen=True)
class NodeSpec:
    name: str
    kind: str                   # "model": physics behind an adapter; "tool": recorder, bridge
    inputs: tuple = ()          # topics the node subscribes to (its inputs)
    outputs: tuple = ()         # topics it publishes (besides its status)
    adapter: str = ""           # "module:Class" of the pure adapter (model nodes)
    node_class: str = ""        # "module:Class" of the ROS 2 node of a tool node
    module: str = ""            # process entry module (``python -m MODULE``), has main()
    preload: tuple = ()         # rclpy-free modules the launcher imports before forking it
    links: tuple | None = None  # topics whose publishers must be matched before a run starts
    description: str = ""
    phases: tuple = ()          # the phases it answers (Phases), configure first
    stateful: bool = False      # carries state across outer iterations (checkpoint, restore)
    #: "module:function" checking the node's configure parameters before a run starts:
    #: validate(params, context, where) → what later nodes' checks need (the context)
    validate: str = ""
    configure_inputs: tuple = ()    # topics its configure command takes (the topology)
    configure_outputs: tuple = ()   # topics its configure command produces
    #: the scenario option that switches the node on ("section.option"); None: always runs
    enabled_by: str | None = None
    #: configured and run once, for the last condition, after every other (the inversion)
    final: bool = False

    @property
    def process_name(self) -> str:
        """What the node's process calls itself (/proc/PID/comm, at most 15 characters)."""
        return f"cow_{self.name}"[:15]

    @property
    def ros_name(self) -> str:
        """The ROS 2 node name."""
        return f"cow_{self.name}"

    @property
    def startup_links(self) -> tuple:
        return self.inputs if self.links is None else self.links

    def adapter_class(self):
        if not self.adapter:
            raise KeyError(f"node {self.name} has no adapter (a {self.kind} node)")
        return load(self.adapter)


def load(ref: str):
    """The object named by ``module:attribute``."""
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


NODES = {s.name: s for s in (
    NodeSpec("heart", "model",
             inputs=(T.CEREBRAL_INFLOW.name,),
             outputs=(T.AORTIC_PRESSURE.name, T.HEART_METRICS.name),
             adapter="cow_heart.adapter:HeartAdapter", module="cow_heart.node",
             preload=("cow_heart.adapter",),
             description="P_ao(t) of one cycle: prescribed waveform or closed-loop heart "
                         "(Eq 3-4)",
             phases=(Phases.CONFIGURE, Phases.CYCLE), stateful=True,
             validate="cow_heart.build:validate"),
    NodeSpec("network", "model",
             inputs=(T.AORTIC_PRESSURE.name, T.OUTLET_PRESSURE.name, T.OUTLET_BED.name,
                     T.OUTLET_COMPLIANCE.name),
             outputs=(T.TOPOLOGY.name, T.OUTLET_STATE.name, T.SEGMENT_FLOW.name,
                      T.NODE_PRESSURE.name, T.CEREBRAL_INFLOW.name, T.SEGMENT_RESISTANCE.name,
                      T.CONVERGENCE.name, T.ONED_WAVEFORMS.name),
             adapter="cow_network.adapter:NetworkAdapter", module="cow_network.node",
             preload=("cow_network.adapter", "cow_network.oned"),
             description="0D network (Eq 1, 2, 7), stenoses (Eq 11-12), 1D segments (Eq 8-10)",
             phases=(Phases.CONFIGURE, Phases.SOLVE_MEAN, Phases.SOLVE_CYCLE, Phases.SOLVE_1D),
             stateful=True, validate="cow_network.build:validate",
             configure_outputs=(T.TOPOLOGY.name,)),
    NodeSpec("cam", "model",
             inputs=(T.TOPOLOGY.name, T.OUTLET_STATE.name),
             outputs=(T.OUTLET_PRESSURE.name, T.OUTLET_BED.name, T.OUTLET_COMPLIANCE.name,
                      T.CAM_SETPOINT.name),
             adapter="cow_cam.adapter:CamAdapter", module="cow_cam.node",
             preload=("cow_cam.adapter",),
             description="cerebral autoregulation at every outlet (Eq 5-6, Table A2)",
             phases=(Phases.CONFIGURE, Phases.INIT, Phases.UPDATE),
             validate="cow_cam.build:validate", configure_inputs=(T.TOPOLOGY.name,)),
    NodeSpec("inversion", "model",
             inputs=(T.TOPOLOGY.name, T.SEGMENT_FLOW.name, T.SEGMENT_RESISTANCE.name),
             outputs=(T.PATH_FLOW.name, T.ATTRIBUTION.name, T.PATHS.name, T.ENSEMBLE.name),
             adapter="cow_inversion.adapter:InversionAdapter", module="cow_inversion.node",
             preload=("cow_inversion.adapter",),
             description="DFS paths, sparse path-flow inversion (Eq 13-16), Appendix B",
             phases=(Phases.CONFIGURE, Phases.SOLVE), validate="cow_inversion.options:validate",
             configure_inputs=(T.TOPOLOGY.name,), enabled_by="inversion.enabled", final=True),
    NodeSpec("recorder", "tool",
             inputs=(),                       # records every /cow topic (raw), see cow_bag
             module="cow_bag.recorder", node_class="cow_bag.recorder:RecorderNode",
             preload=("cow_bag.mcap_io",),
             links=(T.COMMAND.name, T.AORTIC_PRESSURE.name, T.OUTLET_STATE.name,
                    T.OUTLET_PRESSURE.name),
             description="every /cow topic of the run to run.mcap", phases=(Phases.FLUSH,)),
)}

#: the model nodes, in the order a run starts and configures them
MODEL_NODES = tuple(n for n, s in NODES.items() if s.kind == "model")
#: the model nodes whose state carries from one outer iteration to the next (checkpoints)
STATEFUL = tuple(n for n in MODEL_NODES if NODES[n].stateful)
#: the nodes of a ``cow run`` (processes), in start order
RUN_NODES = (*MODEL_NODES, "recorder")
#: tool nodes started inside another process, by name
TOOLS = {"foxglove": "cow_bag.foxglove_bridge:FoxgloveBridge"}
#: topics the coordinator publishes
COORDINATOR_OUTPUTS = (T.COMMAND.name, T.STATUS.name)


def status_topics() -> dict:
    """Node → the spec of its status topic (heartbeats, acknowledgements), every node."""
    return {n: T.node_status(n) for n in NODES}


def contract_topics() -> dict:
    """Every topic of a run's contract by name: the data and command topics and each node's
    status topic."""
    return {**T.ALL_TOPICS, **{s.name: s for s in status_topics().values()}}


def spec(name: str) -> NodeSpec:
    return NODES[name]


def producer(topic: str) -> str | None:
    """The node that publishes ``topic`` ('coordinator' for its command and status, the node
    itself for a node status topic)."""
    if topic in COORDINATOR_OUTPUTS:
        return "coordinator"
    for s in NODES.values():
        if topic in s.outputs or topic == T.node_status_topic(s.name):
            return s.name
    return None


def consumers(topic: str) -> tuple:
    """The model nodes that read ``topic`` (the recorder, the coordinator and monitors read
    every topic)."""
    return tuple(s.name for s in NODES.values() if topic in s.inputs)


def runs(name: str, options: dict) -> bool:
    """Whether node ``name`` runs under the scenario ``options`` (its data mapping): a node
    ``enabled_by`` an option runs when that option is true."""
    by = NODES[name].enabled_by
    if by is None:
        return True
    cur = options
    for key in by.split("."):
        cur = cur[key]
    return bool(cur)


def run_nodes(options: dict, tools=True) -> list:
    """The nodes of a run under the scenario ``options``, in start order: every model node
    that runs, and (``tools``) the recorder."""
    return [n for n in RUN_NODES if (NODES[n].kind == "model" and runs(n, options))
            or (tools and NODES[n].kind == "tool")]
