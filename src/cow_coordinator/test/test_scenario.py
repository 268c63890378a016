"""Scenario options: one definition, documented defaults that are the real ones, strict
validation, overrides."""
import os

import pytest
import yaml

from cow_coordinator.scenario import (Scenario, apply_overrides, build, defaults_yaml,
                                      load_scenario)
from cow_interfaces.errors import ConfigError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))))


def _doc_block():
    with open(os.path.join(ROOT, "docs", "scenarios.md"), encoding="utf-8") as f:
        text = f.read()
    block = text.split("<!-- defaults:begin -->")[1].split("<!-- defaults:end -->")[0]
    return block.strip().removeprefix("```yaml").removesuffix("```").lstrip("\n")


def test_documented_defaults_are_generated_from_the_definitions():
    assert _doc_block() == defaults_yaml()


def test_documented_block_loads_as_the_default_scenario():
    doc = yaml.safe_load(_doc_block())
    assert build(doc, "<docs>").data == Scenario().data
    assert build({}, "<empty>").data == Scenario().data


def test_the_default_is_the_full_model():
    s = build({}, "<empty>")
    assert s.heart.mode == "model" and s.cam.enabled and s.oned.enabled and s.inversion.enabled
    assert s.model_description() == ("complete, CAM on, 1D on, closed-loop heart, "
                                     "inversion on")


def test_unknown_removed_and_bad_fields_are_one_line_errors():
    with pytest.raises(ConfigError, match="unknown field 'cam.enabeld'"):
        build({"cam": {"enabeld": False}}, "x.yaml")
    with pytest.raises(ConfigError, match="'oned.max_cycles' was removed"):
        build({"oned": {"max_cycles": 3}}, "x.yaml")
    with pytest.raises(ConfigError, match=r"'oned.gamma' = 2 outside"):
        build({"oned": {"gamma": 2}}, "x.yaml")
    with pytest.raises(ConfigError, match="'oned.reference' must be one of initial, network"):
        build({"oned": {"reference": "zero"}}, "x.yaml")
    with pytest.raises(ConfigError, match="'heart.mode' must be one of"):
        build({"heart": {"mode": "pump"}}, "x.yaml")
    with pytest.raises(ConfigError, match="'inversion.ensemble.eta' must be"):
        build({"inversion": {"ensemble": {"eta": [0.2, 0.1]}}}, "x.yaml")
    with pytest.raises(ConfigError, match="x.yaml: field 'network': file 'nope.json' not"):
        build({"network": "nope.json"}, "x.yaml")


def test_overrides_merge_sections_and_replace_values():
    doc = {"cam": {"enabled": True, "tolerance_mmHg": 1e-3}, "variant": [{"remove": "RP1"}]}
    out = apply_overrides(doc, {"cam": {"enabled": False}, "variant": [],
                                "oned.gamma": 0.3, "outer__max_iterations": 5})
    assert out == {"cam": {"enabled": False, "tolerance_mmHg": 1e-3}, "variant": [],
                   "oned": {"gamma": 0.3}, "outer": {"max_iterations": 5}}
    assert doc["cam"]["enabled"] is True                  # the input is not changed


def test_load_scenario_with_overrides_is_validated():
    s = load_scenario("baseline", cam={"enabled": False}, stenosis=[
        {"segment": "RP1", "severity_pct": 50, "length_mm": 2.5}])
    assert s.name == "baseline" and not s.cam.enabled and s.stenosis[0]["segment"] == "RP1"
    assert s.heart.mode == "model"                         # from the file
    with pytest.raises(ConfigError, match="must be true or false"):
        load_scenario("baseline", cam={"enabled": "no"})
    again = s.replace(**{"oned.enabled": False})
    assert not again.oned.enabled and not again.cam.enabled and s.oned.enabled
