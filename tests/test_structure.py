"""The codebase's shape (issue 15): no import cycle between packages; one registry of nodes
that the launcher, the node shells, retest and the topic table of docs/topics.md agree with;
ROS 2 packaging conventions (setup.cfg script directories, entry points) and the launch file."""
import ast
import configparser
import os
import runpy

import pytest

from cowtest import ROOT

SRC = os.path.join(ROOT, "src")
PACKAGES = sorted(d for d in os.listdir(SRC) if os.path.isfile(os.path.join(SRC, d, "setup.py")))


def _imports(pkg):
    """Packages of this tree that the package's own code (not its tests) imports."""
    out = set()
    for dirpath, dirs, files in os.walk(os.path.join(SRC, pkg, pkg)):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for f in files:
            if not f.endswith(".py"):
                continue
            with open(os.path.join(dirpath, f), encoding="utf-8") as fh:
                tree = ast.parse(fh.read())
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    names = [node.module]
                out.update(n.split(".")[0] for n in names)
    return {p for p in out if p in PACKAGES and p != pkg}


def _cycle(graph):
    state = {}

    def visit(n, path):
        state[n] = "open"
        for m in sorted(graph[n]):
            if state.get(m) == "open":
                return path + [n, m]
            if m not in state:
                found = visit(m, path + [n])
                if found:
                    return found
        state[n] = "done"
        return None
    for n in sorted(graph):
        if n not in state:
            found = visit(n, [])
            if found:
                return found
    return None


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) is not None
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_between_packages():
    graph = {p: _imports(p) for p in PACKAGES}
    assert "cow_studies" in graph and "cowsim" in graph
    cyc = _cycle(graph)
    assert cyc is None, " -> ".join(cyc[cyc.index(cyc[-1]):])
    # the layers: the contract at the bottom, the API at the top
    assert graph["cow_interfaces"] == set()
    assert not any("cowsim" in deps for p, deps in graph.items() if p != "cowsim")
    assert "cow_studies" not in graph["cow_coordinator"] | graph["cow_bag"]


def test_registry_is_what_the_nodes_and_tools_use():
    from cow_bag.retest import node_io
    from cow_coordinator.launcher import NODE_MODULES, PRELOAD, process_name
    from cow_coordinator.run import expected_links
    from cow_interfaces import registry
    from cow_interfaces.adapter import Adapter

    for name in registry.MODEL_NODES:
        spec = registry.spec(name)
        assert issubclass(spec.adapter_class(), Adapter) and spec.adapter_class().name == name
        assert node_io(name) == (spec.inputs, spec.outputs)
        assert NODE_MODULES[name] == spec.module and PRELOAD[name] == spec.preload
        assert process_name(name) == f"cow_{name}"
        assert expected_links([name])[name] == list(spec.inputs)
    for topic in {t for s in registry.NODES.values() for t in s.inputs}:
        assert registry.producer(topic) in registry.NODES


def _topic_table():
    with open(os.path.join(ROOT, "docs", "topics.md"), encoding="utf-8") as f:
        text = f.read()
    rows = {}
    for line in text.split("## Topics")[1].split("##")[0].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and cells[0].startswith("/cow/") and "→" in cells[2]:
            rows[cells[0]] = cells[2]
    return rows


def test_topic_table_agrees_with_the_registry():
    from cow_interfaces import registry
    from cow_interfaces.topics import ALL_TOPICS

    rows = _topic_table()
    assert set(ALL_TOPICS) <= set(rows), set(ALL_TOPICS) - set(rows)
    for topic, cell in rows.items():
        if "{" in topic:
            continue                                    # the per-node status topics
        src, dst = (s.strip() for s in cell.split("→"))
        assert src == registry.producer(topic), topic
        for consumer in registry.consumers(topic):
            assert consumer in dst, (topic, consumer)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_each_package_builds_with_colcon_and_ros2_run_finds_its_executables(pkg):
    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(SRC, pkg, "setup.cfg"))
    assert cfg["develop"]["script_dir"] == f"$base/lib/{pkg}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{pkg}"
    for f in ("package.xml", f"resource/{pkg}"):
        assert os.path.exists(os.path.join(SRC, pkg, f)), f
    with open(os.path.join(SRC, pkg, "package.xml")) as f:
        xml = f.read()
    assert f"<name>{pkg}</name>" in xml and "<build_type>ament_python</build_type>" in xml


def test_model_node_executables_and_the_launch_file():
    from importlib.metadata import entry_points

    from cow_interfaces import registry

    scripts = {e.name: e.value for e in entry_points(group="console_scripts")}
    for name in registry.MODEL_NODES:
        assert scripts[f"{name}_node"] == f"{registry.spec(name).module}:main"
    assert scripts["coordinator"] == "cow_coordinator.cli:coordinator_main"
    launch = runpy.run_path(os.path.join(ROOT, "ros2_ws", "launch", "cowsim.launch.py"))
    nodes = launch["node_actions"]("baseline", "/tmp/out", 17)
    assert [n["executable"] for n in nodes] == [f"{m}_node" for m in registry.MODEL_NODES] \
        + ["coordinator"]
    assert {n["package"] for n in nodes[:-1]} == {f"cow_{m}" for m in registry.MODEL_NODES}
    assert nodes[-1]["arguments"] == ["baseline", "--out", "/tmp/out"]
    assert all(n["env"]["ROS_DOMAIN_ID"] == "17" for n in nodes)
    assert callable(launch["generate_launch_description"])


def test_every_cow_command_is_documented():
    from cow_coordinator.cli import parser

    with open(os.path.join(ROOT, "docs", "cli.md"), encoding="utf-8") as f:
        doc = f.read()
    sub = next(a for a in parser()._actions if a.dest == "cmd")
    for name in sub.choices:
        assert f"`cow {name}" in doc, name
    with open(os.path.join(ROOT, "src", "cow_coordinator", "cow_coordinator", "cli.py")) as f:
        assert "docs/cli.md" in f.read()


def test_test_modules_have_unique_basenames():
    """pytest imports test modules by basename (rootdir imports, no packages): two files of one
    name in different test folders make the second an 'import file mismatch' error."""
    import collections

    names = collections.Counter()
    for base in ("src", "tests"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, base)):
            if ".venv" in dirpath or "__pycache__" in dirpath:
                continue
            names.update(f for f in files if f.startswith("test_") and f.endswith(".py"))
    assert [n for n, c in names.items() if c > 1] == []
