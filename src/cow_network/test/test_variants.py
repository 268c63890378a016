import pytest

from cow_interfaces.errors import ConfigError
from cow_network.build import default_network_path
from cow_network.loader import load_network
from cow_network.variants import apply_variant


@pytest.fixture(scope="module")
def net():
    return load_network(default_network_path())


def test_remove_and_hypoplastic(net):
    fetal = apply_variant(net, [{"remove": "RP1"}, {"scale_radius": {"segment": "RPCoA",
                                                                      "factor": 1.4}}])
    assert not fetal.has_segment("RP1") and net.has_segment("RP1")       # copy, not in place
    assert fetal.segment("RPCoA").radius == pytest.approx(1.4 * net.segment("RPCoA").radius)
    hyp = apply_variant(net, [{"hypoplastic": "RA1"}])
    assert 2 * hyp.segment("RA1").radius < 0.8e-3
    assert apply_variant(net, [{"set_radius": {"segment": "ACoA", "radius_mm": 1.0}}]).segment(
        "ACoA").radius == pytest.approx(1e-3)


@pytest.mark.parametrize("edits, problem", [
    ([{"remove": "NOPE"}], "not in network"),
    ([{"remove": "RICA"}], "cannot remove inflow source"),
    ([{"remove": "RP2"}], "disconnected part"),
    ([{"explode": "RP1"}], "unknown edit"),
    ([{"scale_radius": {"segment": "RP1", "factor": -2}}], "factor must be"),
    ([{"hypoplastic": {"segment": "RA1", "radius_mm": 0.6}}], "radius_mm must be"),
    ("remove RP1", "must be a list"),
])
def test_bad_edits(net, edits, problem):
    with pytest.raises(ConfigError, match=problem):
        apply_variant(net, edits, "scenario.yaml: variant")


def test_unknown_fields_of_an_edit_are_named(net):
    with pytest.raises(ConfigError, match=r"variant\[0\]: scale_radius: unknown field 'typo' "
                                          r"\(valid: factor, segment\)"):
        apply_variant(net, [{"scale_radius": {"segment": "RPCoA", "factor": 1.4, "typo": 1}}])
