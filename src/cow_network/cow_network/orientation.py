"""The canonical direction of the labelled vessels, whatever the orientation of the file.

A segment's positive direction is anatomically downstream (architecture.md, "Canonical
labels"): the basilar from the vertebrals, a P1 from the basilar tip, a PCoA from the ICA side
to the PCA side, the ACoA from left to right, an A1 from the ICA terminus. A network file —
above all one imported from centerlines, which run in whatever direction the segmentation
traced them — may orient a labelled segment the other way. Which end of a labelled segment is
upstream follows from the labels of its neighbours (:data:`UPSTREAM`, :data:`DOWNSTREAM`): the
end that meets an upstream neighbour, or the other end of the one that meets a downstream
neighbour. Where neither end says (no labelled neighbour, or both ends alike), the file's
orientation stands.

:func:`canonical_signs` gives, per labelled canonical segment, +1 where the file's from → to is
the canonical direction and −1 where it is the opposite (reports multiply the flow by it);
the importer orients the segments it writes with :func:`upstream_end`."""
from __future__ import annotations

from collections import defaultdict

from cow_interfaces.labels import SEGMENTS


def _sides(right: dict) -> dict:
    """A table for the right side and its mirror for the left (R… ↔ L…)."""
    def mirror(lab):
        return {"R": "L", "L": "R"}.get(lab[0], "") + lab[1:] if lab[0] in "RL" else lab
    out = dict(right)
    for k, v in right.items():
        out.setdefault(mirror(k), {mirror(x) for x in v})
    return out


#: canonical label → the labels of the vessels that meet it at its upstream end
UPSTREAM = _sides({
    "BA": {"RVA", "LVA"},
    "RP1": {"BA", "LP1", "RSCA", "LSCA"},
    "RPCoA": {"RICA", "RMCA", "RA1"},
    "RA1": {"RICA", "RMCA", "RPCoA"},
    "RA2": {"RA1", "ACoA"},
    "RMCA": {"RICA", "RA1", "RPCoA"},
    "RP2": {"RP1", "RPCoA"},
    "ACoA": {"LA1", "LA2"},
})
#: canonical label → the labels of the vessels that meet it at its downstream end
DOWNSTREAM = _sides({
    "RICA": {"RMCA", "RA1", "RPCoA"},
    "RVA": {"BA"},
    "BA": {"RP1", "LP1", "RSCA", "LSCA"},
    "RP1": {"RP2", "RPCoA"},
    "RPCoA": {"RP1", "RP2"},
    "RA1": {"ACoA", "RA2"},
    "ACoA": {"RA1", "RA2"},
})
#: how far the neighbour search follows unlabelled (or non-canonical) continuations
MAX_HOPS = 8


def base_label(label) -> str | None:
    """The canonical label a segment's label names: 'RICA_2' (the importer's second piece of
    a vessel) → 'RICA'; None for an unlabelled segment."""
    if not label:
        return None
    return label.split("_")[0]


def _neighbour_labels(node, seg_id, at, labels):
    """Canonical labels of the segments met at ``node`` (other than ``seg_id``), following a
    chain of unlabelled or non-canonical segments through nodes of degree 2."""
    found, prev, hops = set(), seg_id, 0
    while hops < MAX_HOPS:
        others = [(sid, far) for sid, far in at[node] if sid != prev]
        for sid, _ in others:
            lab = labels[sid]
            if lab in SEGMENTS:
                found.add(lab)
        if found or len(others) != 1:
            return found
        prev, node = others[0]
        hops += 1
    return found


def _graph(segments):
    """(node → [(segment id, the node at its other end)], segment id → canonical label)."""
    at = defaultdict(list)
    labels = {}
    for sid, lab, a, b in segments:
        at[a].append((sid, b))
        at[b].append((sid, a))
        labels[sid] = base_label(lab)
    return at, labels


def upstream_end(segments):
    """segment id → the node at its canonical upstream end, for every segment of
    ``segments`` [(id, label, from, to)] whose label is canonical and whose neighbours decide
    (see the module docstring); the others are left out."""
    at, labels = _graph(segments)
    out = {}
    for sid, lab, a, b in segments:
        lab = base_label(lab)
        if lab not in SEGMENTS:
            continue
        up, down = UPSTREAM.get(lab, set()), DOWNSTREAM.get(lab, set())
        na, nb = _neighbour_labels(a, sid, at, labels), _neighbour_labels(b, sid, at, labels)
        vote_a = bool(na & up) + bool(nb & down)
        vote_b = bool(nb & up) + bool(na & down)
        if vote_a != vote_b:
            out[sid] = a if vote_a > vote_b else b
    return out


def canonical_signs(net) -> dict:
    """Segment id → +1 or −1 for every segment of ``net`` with a canonical label: −1 where
    its from → to runs against the canonical direction. A source segment's direction is its
    file's (its 'from' node is its inlet)."""
    up = upstream_end([(s.id, s.label, s.a, s.b) for s in net.segments])
    sources = set(net.sources)
    out = {}
    for s in net.segments:
        if base_label(s.label) not in SEGMENTS or s.label != base_label(s.label):
            continue
        if s.id in sources or s.id not in up:
            out[s.id] = 1
        else:
            out[s.id] = 1 if up[s.id] == s.a else -1
    return out
