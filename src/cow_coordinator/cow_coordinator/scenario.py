"""Scenario files (ros2_ws/config/scenarios/*.yaml; docs/scenarios.md) as typed, validated,
frozen objects.

A scenario composes the sections that the model packages own (cow_interfaces.options): the
anatomy (cow_network.options.AnatomyOptions: network, variant, stenosis, collaterals, at the
top level of the file), ``oned`` (cow_network), ``heart`` (cow_heart), ``cam`` (cow_cam),
``inversion`` (cow_inversion); the coordinator owns only its own — the outer loop, the
transport's watchdogs, the comparison's condition and the exchange rate. Each default is
written once, in the dataclass of its section; the parser, the validation, the documented
default block of docs/scenarios.md (:func:`defaults_yaml`, tested against the page), the
Python API (``cowsim.load_scenario``) and the nodes' configure commands all derive from them.

Parsing is strict: unknown keys (with the valid ones and a close match), wrong types and
out-of-range values are one-line errors naming the file — or the override, for one given in
Python — and the field. YAML is read with ``yaml.safe_load`` only. Relative input paths (the
network, a prescribed waveform) are relative to the scenario file."""
from __future__ import annotations

import copy
import dataclasses
import difflib
import os
from dataclasses import dataclass, field

from cow_cam.options import CamOptions
from cow_heart.options import HeartOptions
from cow_interfaces.errors import ConfigError
from cow_interfaces.options import build as build_section
from cow_interfaces.options import defaults_lines, option, section, to_dict
from cow_interfaces.options import resolve_paths as _resolve_paths
from cow_inversion.options import InversionOptions
from cow_network.options import AnatomyOptions, OneDOptions

CONDITIONS = ("complete", "fetal_PCA", "hypoplastic_A1")


@dataclass(frozen=True)
class OuterOptions:
    max_iterations: int = option(30, "outer (heart → CAM → network → 1D) iterations at most",
                                 lo=1, hi=100000, kind=int)
    heart_tolerance: float = option(1e-3, "closed loop: relative change of P_ao(t) between "
                                    "exchanges", lo=1e-12, hi=1.0, kind=float)


@dataclass(frozen=True)
class Timeouts:
    startup_s: float = option(30.0, "every node up and linked within", lo=0.1, hi=3600.0,
                              kind=float, unit="s")
    phase_s: float = option(300.0, "one request answered within", lo=0.1, hi=86400.0,
                            kind=float, unit="s")
    heartbeat_s: float = option(3.0, "a node silent this long is declared dead", lo=0.1,
                                hi=600.0, kind=float, unit="s")


def oned_label(mode) -> str:
    """How a run's 1D part reads in its one-line description: its coupling (``oned.mode``) or
    off (None)."""
    if mode is None:
        return "off"
    return {"network": "on (coupled network)", "segments": "on (per segment)"}.get(mode,
                                                                                 f"on ({mode})")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``name`` and ``path`` (the file it came from, or the name given
    to an in-memory one) are not options; every other field is (docs/scenarios.md)."""

    name: str = field(default="scenario", metadata={"skip": True})
    path: str = field(default="<memory>", metadata={"skip": True})
    description: str = option("", "free text", kind=str)
    anatomy: AnatomyOptions = section(AnatomyOptions, "the anatomy", flatten=True)
    condition: str = option("complete", "complete | fetal_PCA | hypoplastic_A1 (the "
                            "Zarrinkoob 2015 column compared)", choices=CONDITIONS)
    ipsilateral: str = option("R", "side of the variant for the comparison rows",
                              choices=("R", "L"))
    samples_per_cycle: int = option(100, "exchange samples per cardiac cycle", lo=8, hi=20000,
                                    kind=int)
    heart: HeartOptions = section(HeartOptions, "0D heart–pulmonary circulation")
    cam: CamOptions = section(CamOptions, "cerebral autoregulation")
    oned: OneDOptions = section(OneDOptions, "1D segments")
    outer: OuterOptions = section(OuterOptions, "the Fig. 2 outer loop")
    inversion: InversionOptions = section(InversionOptions, "path-flow inversion")
    timeouts: Timeouts = section(Timeouts, "ROS 2 transport watchdogs")

    # ---- views ---------------------------------------------------------------------------
    @property
    def data(self) -> dict:
        """The options as one nested mapping (what the run sends its nodes and saves in
        checkpoints and derived scenario files)."""
        return to_dict(self)

    def __getitem__(self, key):
        return self.data[key]

    @property
    def network(self):
        """'default', a network file, or (Python) a network document."""
        return self.anatomy.network

    @property
    def network_path(self) -> str:
        return self.anatomy.network

    @property
    def variant(self) -> list:
        return self.anatomy.variant

    @property
    def stenosis(self) -> tuple:
        """The stenoses (cow_network.options.StenosisOptions)."""
        return self.anatomy.stenosis

    @property
    def collaterals(self):
        """The collaterals (cow_network.options.CollateralOptions) or None."""
        return self.anatomy.collaterals

    def is_baseline_anatomy(self) -> bool:
        return not self.variant and not self.stenosis

    def model_description(self, inflow: dict | None = None) -> str:
        """Which model runs, in words (the first line of `cow run`); ``inflow``: source label →
        its inflow kind (heart, flow, pressure; cow_network.inlets), when known."""
        heart = ("closed-loop heart" if self.heart.mode == "model" else
                 "prescribed aortic pressure")
        own = {k: v for k, v in (inflow or {}).items() if v != "heart"}
        if own:
            at = ", ".join(f"{k} ({v})" for k, v in own.items())
            heart = (f"{heart}, prescribed inflow at {at}" if len(own) < len(inflow) else
                     f"prescribed inflow at every source: {at} ({heart} not coupled)")
        return (f"{self.condition}, CAM {'on' if self.cam.enabled else 'off'}, 1D "
                f"{oned_label(self.oned.mode if self.oned.enabled else None)}, {heart}, "
                f"inversion {'on' if self.inversion.enabled else 'off'}")

    def replace(self, **overrides) -> "Scenario":
        """A validated copy with ``overrides`` (see :func:`apply_overrides`); an error in them
        names the override, not the file."""
        return with_overrides(self.data, overrides, self.path, self.name, resolve=False)


# ---------------------------------------------------------------------------- building
def build(doc, path: str, name: str | None = None, resolve_paths=True,
          where=None) -> Scenario:
    """A Scenario from a parsed document; ``path`` anchors its relative input paths and names
    it in errors (or ``where``, for overrides given in Python)."""
    where = where or path
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: top level must be a mapping")
    doc = dict(doc)
    given_name = doc.pop("name", None)
    name = given_name or name or os.path.splitext(os.path.basename(path))[0]
    if not isinstance(name, str):
        raise ConfigError(f"{where}: field 'name' must be a string")
    scen = build_section(Scenario, where, doc)
    if resolve_paths:
        scen = _resolve_paths(scen, where, os.path.dirname(os.path.abspath(path)))
    return dataclasses.replace(scen, name=name, path=path)


def parse_scenario(doc, path: str) -> Scenario:
    """A scenario from its parsed YAML document (see :func:`build`)."""
    return build(doc, path)


def override_where(path, overrides) -> str:
    """How an error in Python overrides names them: 'override stenosis (on baseline.yaml)'."""
    keys = ", ".join(sorted(overrides))
    return f"override {keys} (on {os.path.basename(path)})"


def with_overrides(doc, overrides, path, name=None, resolve=True) -> Scenario:
    """The scenario of document ``doc`` (from ``path``) with ``overrides`` applied, validated;
    an error the overrides cause names them (:func:`override_where`)."""
    if doc is not None and not isinstance(doc, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    merged = apply_overrides(doc or {}, overrides, path)
    return build(merged, path, name, resolve, where=override_where(path, overrides))


def apply_overrides(doc: dict, overrides: dict, where="overrides") -> dict:
    """``doc`` with ``overrides``: a mapping value merges into the section of that name
    (``cam={"enabled": False}`` changes only cam.enabled), any other value replaces; a dotted
    key (``**{"cam.enabled": False}``) or a double underscore (``cam__enabled=False``) names a
    nested option. A dataclass section (``oned=OneDOptions(...)``) replaces the section."""
    out = copy.deepcopy(doc)
    for key, val in overrides.items():
        if dataclasses.is_dataclass(val) and not isinstance(val, type):
            val = to_dict(val)
        parts = key.replace("__", ".").split(".")
        cur = out
        for p in parts[:-1]:
            nxt = cur.get(p)
            if not isinstance(nxt, dict):
                nxt = {}
                cur[p] = nxt
            cur = nxt
        last = parts[-1]
        if isinstance(val, dict) and isinstance(cur.get(last), dict) and last != "territories":
            merged = copy.deepcopy(cur[last])
            merged.update(copy.deepcopy(val))
            cur[last] = merged
        else:
            cur[last] = copy.deepcopy(val)
    return out


# ---------------------------------------------------------------------------- finding files
def workspace_dirs():
    """Where scenario names are looked up (first match wins)."""
    dirs = []
    env = os.environ.get("COWSIM_WORKSPACE")
    if env:
        dirs.append(os.path.join(env, "config", "scenarios"))
    cur = os.path.abspath(os.getcwd())
    while True:
        dirs.append(os.path.join(cur, "ros2_ws", "config", "scenarios"))
        parent = os.path.dirname(cur)
        if parent == cur:
            break
        cur = parent
    here = os.path.dirname(os.path.abspath(__file__))
    dirs.append(os.path.abspath(os.path.join(here, "..", "..", "..", "ros2_ws", "config",
                                             "scenarios")))
    return dirs


def scenario_names() -> list:
    """The names of the scenarios the workspace directories hold (sorted, first match of a
    name wins)."""
    names = set()
    for d in workspace_dirs():
        if os.path.isdir(d):
            names.update(os.path.splitext(f)[0] for f in os.listdir(d)
                         if f.endswith((".yaml", ".yml")))
    return sorted(names)


def find_scenario(name_or_path: str) -> str:
    if not isinstance(name_or_path, str) or not name_or_path:
        raise ConfigError("scenario: a name or a path is required")
    if os.path.isfile(name_or_path):
        return name_or_path
    if os.sep in name_or_path or name_or_path.endswith((".yaml", ".yml")):
        raise ConfigError(f"{name_or_path}: scenario file not found (looked for "
                          f"{os.path.abspath(name_or_path)})")
    for d in workspace_dirs():
        for ext in (".yaml", ".yml"):
            p = os.path.join(d, name_or_path + ext)
            if os.path.isfile(p):
                return p
    names = scenario_names()
    close = difflib.get_close_matches(name_or_path, names, n=3)
    hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
    raise ConfigError(f"scenario '{name_or_path}': not found ({hint}shipped: "
                      f"{', '.join(names) or 'none'}; looked in {workspace_dirs()[0]} and the "
                      f"ros2_ws/config/scenarios of this tree)")


def read_document(path: str):
    """A YAML file parsed with ``yaml.safe_load``; a syntax error is one line naming the file,
    the line, what the parser expected and the line itself."""
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(yaml_error(path, exc, text)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None


def yaml_error(path, exc, text) -> str:
    """'<path>: invalid YAML at line 3: expected ',' or ']', but got '<stream end>' (while
    parsing a flow sequence started at line 2): "  x: [1, 2"'."""
    mark = getattr(exc, "problem_mark", None)
    if mark is None:
        return f"{path}: invalid YAML ({' '.join(str(exc).split())})"
    lines = text.splitlines()
    shown = mark.line if mark.line < len(lines) else len(lines) - 1
    problem = " ".join(str(getattr(exc, "problem", "") or "").split())
    ctx, ctx_mark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    where = (f" ({ctx} at line {ctx_mark.line + 1})" if ctx and ctx_mark is not None else
             f" ({ctx})" if ctx else "")
    line = lines[shown] if shown >= 0 else ""
    hint = ("; check its indentation against the lines above (a key indented deeper than its "
            "siblings)" if "mapping values are not allowed" in problem else "")
    return (f"{path}: invalid YAML at line {mark.line + 1}: {problem}{where}; line "
            f"{shown + 1}: {line.rstrip()!r}{hint}")


def load_scenario(name_or_path, **overrides) -> Scenario:
    """A scenario by name (ros2_ws/config/scenarios) or path, with ``overrides`` applied
    (:func:`apply_overrides`) and validated here — an error in the file names the file, one in
    the overrides names them. A Scenario given is returned (with the overrides applied)."""
    if isinstance(name_or_path, Scenario):
        return name_or_path.replace(**overrides) if overrides else name_or_path
    path = find_scenario(name_or_path)
    doc = read_document(path)
    base = build(doc, path)              # the file itself is valid, or its error names it
    if not overrides:
        return base
    return with_overrides(doc, overrides, path)


# ---------------------------------------------------------------------------- documentation
COLUMN = 36     # where the comments of the default block start


def defaults_yaml() -> str:
    """The documented default block of docs/scenarios.md: every option with its default, its
    unit and its one-line documentation, generated from the sections' definitions."""
    return "\n".join(defaults_lines(Scenario, 0, COLUMN)) + "\n"


def write_docs(path: str):
    """Replace the default block of docs/scenarios.md (between its markers) with
    :func:`defaults_yaml`: ``python -m cow_coordinator.scenario docs/scenarios.md``."""
    begin, end = "<!-- defaults:begin -->", "<!-- defaults:end -->"
    with open(path, encoding="utf-8") as f:
        text = f.read()
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"{head}{begin}\n```yaml\n{defaults_yaml()}```\n{end}{tail}")


if __name__ == "__main__":
    import sys

    write_docs(sys.argv[1] if len(sys.argv) > 1 else "docs/scenarios.md")
