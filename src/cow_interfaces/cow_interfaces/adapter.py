"""A node's physics as a pure function of its inputs (no rclpy): the adapter.

A command of the coordinator — a phase, its parameters and the request ids of its inputs — is
answered by :meth:`Adapter.handle` with the node's outputs by topic name and an
acknowledgement (``info``). The same adapter object sits behind both transports:

* the generic ROS 2 node shell (:class:`cow_interfaces.node_base.AdapterNode`) decodes the
  inputs from their topics, calls the adapter and publishes its outputs stamped with the
  command's request id;
* the in-process transport (:mod:`cow_coordinator.transport`) calls it directly, with inputs
  built by the same encoders (:func:`cow_interfaces.arrays.encode`, JSON round trip), so both
  transports hand the adapter the same numbers bit for bit.

An adapter implements ``on_<phase>(params, inputs) -> Reply`` for each phase it answers, where
``params`` is the command's parameter mapping and ``inputs`` maps topic → decoded message
(:class:`cow_interfaces.arrays.ArrayMessage` or a JSON dict) for every input the command
names. Units are those of the topics (docs/topics.md)."""
from __future__ import annotations

from dataclasses import dataclass, field

from cow_interfaces.errors import ContractError, CowError


@dataclass
class Output:
    topic: str
    value: object                  # array-like (array topic) or dict (JSON topic)
    period: float | None = None    # cardiac period of a time axis, s


@dataclass
class Reply:
    """What a command produced: the output messages and the acknowledgement's ``info``."""

    info: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)

    def add(self, topic: str, value, period=None) -> "Reply":
        self.outputs.append(Output(topic, value, period))
        return self


class Adapter:
    #: the node name (cow_interfaces.registry)
    name = ""

    def handle(self, phase: str, params: dict, inputs: dict) -> Reply:
        handler = getattr(self, f"on_{phase}", None) if isinstance(phase, str) else None
        if handler is None:
            raise ContractError(f"node {self.name}: unknown phase {phase!r}")
        if not isinstance(params, dict):
            raise ContractError("topic /cow/coordinator/command: 'params' must be a mapping")
        return handler(params, inputs)

    def validate_input(self, topic: str, message) -> None:
        """Check an input against the configured model (raise ContractError); the contract
        checks (units, shapes of field axes, signs) are done before."""

    def state(self) -> dict:
        """The model state that carries from one outer iteration to the next (checkpoints)."""
        return {}

    def restore(self, state: dict) -> None:
        """Put back what :meth:`state` returned."""

    def warm_up(self) -> None:
        """One-time costs (heavy imports, loading compiled kernels), paid while the node
        already serves (the ROS shell runs it on a background thread)."""

    def close(self) -> None:
        """Release resources (worker pools) once, at shutdown."""


def failure_text(node: str, phase, exc: BaseException) -> str:
    """The one-line error a node reports when a command fails (both transports)."""
    if isinstance(exc, CowError):
        return str(exc)
    return (f"node {node}: internal error in {phase!r}: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())}")


def param(params: dict, key: str, node: str, phase: str):
    """The run-level parameter ``key`` of a command (the exchange's samples per cycle, the
    condition, …), which the coordinator always sends: a ContractError names it when it is
    missing — a node has no default of its own for it."""
    if key not in params:
        raise ContractError(f"{node}: command {phase!r} lacks its parameter {key!r}")
    return params[key]


def need(inputs: dict, topic: str, node: str, what: str):
    """The input message ``topic`` of a command, or a ContractError naming what needs it."""
    msg = inputs.get(topic)
    if msg is None:
        raise ContractError(f"{node}: {what} needs the {topic} message it refers to")
    return msg
