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
    assert s.model_description() == ("complete, CAM on, 1D on (coupled network), closed-loop "
                                     "heart, inversion on")
    seg = s.replace(oned={"mode": "segments"})
    assert "1D on (per segment)," in seg.model_description()
    assert "1D off," in s.replace(oned={"enabled": False}).model_description()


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
    assert s.name == "baseline" and not s.cam.enabled and s.stenosis[0].segment == "RP1"
    assert s.stenosis[0].length_mm == 2.5 and s.data["stenosis"][0]["severity_pct"] == 50.0
    assert s.heart.mode == "model"                         # from the file
    with pytest.raises(ConfigError, match="must be true or false"):
        load_scenario("baseline", cam={"enabled": "no"})
    again = s.replace(**{"oned.enabled": False})
    assert not again.oned.enabled and not again.cam.enabled and s.oned.enabled


@pytest.mark.parametrize("override, problem", [
    ({"stenosis": [{"segment": "RICA", "severity": 70}]},
     r"unknown field 'stenosis\[0\].severity' \(did you mean 'stenosis\[0\].severity_pct'\? "
     r"valid: segment, severity_pct, length_mm\)"),
    ({"stenosis": [{"segment": "RICA", "severity_pct": "70%"}]},
     r"field 'stenosis\[0\].severity_pct' must be a number \(got '70%'\)"),
    ({"stenosis": [{"severity_pct": 70}]}, r"field 'stenosis\[0\].segment' is required"),
    ({"collaterals": {"grade": 7}}, r"field 'collaterals.grade' = 7 outside 0\.\.4"),
    ({"variant": [{"remove": "RP1", "x": 1}]}, "each edit is a mapping with one key"),
    ({"cam": {"territories": {"RMCA": {"G_qq": 1}}}}, "unknown parameter 'G_qq'"),
    ({"heart": {"parameters": {"valves": {"av": {"R": -1}}}}}, "heart"),
])
def test_overrides_are_validated_when_built_and_name_the_override(override, problem):
    """Issue 32.5: a bad override is refused by load_scenario and by replace — not later, at
    simulate — and the error names the override, not the shipped file."""
    for make in (lambda: load_scenario("baseline", **override),
                 lambda: load_scenario("baseline").replace(**override)):
        with pytest.raises(ConfigError, match=problem) as e:
            make()
        key = next(iter(override))
        assert str(e.value).startswith(f"override {key} (on baseline.yaml): "), str(e.value)


def test_a_misspelt_scenario_gets_suggestions():
    with pytest.raises(ConfigError, match=r"scenario 'baselin': not found \(did you mean "
                                          r"'baseline'.*shipped: .*fetal_pca"):
        load_scenario("baselin")
