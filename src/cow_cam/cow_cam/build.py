"""The CAM package's builder: the outlet beds of a network's outlets under the typed CAM options
(cow_cam.options.CamOptions) — for the CAM node and the coordinator's validation
(:func:`validate`, the registry's hook) alike."""
from __future__ import annotations

from cow_cam.conversions import beds_from_topology
from cow_cam.options import CamOptions, cam_options


def beds_for(outlets: dict, opts: CamOptions, where="cam"):
    """Each territory's Table A2 bed (with the options' overrides) split over the outlets
    (a topology's outlet part: sinks and territories)."""
    return beds_from_topology(outlets, opts.territories, where)


def validate(params: dict, context: dict, where: str) -> dict:
    """The registry's validation hook of the CAM node: its options and the beds of the network's
    outlets (``context["outlets"]``, from the network's hook) built before any node starts."""
    beds_for(context["outlets"], cam_options(params, where), f"{where}: cam")
    return {}
