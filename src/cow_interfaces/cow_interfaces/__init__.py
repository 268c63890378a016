"""cowsim contract shared by every node: topic names, array layouts, protocol version,
QoS profiles, message encode/decode and input checks (see docs/topics.md)."""

from cow_interfaces.errors import CowError, ContractError  # noqa: F401
from cow_interfaces.topics import PROTOCOL_VERSION  # noqa: F401
