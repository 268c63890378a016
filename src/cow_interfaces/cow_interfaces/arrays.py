"""Float64MultiArray ⇄ numpy, self-describing and checked.

Encoding (protocol version 1) of an array message on topic T with axes a_1..a_n:

* ``layout.dim[i]`` for i < n: ``label`` = ``name`` | ``name[unit]`` | ``name{f1[u1],f2[u2]}``
  optionally followed by ``;key=value`` pairs (the time axis carries ``;T=<period s>``),
  ``size`` = length of the axis, ``stride`` = product of the sizes of axes i..n (row-major);
* ``layout.dim[n]`` is the *meta* dimension, ``size`` 1, ``stride`` 1, ``label``
  ``cowsim/<version>;req=<request id>;it=<iteration>;unit=<value unit>``;
* ``layout.data_offset`` = 0, ``data`` = the values, row-major.

The meta dimension has size 1, so ``len(data)`` is the product of the real axes, and any
Float64MultiArray reader (Foxglove, rosbags) still sees a well-formed array.
"""
from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np

from cow_interfaces.errors import ContractError
from cow_interfaces.topics import ARRAY_TOPICS, PROTOCOL_VERSION, ArrayTopic, Axis

META_PREFIX = "cowsim/"


@dataclass
class ArrayMessage:
    """A decoded array message."""

    topic: str
    values: np.ndarray        # shape = axis sizes
    request_id: int
    iteration: str
    period: float | None      # cardiac period of a time axis, s
    labels: tuple

    @property
    def shape(self):
        return self.values.shape


def axis_label(axis: Axis, **extra) -> str:
    if axis.fields:
        text = axis.name + "{" + ",".join(f"{f}[{u}]" for f, u in axis.fields) + "}"
    elif axis.unit:
        text = f"{axis.name}[{axis.unit}]"
    else:
        text = axis.name
    for k, v in extra.items():
        text += f";{k}={v}"
    return text


def _split(label: str):
    head, *rest = label.split(";")
    kv = {}
    for item in rest:
        if "=" not in item:
            raise ValueError(f"bad key=value item {item!r}")
        k, v = item.split("=", 1)
        kv[k] = v
    return head, kv


def meta_label(request_id: int, iteration="", unit="") -> str:
    return f"{META_PREFIX}{PROTOCOL_VERSION};req={int(request_id)};it={iteration};unit={unit}"


def encode_layout(spec: ArrayTopic, shape, request_id: int, iteration="", period=None):
    """(labels, sizes, strides) of the message layout, meta dimension last."""
    if len(shape) != len(spec.axes):
        raise ContractError(f"topic {spec.name}: array has {len(shape)} axes, layout needs "
                            f"{len(spec.axes)} ({', '.join(a.name for a in spec.axes)})")
    labels, sizes = [], []
    for axis, n in zip(spec.axes, shape):
        extra = {"T": repr(float(period))} if (axis.name == "time" and period is not None) else {}
        if axis.fields and n != len(axis.fields):
            raise ContractError(f"topic {spec.name}: field axis needs {len(axis.fields)} "
                                f"entries, got {n}")
        labels.append(axis_label(axis, **extra))
        sizes.append(int(n))
    labels.append(meta_label(request_id, iteration, spec.unit))
    sizes.append(1)
    strides = []
    acc = 1
    for n in reversed(sizes):
        acc *= n
        strides.append(acc)
    return labels, sizes, list(reversed(strides))


def encode(topic: str, values, request_id: int, iteration="", period=None) -> ArrayMessage:
    """The message a subscriber decodes from :func:`to_msg` — built without ROS (the
    in-process transport): the same checks, the same float64 values, the same labels."""
    spec = ARRAY_TOPICS[topic]
    arr = np.array(values, dtype=np.float64, order="C")
    check_values(spec, arr)
    labels, _, _ = encode_layout(spec, arr.shape, request_id, iteration, period)
    return ArrayMessage(topic, arr, int(request_id), str(iteration),
                        None if period is None else float(period), tuple(labels))


def to_msg(topic: str, values, request_id: int, iteration="", period=None):
    """Build a std_msgs Float64MultiArray for ``topic`` (checked against the contract)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    spec = ARRAY_TOPICS[topic]
    arr = np.ascontiguousarray(values, dtype=np.float64)
    check_values(spec, arr)
    labels, sizes, strides = encode_layout(spec, arr.shape, request_id, iteration, period)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=lab, size=s, stride=st)
                      for lab, s, st in zip(labels, sizes, strides)]
    msg.layout.data_offset = 0
    buf = array.array("d")
    buf.frombytes(arr.tobytes())
    msg.data = buf          # array.array assignment is ~20x faster than from an ndarray
    return msg


def check_values(spec: ArrayTopic, arr: np.ndarray):
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise ContractError(f"topic {spec.name}: non-finite value (NaN/inf) at flat index {bad}")
    if arr.size == 0:
        return
    if spec.sign == "nonneg" and arr.min() < 0:
        raise ContractError(f"topic {spec.name}: negative value {arr.min():.6g} where values "
                            f"must be >= 0")
    if spec.sign == "positive" and arr.min() <= 0:
        raise ContractError(f"topic {spec.name}: value {arr.min():.6g} where values must be > 0")
    if spec.sign == "unit_interval" and (arr.min() < -1e-9 or arr.max() > 1 + 1e-9):
        raise ContractError(f"topic {spec.name}: value outside [0, 1] "
                            f"(min {arr.min():.6g}, max {arr.max():.6g})")


def from_msg(topic: str, msg, expect_shape=None, expect_request=None) -> ArrayMessage:
    """Decode and check a Float64MultiArray received on ``topic``.

    ``expect_shape``: tuple with None for axes of any length. ``expect_request``: an int or a
    collection of acceptable request ids. Raises ContractError naming the topic and the problem.
    """
    spec = ARRAY_TOPICS.get(topic)
    if spec is None:
        raise ContractError(f"topic {topic}: not an array topic of the cowsim contract")
    try:
        dims = list(msg.layout.dim)
        data = msg.data
    except AttributeError:
        raise ContractError(f"topic {topic}: message is not a Float64MultiArray") from None
    if not dims:
        raise ContractError(f"topic {topic}: layout has no dimensions (no meta dimension)")
    meta = dims[-1]
    if not meta.label.startswith(META_PREFIX):
        raise ContractError(f"topic {topic}: last layout dimension is not the cowsim meta "
                            f"dimension (label {meta.label!r})")
    try:
        head, kv = _split(meta.label)
        version = int(head[len(META_PREFIX):])
        request_id = int(kv["req"])
    except (ValueError, KeyError):
        raise ContractError(f"topic {topic}: unreadable meta label {meta.label!r}") from None
    if version != PROTOCOL_VERSION:
        raise ContractError(f"topic {topic}: protocol version {version}, expected "
                            f"{PROTOCOL_VERSION}")
    if kv.get("unit", "") != spec.unit:
        raise ContractError(f"topic {topic}: values in unit {kv.get('unit', '')!r}, expected "
                            f"{spec.unit!r}")
    if expect_request is not None:
        ok = (request_id == expect_request) if isinstance(expect_request, int) \
            else (request_id in expect_request)
        if not ok:
            raise ContractError(f"topic {topic}: request id {request_id} does not answer the "
                                f"pending request {expect_request}")
    axes_dims = dims[:-1]
    if len(axes_dims) != len(spec.axes):
        raise ContractError(f"topic {topic}: {len(axes_dims)} axes, expected {len(spec.axes)} "
                            f"({', '.join(a.name for a in spec.axes)})")
    shape, period = [], None
    for axis, dim in zip(spec.axes, axes_dims):
        try:
            head, akv = _split(dim.label)
        except ValueError:
            raise ContractError(f"topic {topic}: unreadable axis label {dim.label!r}") from None
        if head != axis_label(axis):
            raise ContractError(f"topic {topic}: axis label {head!r}, expected "
                                f"{axis_label(axis)!r} (name and unit)")
        if axis.name == "time":
            try:
                period = float(akv["T"])
            except (KeyError, ValueError):
                raise ContractError(f"topic {topic}: time axis without period ;T=") from None
            if not (period > 0 and np.isfinite(period)):
                raise ContractError(f"topic {topic}: time axis period {period} must be > 0")
        shape.append(int(dim.size))
    if meta.size != 1:
        raise ContractError(f"topic {topic}: meta dimension size {meta.size}, expected 1")
    n = int(np.prod(shape)) if shape else 1
    if len(data) != n or msg.layout.data_offset != 0:
        raise ContractError(f"topic {topic}: data length {len(data)} does not match layout "
                            f"{'x'.join(map(str, shape))} (offset {msg.layout.data_offset})")
    if expect_shape is not None:
        for i, (got, want) in enumerate(zip(shape, expect_shape)):
            if want is not None and got != want:
                raise ContractError(f"topic {topic}: axis '{spec.axes[i].name}' has {got} "
                                    f"entries, expected {want}")
    values = np.frombuffer(data, dtype=np.float64) if isinstance(data, (array.array, bytes)) \
        else np.asarray(data, dtype=np.float64)
    values = values.reshape(shape).copy()
    check_values(spec, values)
    return ArrayMessage(topic, values, request_id, kv.get("it", ""), period,
                        tuple(d.label for d in dims))


def time_axis(n: int, period: float) -> np.ndarray:
    """Sample times of a time axis: t_k = k·T/n, k = 0..n-1 (one periodic cycle)."""
    return np.arange(n) * (period / n)
