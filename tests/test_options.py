"""Each model owns its options (issue 31): a default is written once, in its package's options
dataclass — no model reads an option with a fallback of its own — and the registry's node
specifications match what the nodes answer."""
import ast
import glob
import os

import pytest

from cowtest import ROOT
from cow_coordinator.scenario import Scenario
from cow_interfaces import registry
from cow_interfaces.adapter import param
from cow_interfaces.errors import ContractError
from cow_interfaces.options import fields_of

#: (file, key) pairs whose .get(key, default) is not a scenario option's
NOT_OPTIONS = {
    ("src/cow_coordinator/cow_coordinator/run.py", "heart"),        # the nodes' timing
    ("src/cow_coordinator/cow_coordinator/run.py", "cam"),
    ("src/cow_coordinator/cow_coordinator/run.py", "inversion"),
    ("src/cow_network/cow_network/loader.py", "description"),       # the network file's
    ("src/cow_studies/cow_studies/cohort/engine.py", "workers"),    # Dask's scheduler info
    ("src/cow_studies/cow_studies/cohort/spec.py", "seed"),         # the cohort spec's
    ("src/cow_studies/cow_studies/sensitivity.py", "seed"),         # the sensitivity spec's
}


def _option_names(cls, out=None):
    out = set() if out is None else out
    for f in fields_of(cls):
        out.add(f.name)
        sub = f.metadata.get("cls") or f.metadata.get("item")
        if sub is not None:
            _option_names(sub, out)
    return out


def test_no_model_reads_an_option_with_a_fallback_of_its_own():
    """``params.get("gamma", 0.5)`` or ``getattr(opts, "gamma", 0.5)`` anywhere in the
    packages restates a default of the options dataclasses (and may disagree with it: the heart
    mode once defaulted to 'prescribed' in one place and 'model' in another)."""
    names = _option_names(Scenario)
    found = []
    for path in sorted(glob.glob(os.path.join(ROOT, "src", "cow*", "cow*", "**", "*.py"),
                                 recursive=True)):
        rel = os.path.relpath(path, ROOT)
        if "/test/" in rel or rel.endswith("/options.py"):
            continue
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read())
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call) or len(node.args) < 2:
                continue
            fn = node.func
            if isinstance(fn, ast.Attribute) and fn.attr == "get" and len(node.args) == 2:
                key = node.args[0]
            elif isinstance(fn, ast.Name) and fn.id == "getattr" and len(node.args) == 3:
                key = node.args[1]
            else:
                continue
            if isinstance(key, ast.Constant) and key.value in names \
                    and (rel, key.value) not in NOT_OPTIONS:
                found.append(f"{rel}:{node.lineno} reads {key.value!r} with a fallback")
    assert not found, "\n".join(found)


def test_every_model_node_answers_the_phases_the_registry_names():
    for name in registry.MODEL_NODES:
        spec = registry.spec(name)
        adapter = spec.adapter_class()
        answered = sorted(a[3:] for a in dir(adapter) if a.startswith("on_"))
        assert answered == sorted(spec.phases), name
        assert spec.phases[0] == registry.Phases.CONFIGURE


def test_the_registry_orders_and_marks_the_nodes():
    assert registry.MODEL_NODES == ("heart", "network", "cam", "inversion")
    assert registry.STATEFUL == ("heart", "network")
    assert registry.run_nodes({"inversion": {"enabled": False}}) == [
        "heart", "network", "cam", "recorder"]
    for name in registry.MODEL_NODES:
        hook = registry.spec(name).validate
        assert hook and callable(registry.load(hook)), name


def test_a_run_level_parameter_has_no_default_in_a_node():
    with pytest.raises(ContractError, match="network: command 'configure' lacks its "
                                            "parameter 'samples'"):
        param({}, "samples", "network", "configure")
    from cow_network.adapter import NetworkAdapter
    with pytest.raises(ContractError, match="lacks its parameter 'samples'"):
        NetworkAdapter().on_configure({"network": "default"}, {})
