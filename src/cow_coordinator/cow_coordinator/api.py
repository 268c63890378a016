"""One in-process call: ``simulate(scenario) -> Result`` (exposed as ``cowsim.simulate``;
docs/python-api.md).

The run is the one ``cow run`` makes — the same Fig. 2 machine, the same adapters, the same
numbers — over either transport:

* ``transport="inprocess"`` (default): the adapters called in this process, no ROS 2, no
  processes, no recording; the transport for notebooks, calibration and cohorts;
* ``transport="ros"``: the nodes as ROS 2 nodes, each in its own process (or all in this one
  with ``single_process=True``), recorded to run.mcap.

Bad input (an unknown scenario, an invalid option, a network file that does not load) raises
:class:`cow_interfaces.errors.ConfigError` with a one-line message; a run that fails or does
not converge returns a :class:`Result` whose ``status`` says so."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cow_coordinator.scenario import Scenario, load_scenario
from cow_coordinator.velocity import oned_rows
from cow_interfaces import topics as T
from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import SOURCES

TRANSPORTS = ("inprocess", "ros")
#: Result.status: the words of summary.json ("converged", "not_converged") and the two ends of
#: a run without a summary
STATUSES = ("converged", "not_converged", "failed", "interrupted")


@dataclass
class Waveforms:
    """One converged cardiac cycle, sampled uniformly: ``time_s`` (nt,), s; per segment
    ``flow_ml_s`` (segments × nt, mL/s, positive from its 'from' to its 'to' node) and
    ``pressure_mmHg`` (segments × nt, mmHg: the mean of its two end nodes' pressures, the 0D
    network's value along the segment); ``node_pressure_mmHg`` (nodes × nt). ``segments`` and
    ``nodes`` are the ids in array order, ``labels`` the segments' labels ('' if none).
    With 1D on, ``oned_segments`` (the ids of the segments resolved in 1D) and ``oned``: their
    P (mmHg), Q (mL/s), A (mm²) and U = Q/A (cm/s) at the inlet, middle and outlet node over
    the last 1D cycle (1D segments × place × field × nt; /cow/network/oned_waveforms;
    :meth:`oned_waveform` by label); ``midpoint_segments``, ``midpoint_flow_ml_s`` and
    ``midpoint_area_mm2`` are its middle-node Q and A. Empty with 1D off."""

    time_s: np.ndarray
    segments: list
    labels: list
    nodes: list
    flow_ml_s: np.ndarray
    pressure_mmHg: np.ndarray
    node_pressure_mmHg: np.ndarray
    oned_segments: list = field(default_factory=list)
    oned: np.ndarray | None = None
    units: dict = field(default_factory=lambda: {"time": "s", "flow": "mL/s",
                                                 "pressure": "mmHg", "area": "mm^2",
                                                 "velocity": "cm/s"})
    PLACES = T.PLACES
    FIELDS = tuple(f for f, _ in T.ONED_WAVEFORMS.axes[2].fields)

    def segment(self, key):
        """(flow mL/s, pressure mmHg) waveforms of a segment by label or id."""
        i = self.labels.index(key) if key in self.labels else self.segments.index(key)
        return self.flow_ml_s[i], self.pressure_mmHg[i]

    def oned_waveform(self, key) -> dict:
        """A 1D segment's waveforms by label or id: {field: {place: (nt,)}} with fields P
        (mmHg), Q (mL/s), A (mm²), U (cm/s) and places inlet, middle, outlet."""
        sid = self.segments[self.labels.index(key)] if key in self.labels else key
        k = self.oned_segments.index(sid)
        return {f: {p: self.oned[k, j, m] for j, p in enumerate(self.PLACES)}
                for m, f in enumerate(self.FIELDS)}

    @property
    def midpoint_segments(self) -> list:
        return self.oned_segments

    @property
    def midpoint_flow_ml_s(self):
        return None if self.oned is None else self.oned[:, 1, 1]

    @property
    def midpoint_area_mm2(self):
        return None if self.oned is None else self.oned[:, 1, 2]


@dataclass
class Result:
    """The outcome of :func:`simulate`. ``status``: converged | not_converged | failed |
    interrupted; ``message``: why not converged or failed ('' otherwise); ``summary``: the
    summary.json dict (None when the run failed); ``out``: the run directory written, if any.
    The tables are pandas DataFrames built on first access."""

    status: str
    message: str
    summary: dict | None = None
    out: str | None = None
    transport: str = "inprocess"
    record: object = None          # cow_coordinator.outputs.RunRecord
    #: why it failed (None unless status is failed or interrupted): input, numerical,
    #: contract, internal, lost or interrupted (cow_interfaces.errors.FAILURE_KINDS)
    failure: str | None = None

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def ok(self) -> bool:
        """Results are there (converged or not)."""
        return self.summary is not None

    def save(self, out_dir) -> str:
        """Write this result's run directory at ``out_dir`` (``cowsim.load_result`` reads it
        back): the files of the directory it came from, or written from its record."""
        from cow_coordinator.run_dir import save_result
        return save_result(self, out_dir)

    def raise_for_status(self):
        """Raise RuntimeError unless the run converged."""
        if not self.converged:
            raise RuntimeError(f"cowsim run {self.status}: {self.message}")
        return self

    def _need(self):
        if self.summary is None:
            raise RuntimeError(f"the run {self.status} and has no results: {self.message}")
        return self.summary

    @cached_property
    def segments(self):
        """Per segment: id, label, from, to, model, length_mm, radius_mm, mean_flow_ml_s,
        baseline_flow_ml_s, direction_change (vs the baseline anatomy), resistance_eq1 and
        resistance_final (mmHg·s/mL)."""
        import pandas as pd

        self._need()
        rec = self.record
        q = rec.mean_flow
        base = rec.baseline_flow or {}
        rows = []
        for i, s in enumerate(rec.topology["segments"]):
            b = base.get(s["id"])
            rows.append({"segment": s["id"], "label": s.get("label") or "", "from": s["from"],
                         "to": s["to"], "model": s["model"], "length_mm": s["length_mm"],
                         "radius_mm": s["radius_mm"], "mean_flow_ml_s": float(q[i]),
                         "baseline_flow_ml_s": np.nan if b is None else float(b),
                         "direction_change": None if b is None else bool(b * q[i] < 0),
                         "resistance_eq1": s["resistance"],
                         "resistance_final": np.nan if rec.segment_resistance is None
                         else float(rec.segment_resistance[i])})
        return pd.DataFrame(rows).set_index("segment")

    @cached_property
    def vessels(self):
        """Per canonical label present: mean_flow_ml_s."""
        import pandas as pd

        v = self._need()["vessels"]
        return pd.DataFrame({"mean_flow_ml_s": {k: d["mean_flow_ml_s"] for k, d in v.items()}}) \
            .rename_axis("label")

    @cached_property
    def territories(self):
        """Per territory: mean_flow_ml_s (the sum of its outlets)."""
        import pandas as pd

        t = self._need()["territories"]
        return pd.DataFrame({"mean_flow_ml_s": {k: d["mean_flow_ml_s"] for k, d in t.items()}}) \
            .rename_axis("territory")

    @cached_property
    def communicating(self):
        """ACoA, RPCoA, LPCoA: mean_flow_ml_s, direction, reversed_vs_baseline."""
        import pandas as pd

        c = self._need()["communicating"]
        return pd.DataFrame.from_dict(c, orient="index").rename_axis("label")

    @cached_property
    def zarrinkoob(self):
        """The comparison with Zarrinkoob et al. 2015 (% of the inlets' or outlet vessels'
        sum): row, model_pct, mean_pct, sd_pct, within, per vessel label."""
        import pandas as pd

        z = self._need()["zarrinkoob"]
        return pd.DataFrame.from_dict(z["rows"], orient="index").rename_axis("label")

    @cached_property
    def attribution(self):
        """θ per territory (rows) and source (columns: RICA LICA RVA LVA, then the network's
        sources of other names, as summary.json has them), fractions summing to 1; empty when
        the inversion did not run."""
        import pandas as pd

        a = self._need().get("attribution") or {}
        if not a:
            return pd.DataFrame(columns=list(SOURCES)).rename_axis("territory")
        return pd.DataFrame.from_dict(a, orient="index").rename_axis("territory")

    @cached_property
    def waveforms(self) -> Waveforms:
        self._need()
        rec = self.record
        topo = rec.topology
        nidx = {n["id"]: i for i, n in enumerate(topo["nodes"])}
        a = [nidx[s["from"]] for s in topo["segments"]]
        b = [nidx[s["to"]] for s in topo["segments"]]
        p = rec.node_pressure
        nt = rec.segment_flow.shape[1]
        wf = rec.oned_waveforms
        return Waveforms(np.arange(nt) * (rec.period / nt),
                         [s["id"] for s in topo["segments"]],
                         [s.get("label") or "" for s in topo["segments"]],
                         [n["id"] for n in topo["nodes"]], np.array(rec.segment_flow),
                         0.5 * (p[a] + p[b]), np.array(p),
                         [] if wf is None else [topo["segments"][i]["id"]
                                                for i in oned_rows(topo)],
                         None if wf is None else np.array(wf))

    @property
    def heart(self) -> dict:
        """Heart metrics of the last cycle (cardiac output, aortic pressures, …)."""
        return dict(self._need().get("heart") or {})

    @property
    def notes(self) -> list:
        """What the run said before it started (``cow: note: …``): the 1D segments that
        ``oned.mode: network`` couples as lumped elements, why, and what would resolve them."""
        return list((self.summary or {}).get("notes", []))


def simulate(scenario="baseline", transport="inprocess", out=None, single_process=False,
             quiet=True, figures=True, baseline=None, on_progress=None, **overrides) -> Result:
    """Run a scenario (a :class:`Scenario`, a name or a path; ``overrides`` as in
    :func:`cowsim.load_scenario`) and return its :class:`Result`.

    ``out``: write the run directory there (the same files as ``cow run``; ``run.mcap`` and
    ``logs/`` with the ros transport). ``single_process`` (ros): every node in this process.
    ``quiet``: no progress lines on stderr. ``figures``: the run's PNG figures (with ``out``).
    ``baseline``: the Result of an earlier run of the same network whose set-points Q_0 the
    CAM takes (instead of running the baseline anatomy first, or ``cam.baseline``).
    ``on_progress(machine)``: called after every request (instead of the progress line)."""
    if transport not in TRANSPORTS:
        raise ConfigError(f"simulate: transport must be one of {', '.join(TRANSPORTS)} "
                          f"(got {transport!r})")
    scen = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if overrides:
        scen = scen.replace(**overrides)
    if transport == "inprocess":
        from cow_coordinator.run import run_inprocess
        outcome = run_inprocess(scen, out, quiet=quiet, figures=figures,
                                on_progress=on_progress, baseline=baseline)
    else:
        from cow_coordinator.run import run_ros
        opts = {"single_process": single_process, "quiet": quiet, "on_progress": on_progress,
                "baseline": baseline, "figures": figures}
        if out is None:
            with tempfile.TemporaryDirectory(prefix="cowsim-run-") as tmp:
                outcome = run_ros(scen, tmp, **opts)
        else:
            outcome = run_ros(scen, out, **opts)
    return _result(outcome, transport, out)


def _result(outcome, transport, out) -> Result:
    if outcome.summary is not None:
        status = outcome.summary["status"]
    else:
        status = "interrupted" if outcome.code == 130 else "failed"
    return Result(status, outcome.error or "", outcome.summary,
                  None if out is None else os.path.abspath(out), transport, outcome.record,
                  outcome.failure)
