"""A node's input cache (node_base): inputs that arrived before the node was configured are
checked again once it is, so a bad early message cannot sit in the cache and mask its later
copies as duplicates."""
from collections import OrderedDict
from types import SimpleNamespace

from cow_interfaces.errors import ContractError
from cow_interfaces.node_base import CowNode


class FakeNode:
    def __init__(self):
        self.samples = None
        self.reported = []
        self._cache = {"/cow/heart/aortic_pressure": OrderedDict()}

    def validate_input(self, topic, msg):          # like the network node's check
        if self.samples and msg.shape != (self.samples,):
            raise ContractError(f"topic {topic}: {msg.shape[0]} samples, run uses "
                                f"{self.samples}")

    def report_error(self, message, request_id=None):
        self.reported.append(message)


def test_configure_drops_cached_inputs_that_do_not_fit():
    node = FakeNode()
    cache = node._cache["/cow/heart/aortic_pressure"]
    cache[900001] = SimpleNamespace(shape=(3,))       # arrived before configure: accepted
    cache[7] = SimpleNamespace(shape=(100,))
    node.samples = 100                                 # configure
    CowNode._revalidate_inputs(node)
    assert list(cache) == [7]
    assert node.reported == ["topic /cow/heart/aortic_pressure: 3 samples, run uses 100"]
