"""The cerebral arterial network as data: nodes, segments, the aortic coupling node, inflow
sources and outlet sinks with their territories (docs/network-format.md).

Geometry is held in SI (m, Pa); a network is immutable in use — variants (:mod:`variants`)
return edited copies."""
from __future__ import annotations

import copy
import difflib
from dataclasses import dataclass, field

import numpy as np

from cow_interfaces.errors import ConfigError
from cow_interfaces.labels import SEGMENTS
from cow_interfaces.units import MMHG_PA


def split_weights(radii) -> np.ndarray:
    """w_j ∝ r_j³, Σ w_j = 1: a territory's share per outlet by Murray's law (flow ∝ r³)."""
    r3 = np.asarray(radii, dtype=float) ** 3
    if np.any(r3 <= 0):
        raise ConfigError("outlet split: outlet radii must be > 0")
    return r3 / r3.sum()


@dataclass
class Segment:
    id: str
    a: str                      # 'from' node: positive flow runs a → b (anatomically downstream)
    b: str                      # 'to' node
    length: float               # m
    radius: float               # m, reference (lumen) radius at the reference pressure
    model: str = "1d"           # "1d": Navier–Stokes segment; "0d": lumped coupling element;
    #                             "collateral": a pial anastomosis (cow_network.collaterals);
    #                             "occluded": blocked, no flow (variant edit 'occlude')
    label: str | None = None    # canonical or descriptive label, unique within the network
    youngs_modulus: float = 1.6e6   # Pa
    wall_thickness: float | None = None  # m
    resistance: float | None = None  # explicit 0D resistance, mmHg·s/mL (overrides Eq 1)
    radii: list | None = None   # a taper: [(s m, r m)] along the segment (cow_network.taper);
    #                             ``radius`` is then its equivalent radius (the same Eq 1 R)
    represents: str | None = None   # what a coupling element stands for (flows.csv, topology)
    #: its model in the coupled 1D network (oned.mode network) when it differs from ``model``:
    #: "1d" for a 0D coupling element that is a real vessel (the carotids of the default
    #: network), None: ``model``
    network_model: str | None = None

    @property
    def name(self) -> str:
        return self.label or self.id

    @property
    def radius_from(self) -> float:
        """Radius at the 'from' end, m."""
        return self.radius if self.radii is None else self.radii[0][1]

    @property
    def radius_to(self) -> float:
        """Radius at the 'to' end, m."""
        return self.radius if self.radii is None else self.radii[-1][1]


@dataclass
class Sink:
    node: str
    territory: str
    label: str | None = None
    weight: float | None = None     # share of its territory's bed (None: ∝ r³ of the outlet)
    model: dict | None = None       # outlet model other than the CAM bed (cow_cam.territories)


@dataclass
class Network:
    name: str
    nodes: dict                         # id -> (x, y, z) in mm (for drawing)
    segments: list                      # [Segment]
    aortic_node: str | None             # node where P_ao(t) is applied (None: no source uses
    #                                     the heart)
    sources: list                       # inflow segment ids (RICA, LICA, RVA, LVA)
    sinks: list                         # [Sink]
    density: float = 1050.0             # kg/m³
    viscosity: float = 0.0045           # Pa·s
    reference_pressure: float = 0.0     # Pa, P_0 of the tube law (A = A_0 at P = P_0)
    description: str = ""
    provenance: dict = field(default_factory=dict)
    source_file: str = "<memory>"
    territories: dict = field(default_factory=dict)   # territory → {maps_to, demand} (file's)
    #: source segment id → its prescribed inflow (cow_network.inlets.InletCondition); a source
    #: not in it takes the heart's P_ao through the aortic coupling
    inflow: dict = field(default_factory=dict)

    # --- index helpers -----------------------------------------------------------------
    @property
    def node_ids(self) -> list:
        return list(self.nodes)

    @property
    def node_index(self) -> dict:
        return self._cached("_node_index", self.nodes,
                            lambda: {n: i for i, n in enumerate(self.nodes)})

    @property
    def segment_ids(self) -> list:
        return [s.id for s in self.segments]

    @property
    def segment_index(self) -> dict:
        return self._cached("_segment_index", self.segments,
                            lambda: {s.id: i for i, s in enumerate(self.segments)})

    _CACHES = ("_map_cache", "_node_index", "_segment_index")

    def _cached(self, name, seq, build):
        """``build()``, kept until the list ``seq`` is replaced or changes length."""
        key = (id(seq), len(seq))
        cache = self.__dict__.get(name)
        if cache is None or cache[0] != key:
            cache = (key, build())
            self.__dict__[name] = cache
        return cache[1]

    def _maps(self):
        """(id/label → segment, node → segments) built once per segment list."""
        def build():
            by_key, by_node = {}, {}
            for s in self.segments:
                by_key.setdefault(s.id, s)
                if s.label:
                    by_key.setdefault(s.label, s)
                by_node.setdefault(s.a, []).append(s)
                by_node.setdefault(s.b, []).append(s)
            return by_key, by_node
        return self._cached("_map_cache", self.segments, build)

    def segment(self, key: str) -> Segment:
        """A segment by id or label."""
        seg = self._maps()[0].get(key)
        if seg is None:
            raise KeyError(key)
        return seg

    def has_segment(self, key: str) -> bool:
        return key in self._maps()[0]

    def unknown_segment(self, key, where: str) -> ConfigError:
        """The error for a segment ``key`` this network does not have: its close matches
        among the labels and ids, and the labels there are (canonical first)."""
        labels = [s.label for s in self.segments if s.label]
        names = labels + [s.id for s in self.segments if s.id not in labels]
        close = difflib.get_close_matches(str(key), names, n=3)
        hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
        shown = [lab for lab in SEGMENTS if lab in labels] + sorted(
            lab for lab in labels if lab not in SEGMENTS)
        more = f", … ({len(shown) - 40} more)" if len(shown) > 40 else ""
        return ConfigError(f"{where}: segment {key!r} is not in network '{self.name}' "
                           f"({hint}labels: {', '.join(shown[:40])}{more})")

    def label_map(self) -> dict:
        """label -> segment id for every labelled segment."""
        return {s.label: s.id for s in self.segments if s.label}

    @property
    def sink_nodes(self) -> list:
        return [k.node for k in self.sinks]

    def incidence(self):
        """(from_idx, to_idx) integer arrays of the segments."""
        idx = self.node_index
        a = np.array([idx[s.a] for s in self.segments], dtype=np.int64)
        b = np.array([idx[s.b] for s in self.segments], dtype=np.int64)
        return a, b

    def terminal_segment(self, node: str) -> Segment:
        """The (single) segment ending at a sink node."""
        segs = self._maps()[1].get(node)
        if not segs:
            raise KeyError(node)
        return segs[0]

    def copy(self) -> "Network":
        """An independent copy for editing (variants): segments and sinks copied one by one
        (their fields are numbers and strings), the provenance shared (never edited)."""
        out = copy.copy(self)
        for k in self._CACHES:
            out.__dict__.pop(k, None)
        out.nodes = dict(self.nodes)
        out.segments = [copy.copy(s) for s in self.segments]
        out.sources = list(self.sources)
        out.sinks = [copy.copy(k) for k in self.sinks]
        out.territories = copy.deepcopy(self.territories)
        out.inflow = dict(self.inflow)          # conditions are frozen
        return out

    def outlet_radius(self, sink) -> float:
        """The radius of the segment feeding a sink, at the sink, m (Murray's r³ split)."""
        seg = self.terminal_segment(sink.node)
        return seg.radius_to if seg.b == sink.node else seg.radius_from

    def territory_info(self) -> dict:
        """Every territory of the sinks → {maps_to, demand}: the file's, else the defaults
        (the six map to themselves; cow_interfaces.labels.DEFAULT_MAPS_TO; demand 1)."""
        from cow_interfaces.labels import DEFAULT_MAPS_TO

        out = {}
        for t in dict.fromkeys(k.territory for k in self.sinks):
            given = self.territories.get(t, {})
            out[t] = {"maps_to": given.get("maps_to", DEFAULT_MAPS_TO.get(t, t)),
                      "demand": float(given.get("demand", 1.0))}
        return out

    def inlet_node(self, sid: str) -> str:
        """The node where a source's prescribed inflow enters: its segment's 'from' node."""
        return self._maps()[0][sid].a

    def inflow_kinds(self) -> dict:
        """Source name → its inflow kind: heart, flow or pressure (cow_network.inlets)."""
        return {self.segment(s).name: (self.inflow[s].kind if s in self.inflow else "heart")
                for s in self.sources}

    def wall_thickness(self, seg: Segment) -> float:
        return seg.wall_thickness if seg.wall_thickness is not None else 0.25 * seg.radius

    @property
    def reference_pressure_mmhg(self) -> float:
        return self.reference_pressure / MMHG_PA

    def open_adjacency(self) -> dict:
        """node → neighbouring nodes over the segments that are not occluded."""
        adj = {}
        for s in self.segments:
            if s.model != "occluded":
                adj.setdefault(s.a, []).append(s.b)
                adj.setdefault(s.b, []).append(s.a)
        return adj

    def fed_nodes(self) -> set:
        """The nodes that blood can reach: joined to the aortic node or an inlet node by
        segments that are not occluded."""
        from collections import deque

        adj = self.open_adjacency()
        start = ([self.aortic_node] if self.aortic_node is not None else []) + [
            self.inlet_node(sid) for sid in self.inflow]
        seen, queue = set(start), deque(start)
        while queue:
            for m in adj.get(queue.popleft(), ()):
                if m not in seen:
                    seen.add(m)
                    queue.append(m)
        return seen

    def cut_off_sinks(self) -> list:
        """Indices of the outlets no blood can reach (behind an occlusion, no collateral)."""
        fed = self.fed_nodes()
        return [j for j, k in enumerate(self.sinks) if k.node not in fed]

    def cerebral_segments(self) -> list:
        """Segments downstream of the inflow sources (the 1D cerebral network)."""
        return [s for s in self.segments if s.model == "1d"]
