"""Generated anatomies of the kinds a segmented network has (issue 30.3): the default network
with every 1D segment tapered, segments shorter than one cell, radii down to 0.3 mm, the
Circle's centerlines reversed. Each returns a network document (the default file's format)."""
import copy
import json

import numpy as np

from cow_network.build import default_network_path

#: the communicating arteries and the anterior link: the default network's short, thin ones
COMMUNICATING = ("ACoA", "RPCoA", "LPCoA")


def default_doc() -> dict:
    with open(default_network_path()) as f:
        return json.load(f)


def one_d(doc):
    return [s for s in doc["segments"] if s.get("model", "1d") == "1d"]


def tapered(ratio=3.0, seed=1, doc=None) -> dict:
    """Every 1D segment tapered linearly by r_out/r_in drawn log-uniformly in [1/ratio, ratio]
    (its mean radius kept); the first 1D segment widens by ``ratio`` along its flow, the
    second narrows by it, whatever the draw."""
    doc = copy.deepcopy(doc or default_doc())
    rng = np.random.default_rng(seed)
    for k, s in enumerate(one_d(doc)):
        q = float(np.exp(rng.uniform(-np.log(ratio), np.log(ratio))))
        q = ratio if k == 0 else 1.0 / ratio if k == 1 else q
        r = s.pop("radius")
        r_in = 2.0 * r / (1.0 + q)
        s["radii"] = [[0.0, r_in], [s["length"], q * r_in]]
    return doc


def shrunk(seed=225207, ratio=2.75, doc=None) -> dict:
    """Every 1D segment tapered by up to ``ratio`` (:func:`tapered`), then its length scaled by
    a factor drawn log-uniformly in [0.05, 2] (at least 0.3 mm) and its radii by one in
    [0.3, 1] (at least 0.3 mm): short, thin, steep tapers side by side, a third of them
    lumped. The default draw failed in cycle 1 of the coupled network before its tapered
    ends traced their invariants at the neighbour's total pressure (docs/model.md)."""
    doc = tapered(ratio, seed, doc)
    rng = np.random.default_rng(seed)
    for s in one_d(doc):
        s["length"] = max(0.3, s["length"] * float(np.exp(rng.uniform(np.log(0.05),
                                                                        np.log(2.0)))))
        s["radii"][-1][0] = s["length"]
        g = float(np.exp(rng.uniform(np.log(0.3), 0.0)))
        s["radii"] = [[x, max(0.3, y * g)] for x, y in s["radii"]]
    return doc


def _communicating(field, value, doc=None) -> dict:
    """The communicating arteries with ``field`` (mm) set to ``value``."""
    doc = copy.deepcopy(doc or default_doc())
    for s in doc["segments"]:
        if s.get("label") in COMMUNICATING:
            s[field] = value
    return doc


def short(length_mm=0.5, doc=None) -> dict:
    """The communicating arteries ``length_mm`` long: shorter than one 1 mm cell."""
    return _communicating("length", length_mm, doc)


def thin(radius_mm=0.3, doc=None) -> dict:
    """The communicating arteries ``radius_mm`` in radius (hypoplastic)."""
    return _communicating("radius", radius_mm, doc)


#: the vessels of the Circle whose direction a centerline may take either way (a segmented
#: P1 often runs from the PCA towards the basilar): their file direction is the canonical one
#: in the default network
CIRCLE = ("RP1", "LP1", "RA1", "LA1", "ACoA", "RPCoA", "LPCoA")


def reversed_centerlines(doc=None, labels=CIRCLE) -> dict:
    """The Circle's segments with their ends swapped (a tapered one's profile reversed with
    it): the same anatomy, its centerlines the other way."""
    doc = copy.deepcopy(doc or default_doc())
    for s in doc["segments"]:
        if s.get("label") in labels:
            s["from"], s["to"] = s["to"], s["from"]
            if "radii" in s:
                s["radii"] = [[s["length"] - a, r] for a, r in reversed(s["radii"])]
    return doc


KINDS = {"tapered": tapered, "short": short, "thin": thin, "shrunk": shrunk,
         "reversed": lambda: reversed_centerlines(tapered(1.5, 2))}
