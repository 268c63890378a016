"""Calibration of a network to measured flows (`cow calibrate`; docs/own-anatomy.md).

Weighted least squares (scipy.optimize.least_squares, with bounds) of named parameters against
target flows: residual_i = (model_i − value_i) / sd_i, each model evaluation a run of the
scenario through the in-process loop (CAM on or off, 1D on or off, as the scenario says).
Positive parameters are fitted in log space. The result: the calibrated network document and
scenario (which `cow run` takes as they are), the fitted values with standard errors from the
Jacobian ((JᵀJ)⁻¹, the targets' SDs being the measurement errors), every target's residual z,
the condition number of J, and a warning naming each parameter the targets cannot identify.

Targets (CSV ``target,value,sd,unit``): a target is a segment label (canonical or the
network's own), a territory name, or ``tCBF`` (the four inlets' sum); the unit is ``mL/min``
(absolute), ``mL/s``, or ``%`` — a share of the inlets' sum for an inlet, of the six
territories' sum for a territory, of the six outlet vessels' sum for an outlet vessel (ACA,
MCA, PCA each side; as in the Zarrinkoob comparison).

Parameters (``--params``; a family name means one per source or territory):

* ``inlet_resistance[:SOURCE]`` — a proximal 0D resistance in series with each inflow source
  (mmHg·s/mL; inserted upstream of the source as segment ``prox_<SOURCE>``);
* ``territory_demand[:TERRITORY]`` — the scale of a territory's bed conductance against Table A2
  (its resistances divided, its volumes and compliances multiplied by it; the network file's
  ``territories``);
* ``distal_length_ratio[:TERRITORY]`` — the scale of the lengths of a territory's distal tree
  (the unlabelled segments whose outlets all belong to it);
* ``radius:LABEL`` — a segment's radius, mm (a taper is scaled with it).
"""
from __future__ import annotations

import copy
import csv
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import SOURCES, TERRITORIES

UNITS = ("mL/min", "mL/s", "%")
FAMILIES = ("inlet_resistance", "territory_demand", "distal_length_ratio", "radius")
#: the outlet vessels of the share (Zarrinkoob comparison: ACA at A2, MCA at M1, PCA at P2)
OUTLET_VESSELS = ("RA2", "LA2", "RMCA", "LMCA", "RP2", "LP2")


class CalibrationError(ConfigError):
    pass


@dataclass
class Target:
    name: str
    value: float
    sd: float
    unit: str

    def model(self, summary, flows_ml_s):
        """The model's value of this target in its unit."""
        terr = {t: v["mean_flow_ml_s"] for t, v in summary["territories"].items()}
        if self.name == "tCBF":
            q = sum(flows_ml_s[s] for s in summary["_sources"])
        elif self.name in terr:
            q = terr[self.name]
        else:
            q = flows_ml_s[self.name]
        if self.unit == "mL/min":
            return 60.0 * q
        if self.unit == "mL/s":
            return q
        if self.name in summary["_sources"]:
            den = sum(flows_ml_s[s] for s in summary["_sources"])
        elif self.name in terr:
            den = sum(terr.get(t, 0.0) for t in TERRITORIES)
        else:
            den = sum(max(flows_ml_s.get(v, 0.0), 0.0) for v in OUTLET_VESSELS)
        return 100.0 * q / den


def read_targets(path, known_segments, known_territories):
    """Targets of a CSV file; one-line errors naming the file, line and problem."""
    if not os.path.isfile(path):
        raise CalibrationError(f"{path}: file not found")
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    if not rows or not {"target", "value", "sd", "unit"} <= set(rows[0]):
        raise CalibrationError(f"{path}: header must be target,value,sd,unit")
    out = []
    for i, r in enumerate(rows, 2):
        name = (r["target"] or "").strip()
        unit = (r["unit"] or "").strip()
        if name != "tCBF" and name not in known_segments and name not in known_territories:
            raise CalibrationError(f"{path}: line {i}: target {name!r} is neither a segment "
                                   f"label of the network nor a territory (nor tCBF)")
        if unit not in UNITS:
            raise CalibrationError(f"{path}: line {i}: unit {unit!r} not one of "
                                   f"{', '.join(UNITS)}")
        if unit == "%" and name == "tCBF":
            raise CalibrationError(f"{path}: line {i}: tCBF has no share (use mL/min)")
        try:
            value, sd = float(r["value"]), float(r["sd"])
        except (TypeError, ValueError):
            raise CalibrationError(f"{path}: line {i}: value and sd must be numbers") from None
        if not (math.isfinite(value) and math.isfinite(sd) and sd > 0):
            raise CalibrationError(f"{path}: line {i}: value must be finite and sd > 0")
        out.append(Target(name, value, sd, unit))
    if not out:
        raise CalibrationError(f"{path}: no targets")
    return out
