"""Synthetic networks of any size (`cow network generate`): the default network's Circle of
Willis and inflow arteries with Murray trees grown to a requested number of outlets, split over
the six territories in the default network's proportions (MCA : ACA : PCA = 8 : 8 : 4 per side,
plus the two superior cerebellar arteries). Deterministic for a seed; always a valid file."""
from __future__ import annotations

import json
import os

from cow_interfaces.errors import ConfigError
from cow_network.anatomy import DEFAULT_TREE, _build
from cow_network.loader import parse_network, to_document

MIN_OUTLETS = 8
MAX_OUTLETS = 2_000_000


def generate_network(outlets: int, seed: int = 1, min_length_mm: float = 0.0):
    """``min_length_mm`` > 0 keeps every tree segment at least that long (the scale benchmark
    uses 10 mm so each segment is resolved at Δx = 1 mm and the cost per cell is comparable
    across sizes; 0 = pure λ·r lengths)."""
    if not isinstance(outlets, int) or not MIN_OUTLETS <= outlets <= MAX_OUTLETS:
        raise ConfigError(f"network generate: --outlets must be an integer in "
                          f"{MIN_OUTLETS}-{MAX_OUTLETS} (got {outlets})")
    per_side = (outlets - 2) / 2.0           # two SCA outlets are fixed
    share = {"MCA": 0.4, "ACA": 0.4, "PCA": 0.2}
    leaves = {k: max(1, int(round(per_side * v))) for k, v in share.items()}
    leaves["MCA"] += int(round(per_side)) - sum(leaves.values())
    if not 0.0 <= min_length_mm <= 1000.0:
        raise ConfigError("network generate: --min-length-mm must be in 0-1000")
    net = _build({k: dict(v) for k, v in DEFAULT_TREE.items()}, seed, leaves,
                 min_length=min_length_mm * 1e-3)
    net.name = f"generated-{outlets}-seed{seed}"
    net.description = f"synthetic network: default Circle of Willis + Murray trees, " \
                      f"{len(net.sinks)} outlets, seed {seed}"
    net.provenance = {"generator": "cow_network.generate", "outlets": outlets, "seed": seed}
    return net


def write_generated(outlets: int, seed: int, out: str, min_length_mm: float = 0.0):
    net = generate_network(outlets, seed, min_length_mm)
    doc = to_document(net)
    parse_network(doc, out)                  # the generated file must load
    d = os.path.dirname(os.path.abspath(out))
    os.makedirs(d, exist_ok=True)
    with open(out, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    return out, net
