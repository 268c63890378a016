"""Labels that do not overprint each other: a greedy placement for the labels of a figure.

Each label belongs to an anchor (a point in data coordinates: the middle of the segment it
names). Candidate positions are tried in order — beside the anchor on either side of the
segment, then on rings further out — and a label takes the first one whose box overlaps no box
placed before it and stays inside the axes; a label placed away from its anchor gets a leader
line to it. The placement works in display coordinates (pixels), so the figure's layout must be
final when it runs (:func:`freeze_layout`); boxes of every placed label are returned for the
figure's tests (no two overlap)."""
from __future__ import annotations

import numpy as np

#: ring radii (points) and directions tried around an anchor, nearest first
RINGS = (9.0, 16.0, 26.0, 38.0, 52.0, 70.0, 92.0)
DIRECTIONS = 16
PAD = 1.5          # points of clearance between two label boxes


def freeze_layout(fig):
    """Run the figure's layout engine once and switch it off, so that the axes keep the
    positions (and the data → pixel scale) the labels are placed in."""
    fig.canvas.draw()
    fig.set_layout_engine("none")


def _overlaps(box, boxes, pad):
    x0, y0, x1, y1 = box
    for b in boxes:
        if x0 < b[2] + pad and b[0] < x1 + pad and y0 < b[3] + pad and b[1] < y1 + pad:
            return True
    return False


def place_labels(ax, labels, avoid=(), fontsize=8):
    """Place ``labels`` — [(anchor (x, y) data, text, normal (unit 2-vector in data units,
    preferred side) or None, text kwargs)] — on ``ax`` without overlaps; ``avoid``: boxes
    (display x0, y0, x1, y1) no label may cover (another panel's artists, a legend). Returns
    [(text, box in display pixels)] in the order given."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    pt = fig.dpi / 72.0                           # pixels per point
    frame = ax.get_window_extent(renderer)
    placed = [tuple(b) for b in avoid]
    out = []
    for anchor, text, normal, kw in labels:
        ax_xy = ax.transData.transform(anchor)
        probe = ax.annotate(text, xy=anchor, xytext=(0, 0), textcoords="offset points",
                            ha="center", va="center", fontsize=fontsize, **kw)
        ext = probe.get_window_extent(renderer)
        w, h = ext.width, ext.height
        probe.remove()
        pref = 0.0
        if normal is not None:
            d = ax.transData.transform(np.asarray(anchor) + np.asarray(normal)) - ax_xy
            if np.hypot(*d) > 0:
                pref = float(np.arctan2(d[1], d[0]))
        best = None
        for ring in RINGS:
            for k in range(DIRECTIONS):
                # alternate sides of the preferred direction: 0, +1, −1, +2, −2, …
                step = (k + 1) // 2 * (1 if k % 2 else -1)
                ang = pref + step * 2.0 * np.pi / DIRECTIONS
                # the box's edge, not its centre, at the ring's distance from the anchor
                dx, dy = np.cos(ang), np.sin(ang)
                reach = ring * pt + 0.5 * min(w / max(abs(dx), 1e-9), h / max(abs(dy), 1e-9))
                cx, cy = ax_xy[0] + dx * reach, ax_xy[1] + dy * reach
                box = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
                inside = (box[0] >= frame.x0 and box[2] <= frame.x1 and box[1] >= frame.y0
                          and box[3] <= frame.y1)
                if inside and not _overlaps(box, placed, PAD * pt):
                    best = (ring, cx, cy, box)
                    break
            if best is not None:
                break
        if best is None:                          # nowhere free: the nearest spot, marked
            ring = RINGS[0]
            cx, cy = ax_xy[0] + ring * pt, ax_xy[1] + ring * pt
            best = (ring, cx, cy, (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2))
        ring, cx, cy, box = best
        leader = ring > RINGS[1]
        arrow = dict(arrowstyle="-", color="0.45", lw=0.6, shrinkA=0, shrinkB=2) \
            if leader else None
        ann = ax.annotate(text, xy=anchor, xytext=((cx - ax_xy[0]) / pt, (cy - ax_xy[1]) / pt),
                          textcoords="offset points", ha="center", va="center",
                          fontsize=fontsize, arrowprops=arrow, **kw)
        placed.append(box)
        out.append((ann, box))
    return out


def label_boxes(fig, texts):
    """The final display boxes (x0, y0, x1, y1) of ``texts`` after drawing ``fig``."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    out = []
    for t in texts:
        e = t.get_window_extent(renderer)
        out.append((float(e.x0), float(e.y0), float(e.x1), float(e.y1)))
    return out


def any_overlap(boxes, tol=0.5) -> bool:
    """Whether two of the boxes overlap by more than ``tol`` pixels."""
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            if min(a[2], b[2]) - max(a[0], b[0]) > tol and \
                    min(a[3], b[3]) - max(a[1], b[1]) > tol:
                return True
    return False
