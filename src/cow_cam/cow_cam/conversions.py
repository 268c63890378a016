"""CAM model ⇄ messages."""
from __future__ import annotations

import numpy as np

from cow_interfaces.errors import ContractError


def outlets_from_topology(topology: dict):
    """(node ids, territories, radii in m) of the outlets, in topology order."""
    try:
        sinks = topology["sinks"]
        nodes = [k["node"] for k in sinks]
        terr = [k["territory"] for k in sinks]
        radii = np.array([float(k["radius_mm"]) * 1e-3 for k in sinks])
    except (KeyError, TypeError, ValueError):
        raise ContractError("topic /cow/network/topology: sinks need node, territory and "
                            "radius_mm") from None
    if not nodes:
        raise ContractError("topic /cow/network/topology: no sinks")
    return nodes, terr, radii


def beds_from_topology(topology: dict, overrides=None, where="cam"):
    """The outlet beds of a topology: each territory's bed (its demand from the topology's
    territories) split over its outlets by their weights or r³, the outlets' own models."""
    from cow_cam.territories import outlet_beds

    nodes, terr, radii = outlets_from_topology(topology)
    sinks = topology["sinks"]
    demand = {t: v.get("demand", 1.0) for t, v in (topology.get("territories") or {}).items()}
    return outlet_beds(terr, radii, overrides, where, [k.get("weight") for k in sinks], demand,
                       [k.get("model") for k in sinks])


def bed_array(update) -> np.ndarray:
    """[outlet × {dPdQ, R, Q}] of /cow/cam/outlet_bed."""
    return np.column_stack([update.slope, update.resistance, update.q])
