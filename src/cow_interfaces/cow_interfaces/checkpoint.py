"""Checkpoint files of a run (``cow run --resume``; docs/reliability.md).

A checkpoint is a nested mapping whose leaves are numpy arrays, numbers, strings, booleans,
None or lists of those. It is written as one ``.npz`` (arrays under their slash-joined path,
everything else as JSON text in ``__tree__``), to a temporary name and renamed into place, so
a file is either complete or absent; it is read with ``allow_pickle=False`` (no code runs).
Floats round-trip exactly (numpy keeps the bits, JSON writes ``repr``)."""
from __future__ import annotations

import json
import os

import numpy as np

from cow_interfaces.errors import ConfigError

FORMAT = "cowsim.checkpoint/1"
ARRAY = "__array__"


def _split(tree, prefix, arrays):
    if isinstance(tree, np.ndarray):
        arrays[prefix] = tree
        return {ARRAY: prefix}
    if isinstance(tree, dict):
        return {str(k): _split(v, f"{prefix}/{k}", arrays) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_split(v, f"{prefix}/{i}", arrays) for i, v in enumerate(tree)]
    if isinstance(tree, np.generic):
        return tree.item()
    if tree is None or isinstance(tree, (bool, int, float, str)):
        return tree
    raise TypeError(f"checkpoint: cannot store a {type(tree).__name__} at {prefix}")


def _join(tree, arrays):
    if isinstance(tree, dict):
        if set(tree) == {ARRAY}:
            return arrays[tree[ARRAY]]
        return {k: _join(v, arrays) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_join(v, arrays) for v in tree]
    return tree


def save(path: str, tree: dict) -> str:
    arrays = {}
    meta = {"format": FORMAT, "tree": _split(tree, "", arrays)}
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        np.savez(f, __tree__=np.array(json.dumps(meta, allow_nan=True)),
                 **{k.lstrip("/").replace("/", "|"): v for k, v in arrays.items()})
    os.replace(tmp, path)
    return path


def load(path: str) -> dict:
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__tree__"]))
            arrays = {"/" + k.replace("|", "/"): z[k] for k in z.files if k != "__tree__"}
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"{path}: not a readable cowsim checkpoint ({exc})") from None
    if meta.get("format") != FORMAT:
        raise ConfigError(f"{path}: checkpoint format {meta.get('format')!r}, expected {FORMAT}")
    return _join(meta["tree"], arrays)
