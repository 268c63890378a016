"""Deterministic distal trees (Murray's law) hung below a territory's main artery.

Each bifurcation splits the parent flow in a seeded ratio α ∈ [α_min, 1 − α_min]; by Murray's law
(r³ = Σ r_child³, flow ∝ r³) the children get radii r·α^{1/3} and r·(1 − α)^{1/3}. Lengths are
λ·r (λ = length-to-radius ratio) with a seeded ±20 % spread. Coordinates (mm) follow the parent
direction turned by ±(25–40)° so the network can be drawn; lengths are the file's values."""
from __future__ import annotations

import numpy as np

from cow_network.network import Segment, Sink


def _turn(direction, angle, axis):
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    k = np.asarray(axis, float)
    k = k - d * np.dot(k, d)
    if np.linalg.norm(k) < 1e-9:
        k = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.cross(d, [1.0, 0.0, 0.0])
    k = k / np.linalg.norm(k)
    return d * np.cos(angle) + np.cross(k, d) * np.sin(angle) + k * np.dot(k, d) * (
        1 - np.cos(angle))


def grow_tree(net_nodes, segments, sinks, root_node, root_radius, direction, generations,
              lam, territory, prefix, rng, alpha_min=0.35, e_mod=1.6e6, h_ratio=0.25,
              bend_axis=(0.0, 0.0, 1.0)):
    """Append a tree of ``generations`` bifurcation levels below ``root_node``.

    ``net_nodes``: dict id → xyz mm (appended); ``segments``/``sinks``: lists (appended).
    Returns the list of outlet node ids."""
    frontier = [(root_node, root_radius, np.asarray(direction, float), prefix)]
    outlets = []
    for g in range(generations):
        nxt = []
        for node, radius, d, name in frontier:
            alpha = rng.uniform(alpha_min, 1.0 - alpha_min)
            spread = np.radians(rng.uniform(25.0, 40.0))
            for k, frac in enumerate((alpha, 1.0 - alpha)):
                r = radius * frac ** (1.0 / 3.0)
                length = lam * r * rng.uniform(0.8, 1.2)
                dk = _turn(d, spread if k == 0 else -spread, bend_axis)
                child = f"{name}{'ab'[k]}"
                xyz = np.asarray(net_nodes[node]) + dk * length * 1e3
                net_nodes[child] = tuple(float(v) for v in xyz)
                segments.append(Segment(child, node, child, length, r, "1d", None, e_mod,
                                        h_ratio * r))
                nxt.append((child, r, dk, child))
        frontier = nxt
    for node, _, _, _ in frontier:
        sinks.append(Sink(node, territory))
        outlets.append(node)
    return outlets


def grow_tree_leaves(net_nodes, segments, sinks, root_node, root_radius, direction, leaves,
                     lam, territory, prefix, rng, alpha_min=0.35, e_mod=1.6e6, h_ratio=0.25,
                     bend_axis=(0.0, 0.0, 1.0), min_length=0.0):
    """A tree with exactly ``leaves`` outlets: split leaves breadth-first (Murray radii, seeded
    ratios, length max(λ·r, min_length)) until the count is reached. Returns the outlet ids."""
    if leaves < 1:
        raise ValueError("a tree needs at least one outlet")
    from collections import deque

    if leaves == 1:
        r = root_radius * 0.9
        child = f"{prefix}0"
        d = np.asarray(direction, float) / np.linalg.norm(direction)
        net_nodes[child] = tuple(float(v) for v in np.asarray(net_nodes[root_node])
                                 + d * lam * r * 1e3)
        segments.append(Segment(child, root_node, child, lam * r, r, "1d", None, e_mod,
                                h_ratio * r))
        sinks.append(Sink(child, territory))
        return [child]
    queue = deque([(root_node, root_radius, np.asarray(direction, float), prefix)])
    count = 1
    finished = []
    while queue:
        node, radius, d, name = queue.popleft()
        if count >= leaves:
            finished.append(node)
            continue
        count += 1                       # one leaf becomes two
        alpha = rng.uniform(alpha_min, 1.0 - alpha_min)
        spread = np.radians(rng.uniform(25.0, 40.0))
        for k, frac in enumerate((alpha, 1.0 - alpha)):
            r = radius * frac ** (1.0 / 3.0)
            length = max(lam * r * rng.uniform(0.8, 1.2), min_length)
            dk = _turn(d, spread if k == 0 else -spread, bend_axis)
            child = f"{name}{'ab'[k]}"
            net_nodes[child] = tuple(float(v) for v in np.asarray(net_nodes[node])
                                     + dk * length * 1e3)
            segments.append(Segment(child, node, child, length, r, "1d", None, e_mod,
                                    h_ratio * r))
            queue.append((child, r, dk, child))
    for node in finished:
        sinks.append(Sink(node, territory))
    return finished
