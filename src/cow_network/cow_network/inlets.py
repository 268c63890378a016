"""Inflow conditions per source (docs/network-format.md, "Inflow conditions").

A source segment takes its inflow from one of:

* ``heart`` (the default): the heart's aortic pressure P_ao(t) at the aortic node, through the
  network's aortic coupling (the 0D segments from the aortic node to the source);
* ``flow``: a prescribed inflow Q_in(t) entering at the segment's 'from' node (a Neumann
  condition: Q_in is added to the node's mass balance, Eq 2) — e.g. a PC-MRI flow curve;
* ``pressure``: a prescribed pressure P_in(t) behind a proximal resistance R_p (a Robin
  condition: Q_in = (P_in − P_node) / R_p enters the node) — e.g. a measured carotid pressure.

A waveform is one cardiac cycle of samples at phases t ∈ [0, T). It is time-normalised to the
run: sample i of the run's cycle of nt samples takes the waveform at t = (i / nt) T, linear
between the waveform's samples and periodic (so a curve measured at another heart rate keeps
its shape and its mean). Units inside the model: s, mL/s, mmHg, mmHg·s/mL.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.options import unknown_fields
from cow_interfaces.units import MMHG_PA

KINDS = ("heart", "flow", "pressure")
#: value units → factor to mL/s (flow) or mmHg (pressure)
FLOW_UNITS = {"mL/s": 1.0, "mL/min": 1.0 / 60.0}
PRESSURE_UNITS = {"mmHg": 1.0, "kPa": 1e3 / MMHG_PA, "Pa": 1.0 / MMHG_PA}
#: CSV value column → (kind, unit)
CSV_COLUMNS = {"q_ml_s": ("flow", "mL/s"), "q_ml_min": ("flow", "mL/min"),
               "p_mmhg": ("pressure", "mmHg"), "p_kpa": ("pressure", "kPa")}
KEYS = {"kind", "waveform", "samples", "value", "unit", "period_s", "R_proximal"}
MAX_SAMPLES = 100_000


class InflowError(ValueError):
    """A bad inflow condition; the loader adds the file and the element."""


@dataclass(frozen=True)
class InletCondition:
    """A prescribed inflow of one source: ``kind`` "flow" (values: Q_in, mL/s entering) or
    "pressure" (values: P_in, mmHg, behind ``r_proximal`` mmHg·s/mL)."""

    kind: str
    t: tuple                    # s, increasing, from 0, all < period
    values: tuple               # mL/s or mmHg
    period: float               # s
    r_proximal: float | None = None
    origin: str = "inline"      # the waveform's file, or "inline"

    def samples(self, nt: int) -> np.ndarray:
        """The waveform at the nt phases i/nt of the run's cycle (time-normalised, linear,
        periodic), mL/s or mmHg."""
        tt = np.append(np.asarray(self.t, float), self.period)
        vv = np.append(np.asarray(self.values, float), self.values[0])
        return np.interp(np.arange(nt) / nt * self.period, tt, vv)

    def mean(self, nt: int | None = None) -> float:
        """The cycle mean: of the nt samples the run uses, or (nt None) of the periodic linear
        waveform (trapezoid rule over the closed cycle)."""
        if nt is not None:
            return float(self.samples(nt).mean())
        tt = np.append(np.asarray(self.t, float), self.period)
        vv = np.append(np.asarray(self.values, float), self.values[0])
        return float(np.sum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt)) / self.period)

    def to_document(self) -> dict:
        """The condition as a network-file mapping (inline samples, mL/s or mmHg)."""
        d = {"kind": self.kind, "unit": "mL/s" if self.kind == "flow" else "mmHg"}
        if len(self.t) == 1:
            d["value"] = self.values[0]
        else:
            d["period_s"] = self.period
            d["samples"] = [[t, v] for t, v in zip(self.t, self.values)]
        if self.r_proximal is not None:
            d["R_proximal"] = self.r_proximal
        return d


def _number(value, what):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InflowError(f"{what} must be a finite number (got {value!r})")
    return float(value)


def parse_inflow(spec, base_dir: str = ".", resistance_scale: float = 1.0):
    """A source's ``inflow`` mapping → an :class:`InletCondition`, or None for ``heart``.

    Keys: kind; one of waveform (a CSV file, relative to ``base_dir``: header ``t_s`` and one of
    q_ml_s, q_ml_min, p_mmhg, p_kpa), samples ([[t_s, value], …] with unit) or value (a constant,
    with unit); period_s (default: the samples are uniform phases, T = n Δt); R_proximal (pressure
    only, in the file's resistance unit, ``resistance_scale`` to mmHg·s/mL)."""
    if not isinstance(spec, dict):
        raise InflowError("must be a mapping with 'kind' (one of heart, flow, pressure)")
    unknown = [k for k in spec if k not in KEYS]
    if unknown:
        try:
            unknown_fields("inflow", spec, sorted(KEYS))
        except ConfigError as exc:
            raise InflowError(str(exc).removeprefix("inflow: ")) from None
    kind = spec.get("kind")
    if kind not in KINDS:
        raise InflowError(f"field 'kind' must be one of {', '.join(KINDS)} (got {kind!r})")
    if kind == "heart":
        if set(spec) - {"kind"}:
            raise InflowError("kind 'heart' takes no other fields")
        return None
    given = [k for k in ("waveform", "samples", "value") if k in spec]
    if len(given) != 1:
        raise InflowError("give exactly one of 'waveform' (CSV file), 'samples' or 'value'")
    units = FLOW_UNITS if kind == "flow" else PRESSURE_UNITS
    origin = "inline"
    if given[0] == "waveform":
        if "unit" in spec:
            raise InflowError("a waveform file names its unit in its header, not in 'unit'")
        path = spec["waveform"]
        if not isinstance(path, str) or not path:
            raise InflowError("field 'waveform' must be a file name")
        origin = path if os.path.isabs(path) else os.path.join(base_dir, path)
        t, v, unit = read_waveform(origin, kind)
    else:
        unit = spec.get("unit")
        if unit not in units:
            raise InflowError(f"field 'unit' must be one of {', '.join(units)} (got {unit!r})")
        if given[0] == "value":
            t, v = [0.0], [_number(spec["value"], "field 'value'")]
        else:
            pts = spec["samples"]
            if not isinstance(pts, list) or len(pts) < 2 or len(pts) > MAX_SAMPLES or not all(
                    isinstance(p, list) and len(p) == 2 for p in pts):
                raise InflowError("field 'samples' must be a list of 2 or more [t_s, value] "
                                  "pairs")
            t = [_number(p[0], "a sample's time") for p in pts]
            v = [_number(p[1], "a sample's value") for p in pts]
    v = [x * units[unit] for x in v]
    period = _period(t, spec.get("period_s"))
    if t[-1] >= period:                  # a closed cycle: the last sample repeats the first
        t, v = t[:-1], v[:-1]
    t0 = t[0]
    t = tuple(x - t0 for x in t)
    r_p = None
    if kind == "pressure":
        if "R_proximal" not in spec:
            raise InflowError("kind 'pressure' needs 'R_proximal' (the resistance between the "
                              "prescribed pressure and the inlet)")
        r_p = _number(spec["R_proximal"], "field 'R_proximal'") * resistance_scale
        if r_p <= 0:
            raise InflowError("field 'R_proximal' must be > 0")
    elif "R_proximal" in spec:
        raise InflowError("'R_proximal' is for kind 'pressure' only")
    cond = InletCondition(kind, t, tuple(v), period, r_p, origin)
    if cond.mean() <= 0:
        what = "inflow" if kind == "flow" else "pressure"
        raise InflowError(f"the cycle-mean {what} must be > 0 (got {cond.mean():.4g})")
    return cond


def _period(t, given):
    """The waveform's period: period_s, or n Δt for samples at uniform phases."""
    if any(b <= a for a, b in zip(t, t[1:])):
        raise InflowError("sample times must increase")
    if given is not None:
        period = _number(given, "field 'period_s'")
        if period <= 0 or period < t[-1] - t[0] - 1e-12:
            raise InflowError(f"period_s {period:g} s is shorter than the samples "
                              f"({t[-1] - t[0]:g} s)")
        return period
    if len(t) == 1:
        return 1.0                         # a constant: any period
    dt = np.diff(t)
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise InflowError("samples are not uniform in time: give 'period_s'")
    return float(len(t) * dt.mean())


def waveform_kind(path: str) -> str:
    """The inflow kind a waveform CSV holds (flow or pressure), from its header."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            head = next((r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")),
                        [])
    except (OSError, UnicodeDecodeError) as exc:
        raise InflowError(f"waveform {path}: cannot read ({exc.__class__.__name__})") from None
    col = head[1].strip() if len(head) == 2 else None
    if col not in CSV_COLUMNS:
        raise InflowError(f"waveform {path}: header must be t_s and one of "
                          f"{', '.join(CSV_COLUMNS)}")
    return CSV_COLUMNS[col][0]


def read_waveform(path: str, kind: str):
    """(t s, values, unit) of a waveform CSV: header t_s and one value column (CSV_COLUMNS)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise InflowError(f"waveform {path}: cannot read ({exc.__class__.__name__})") from None
    rows = [(n, r) for n, r in enumerate(rows, start=1)
            if r and not r[0].lstrip().startswith("#")]
    head = rows[0][1] if rows else []
    if not rows or [c.strip() for c in head][:1] != ["t_s"] or len(head) != 2 \
            or head[1].strip() not in CSV_COLUMNS:
        raise InflowError(f"waveform {path}: header must be t_s and one of "
                          f"{', '.join(CSV_COLUMNS)}")
    col = head[1].strip()
    col_kind, unit = CSV_COLUMNS[col]
    if col_kind != kind:
        raise InflowError(f"waveform {path}: column {col} is a {col_kind}, the inflow kind is "
                          f"{kind}")
    t, v = [], []
    for n, r in rows[1:]:
        try:
            a, b = (float(x) for x in r)
        except ValueError:
            raise InflowError(f"waveform {path}: line {n}: two numbers expected") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise InflowError(f"waveform {path}: line {n}: non-finite value")
        t.append(a)
        v.append(b)
    if len(t) < 2 or len(t) > MAX_SAMPLES:
        raise InflowError(f"waveform {path}: needs 2 to {MAX_SAMPLES} samples (has {len(t)})")
    return t, v, unit
