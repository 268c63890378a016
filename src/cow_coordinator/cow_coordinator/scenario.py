"""Scenario files (ros2_ws/config/scenarios/*.yaml; docs/scenarios.md).

A scenario names the network, its anatomical edits and stenoses, and the options of every node.
Parsing is strict: unknown keys, wrong types and out-of-range values are one-line errors naming
the file and the field. YAML is read with ``yaml.safe_load`` only."""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field

from cow_interfaces.errors import ConfigError

CONDITIONS = ("complete", "fetal_PCA", "hypoplastic_A1")

DEFAULTS = {
    "description": "",
    "network": "default",
    "condition": "complete",
    "ipsilateral": "R",
    "variant": [],
    "stenosis": [],
    "samples_per_cycle": 100,
    "heart": {"mode": "prescribed", "period_s": 1.0, "waveform": None, "mean_mmHg": None},
    "cam": {"enabled": True, "tolerance_mmHg": 1e-4, "max_iterations": 100,
            "trust_region": 0.2, "territories": {}, "baseline": "auto"},
    "oned": {"enabled": False, "gamma": 0.5, "tolerance": 0.01, "max_cycles": 20,
             "dx_max_mm": 1.0, "min_cells": 10, "cfl": 0.9, "tube_law": "paper"},
    "outer": {"max_iterations": 30, "heart_tolerance": 1e-3},
    "inversion": {"enabled": True, "lambda1": 1.0, "lambda2": 1.0, "delta": 1e-3,
                  "sigma": 1e-3, "solver": "CLARABEL", "flow_threshold": 1e-6,
                  "max_paths": 200000,
                  "ensemble": {"members": 0, "eta": [0.05, 0.10], "seed": 2025, "workers": 2,
                               "delta_range": [0.01, 100.0], "sigma_range": [0.01, 100.0]}},
    "timeouts": {"startup_s": 30.0, "phase_s": 300.0, "heartbeat_s": 3.0},
}

# keys of the heart section used by the closed-loop model are validated by cow_heart itself
OPEN_SECTIONS = {"heart", "cam.territories"}

NUMBER_RANGES = {
    "samples_per_cycle": (8, 20000, int),
    "heart.period_s": (0.2, 3.0, float),
    "heart.mean_mmHg": (10.0, 300.0, float),
    "cam.tolerance_mmHg": (1e-12, 10.0, float),
    "cam.max_iterations": (1, 100000, int),
    "cam.trust_region": (1e-3, 10.0, float),
    "oned.gamma": (1e-6, 1.0, float),
    "oned.tolerance": (1e-15, 1.0, float),
    "oned.max_cycles": (1, 10000, int),
    "oned.dx_max_mm": (0.01, 10.0, float),
    "oned.min_cells": (2, 10000, int),
    "oned.cfl": (0.01, 1.0, float),
    "outer.max_iterations": (1, 100000, int),
    "outer.heart_tolerance": (1e-12, 1.0, float),
    "inversion.lambda1": (0.0, 1e6, float),
    "inversion.lambda2": (0.0, 1e6, float),
    "inversion.delta": (0.0, 1e6, float),
    "inversion.sigma": (0.0, 1e6, float),
    "inversion.flow_threshold": (0.0, 1e3, float),
    "inversion.max_paths": (1, 10 ** 8, int),
    "inversion.ensemble.members": (0, 10 ** 6, int),
    "inversion.ensemble.seed": (0, 2 ** 32 - 1, int),
    "inversion.ensemble.workers": (1, 256, int),
    "timeouts.startup_s": (0.1, 3600.0, float),
    "timeouts.phase_s": (0.1, 86400.0, float),
    "timeouts.heartbeat_s": (0.1, 600.0, float),
}
CHOICES = {"condition": CONDITIONS, "ipsilateral": ("R", "L"),
           "heart.mode": ("prescribed", "model"),
           "oned.tube_law": ("paper", "sqrt"),
           "inversion.solver": ("CLARABEL", "OSQP", "SCS")}
BOOLEANS = ("cam.enabled", "oned.enabled", "inversion.enabled")


@dataclass
class Scenario:
    name: str
    path: str
    data: dict = field(default_factory=dict)

    def __getitem__(self, key):
        return self.data[key]

    @property
    def network_path(self) -> str:
        return self.data["network"]

    def is_baseline_anatomy(self) -> bool:
        return not self.data["variant"] and not self.data["stenosis"]

    def copy(self, **changes) -> "Scenario":
        d = copy.deepcopy(self.data)
        d.update(changes)
        return Scenario(self.name, self.path, d)


def _merge(where, defaults, given, prefix=""):
    if not isinstance(given, dict):
        raise ConfigError(f"{where}: '{prefix.rstrip('.') or 'top level'}' must be a mapping")
    out = copy.deepcopy(defaults)
    for key, val in given.items():
        full = prefix + str(key)
        if key not in defaults:
            if prefix.rstrip(".") in OPEN_SECTIONS:
                out[key] = val
                continue
            raise ConfigError(f"{where}: unknown field '{full}' (known: "
                              f"{', '.join(sorted(defaults))})")
        if isinstance(defaults[key], dict):
            out[key] = _merge(where, defaults[key], val if val is not None else {}, full + ".")
        else:
            out[key] = val
    return out


def _get(d, dotted):
    for part in dotted.split("."):
        d = d[part]
    return d


def _set(d, dotted, value):
    parts = dotted.split(".")
    for part in parts[:-1]:
        d = d[part]
    d[parts[-1]] = value


def validate(where: str, data: dict) -> dict:
    for key, (lo, hi, kind) in NUMBER_RANGES.items():
        val = _get(data, key)
        if val is None and key == "heart.mean_mmHg":
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise ConfigError(f"{where}: field '{key}' must be a number (got {val!r})")
        if kind is int and float(val) != int(val):
            raise ConfigError(f"{where}: field '{key}' must be an integer (got {val!r})")
        if not lo <= val <= hi:
            raise ConfigError(f"{where}: field '{key}' = {val} outside {lo:g}..{hi:g}")
        _set(data, key, kind(val))
    for key, choices in CHOICES.items():
        val = _get(data, key)
        if val not in choices:
            raise ConfigError(f"{where}: field '{key}' must be one of {', '.join(choices)} "
                              f"(got {val!r})")
    for key in BOOLEANS:
        if not isinstance(_get(data, key), bool):
            raise ConfigError(f"{where}: field '{key}' must be true or false")
    for key in ("variant", "stenosis"):
        if not isinstance(data[key], list):
            raise ConfigError(f"{where}: field '{key}' must be a list")
    eta = data["inversion"]["ensemble"]["eta"]
    if (not isinstance(eta, list) or len(eta) != 2 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in eta)
            or not 0 <= eta[0] <= eta[1] <= 1):
        raise ConfigError(f"{where}: field 'inversion.ensemble.eta' must be [lo, hi] with "
                          f"0 <= lo <= hi <= 1")
    for key in ("delta_range", "sigma_range"):
        r = data["inversion"]["ensemble"][key]
        if (not isinstance(r, list) or len(r) != 2 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
                or not 0 < r[0] <= r[1]):
            raise ConfigError(f"{where}: field 'inversion.ensemble.{key}' must be [lo, hi] "
                              f"with 0 < lo <= hi")
    base = data["cam"]["baseline"]
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{where}: field 'cam.baseline' must be 'auto' or a run directory")
    if not isinstance(data["network"], str) or not data["network"]:
        raise ConfigError(f"{where}: field 'network' must be 'default' or a file path")
    if not isinstance(data["cam"]["territories"], dict):
        raise ConfigError(f"{where}: field 'cam.territories' must be a mapping")
    return data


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


def find_scenario(name_or_path: str) -> str:
    if not isinstance(name_or_path, str) or not name_or_path:
        raise ConfigError("scenario: a name or a path is required")
    if os.path.isfile(name_or_path):
        return name_or_path
    if os.sep in name_or_path or name_or_path.endswith((".yaml", ".yml")):
        raise ConfigError(f"{name_or_path}: scenario file not found")
    for d in workspace_dirs():
        for ext in (".yaml", ".yml"):
            p = os.path.join(d, name_or_path + ext)
            if os.path.isfile(p):
                return p
    raise ConfigError(f"scenario '{name_or_path}': not found (looked in "
                      f"{workspace_dirs()[0]} and the ros2_ws/config/scenarios of this tree)")


def load_scenario(name_or_path: str) -> Scenario:
    import yaml

    path = find_scenario(name_or_path)
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise ConfigError(f"{path}: invalid YAML" + (f" at line {mark.line + 1}" if mark else "")
                          ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    return parse_scenario(doc, path)


def parse_scenario(doc, path: str) -> Scenario:
    """A scenario from its parsed YAML document; ``path`` names it in errors and anchors its
    relative input paths."""
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    doc = dict(doc)
    name = doc.pop("name", None) or os.path.splitext(os.path.basename(path))[0]
    if not isinstance(name, str):
        raise ConfigError(f"{path}: field 'name' must be a string")
    data = validate(path, _merge(path, DEFAULTS, doc))
    base_dir = os.path.dirname(os.path.abspath(path))
    for key in ("network",):
        if data[key] != "default":
            data[key] = _input_path(path, key, data[key], base_dir)
    if data["heart"].get("waveform"):
        data["heart"]["waveform"] = _input_path(path, "heart.waveform",
                                                data["heart"]["waveform"], base_dir)
    return Scenario(name, path, data)


def _input_path(where, key, value, base_dir):
    if not isinstance(value, str):
        raise ConfigError(f"{where}: field '{key}' must be a path string")
    p = value if os.path.isabs(value) else os.path.join(base_dir, value)
    if not os.path.isfile(p):
        raise ConfigError(f"{where}: field '{key}': file {value!r} not found")
    return os.path.abspath(p)
