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


def bed_array(update) -> np.ndarray:
    """[outlet × {dPdQ, R, Q}] of /cow/cam/outlet_bed."""
    return np.column_stack([update.slope, update.resistance, update.q])
