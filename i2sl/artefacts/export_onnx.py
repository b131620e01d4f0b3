"""The ONNX export format: an exported controller file as one self-contained ONNX graph.

The graph is built node by node from the controller file's arrays (no torch exporter), and
computes what the numpy runner (:mod:`i2sl.artefacts.onboard`) computes, in float32:

- inputs ``leader`` (B, H, C) and ``neighbours`` (B, K, H, C): one follower's raw reading window
  per row, in the runner's layout and units (channels RSS [dBm], azimuth [rad], elevation [rad],
  valid 1/0, and with ``sensor.messages`` (C = 12) the neighbour's message and the follower's own
  state, :mod:`i2sl.contracts.readings`; h = H-1 the newest; ``neighbours`` the other followers,
  or the k strongest, never the follower itself). B and K are dynamic (K is fixed for a ``paper``
  network), C is the model's (4 or 12);
- lost or non-finite readings replaced by the lost value (sensitivity floor, zero angles and
  messages; the own state kept, a non-finite own value read as 0), angles encoded as cos/sin
  where the model was trained so, every channel standardised;
- F1 on the leader's window; F2 on each neighbour's window (``set``: pooled over the neighbours
  whose newest reading arrived: the mean of the first 3 outputs, plus under ``split`` /
  ``mean+sum`` the sum of the last 3; ``paper``: one network over the time-major concatenation);
- the sum, non-finite components set to 0, its norm bounded to ``vmax`` (paper eq. 5);
- output ``command`` (B, 3) [m/s].

The model's metadata (``metadata_props``) carries the feature layout, the swarm size it was
trained at, the radio, vmax and the source controller file's sha256.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path

import numpy as np

from i2sl.artefacts.export_format import ExportFormat, ExportRequest, net_facts
from i2sl.artefacts.layout import onnx_path
from i2sl.contracts.readings import OWN, channel_names
from i2sl.errors import UserError

OPSET = 18  # Reduce* take their axes as an input from opset 18 on
FORMAT = "i2sl-onnx-controller"


def _onnx():  # noqa: ANN202
    try:
        import onnx
        from onnx import TensorProto, helper, numpy_helper
    except ImportError:
        raise UserError("format=onnx needs the onnx package (in the lock: `make venv`)") from None
    return onnx, TensorProto, helper, numpy_helper


class _Graph:
    """A small builder: unique names, float32 constants, one node per call."""

    def __init__(self) -> None:
        _, self.tp, self.h, self.nh = _onnx()
        self.nodes: list = []
        self.inits: list = []
        self._n = 0

    def name(self, base: str) -> str:
        self._n += 1
        return f"{base}_{self._n}"

    def const(self, value: np.ndarray | float | list, base: str = "c", dtype: type = np.float32) -> str:
        n = self.name(base)
        self.inits.append(self.nh.from_array(np.asarray(value, dtype=dtype), n))
        return n

    def op(self, kind: str, *inputs: str, base: str | None = None, **attrs: object) -> str:
        out = self.name(base or kind.lower())
        self.nodes.append(self.h.make_node(kind, list(inputs), [out], **attrs))
        return out


def _activation(g: _Graph, x: str, name: str) -> str:
    if name == "relu":
        return g.op("Relu", x)
    if name == "tanh":
        return g.op("Tanh", x)
    if name == "sigmoid":
        return g.op("Sigmoid", x)
    if name == "silu":
        return g.op("Mul", x, g.op("Sigmoid", x))
    raise UserError(f"activation {name!r}: not exportable to ONNX")


def _mlp(g: _Graph, x: str, layers: list[tuple[np.ndarray, np.ndarray]], act: str, tag: str) -> str:
    """``x (..., in) @ w (in, out) + b`` per layer, the activation between layers."""
    for i, (w, b) in enumerate(layers):
        x = g.op("Add", g.op("MatMul", x, g.const(w, f"{tag}_w{i}")), g.const(b, f"{tag}_b{i}"))
        if i < len(layers) - 1:
            x = _activation(g, x, act)
    return x


def _encode(g: _Graph, r: str, net: object) -> tuple[str, str]:
    """Standardised encoding (..., C) of raw readings ``r`` (..., 4 or 12) and (...,) float 1/0 ok."""
    if net.messages:
        return _encode_messages(g, r, net)
    finite = g.op("Not", g.op("Or", g.op("IsNaN", r), g.op("IsInf", r)))  # (..., 4) bool
    valid = g.op("Greater", g.op("Gather", r, g.const(3, "valid_ch", np.int64), axis=-1), g.const(0.5))
    ok = g.op("And", g.op("Cast", g.op("ReduceMin", g.op("Cast", finite, to=g.tp.INT32),
                                          g.const([-1], "ax", np.int64), keepdims=0), to=g.tp.BOOL), valid)
    lost = g.const([net.floor_dbm, 0.0, 0.0, 0.0], "lost")
    clean = g.op("Where", g.op("Unsqueeze", ok, g.const([-1], "ax", np.int64)), r, lost)  # (..., 4)
    if net.encoding == "sincos":
        ch = [g.op("Gather", clean, g.const([c], "ch", np.int64), axis=-1) for c in range(4)]
        enc = g.op("Concat", ch[0], g.op("Cos", ch[1]), g.op("Sin", ch[1]), ch[2], ch[3], axis=-1)
    else:
        enc = clean
    enc = g.op("Div", g.op("Sub", enc, g.const(net.mean, "mean")), g.const(net.std, "std"))
    return enc, g.op("Cast", ok, to=g.tp.FLOAT)


def _encode_messages(g: _Graph, r: str, net: object) -> tuple[str, str]:
    """:func:`_encode` of 12- or 15-channel readings: the link and message channels (0..7) decide and are
    cleared when lost, the own state (8..11) and the relative filter's estimate (12..14) stay, a
    non-finite one reads 0 (features.sanitize)."""
    ax = g.const([-1], "ax", np.int64)
    cut = lambda a, b: g.op("Slice", r, g.const([a], "s", np.int64), g.const([b], "s", np.int64), ax)  # noqa: E731
    link, own = cut(0, OWN.start), cut(OWN.start, net.raw_channels)  # (..., 8), (..., 4 or 7)
    finite = g.op("Not", g.op("Or", g.op("IsNaN", link), g.op("IsInf", link)))  # (..., 8) bool
    valid = g.op("Greater", g.op("Gather", r, g.const(3, "valid_ch", np.int64), axis=-1), g.const(0.5))
    ok = g.op("And", g.op("Cast", g.op("ReduceMin", g.op("Cast", finite, to=g.tp.INT32), ax, keepdims=0),
                          to=g.tp.BOOL), valid)
    lost = g.const([net.floor_dbm] + [0.0] * (OWN.start - 1), "lost")
    clean = g.op("Where", g.op("Unsqueeze", ok, ax), link, lost)  # (..., 8)
    own = g.op("Where", g.op("Or", g.op("IsNaN", own), g.op("IsInf", own)), g.const([0.0]), own)  # (..., 4 or 7)
    if net.encoding == "sincos":
        ch = [g.op("Gather", clean, g.const([c], "ch", np.int64), axis=-1) for c in range(4)]
        msg = g.op("Slice", clean, g.const([4], "s", np.int64), g.const([OWN.start], "s", np.int64), ax)
        enc = g.op("Concat", ch[0], g.op("Cos", ch[1]), g.op("Sin", ch[1]), ch[2], ch[3], msg, own, axis=-1)
    else:
        enc = g.op("Concat", clean, own, axis=-1)
    enc = g.op("Div", g.op("Sub", enc, g.const(net.mean, "mean")), g.const(net.std, "std"))
    return enc, g.op("Cast", ok, to=g.tp.FLOAT)


def onnx_model(net: object, meta: dict, *, source_sha256: str, radio: str) -> object:
    """The ONNX ModelProto of a loaded controller (:class:`i2sl.artefacts.onboard.OnboardNet`)."""
    onnx, tp, helper, _ = _onnx()
    g = _Graph()
    h, c = net.history, net.channels
    k_dim = "neighbours" if net.kind == "set" else net.followers - 1
    raw = net.raw_channels  # 4, 12 with the messages, 15 with the relative filter
    lead_in = helper.make_tensor_value_info("leader", tp.FLOAT, ["batch", h, raw])
    nb_in = helper.make_tensor_value_info("neighbours", tp.FLOAT, ["batch", k_dim, h, raw])
    enc_lead, _ = _encode(g, "leader", net)  # (B, H, C)
    enc_nb, ok_nb = _encode(g, "neighbours", net)  # (B, K, H, C), (B, K, H)
    flat_lead = g.op("Reshape", enc_lead, g.const([0, h * c], "shape", np.int64))  # (B, H C)
    mig = _mlp(g, flat_lead, net.f1, net.activation_name, "f1")  # (B, 3)
    if net.kind == "set":
        flat_nb = g.op("Reshape", enc_nb, g.const([0, 0, h * c], "shape", np.int64))  # (B, K, H C)
        per = _mlp(g, flat_nb, net.f2, net.activation_name, "f2")  # (B, K, outputs)
        got = g.op("Gather", ok_nb, g.const(h - 1, "newest", np.int64), axis=2)  # (B, K) newest received
        got3 = g.op("Unsqueeze", got, g.const([-1], "ax", np.int64))  # (B, K, 1)
        first = g.op("Slice", per, g.const([0], "s", np.int64), g.const([3], "s", np.int64),
                     g.const([-1], "ax", np.int64))
        count = g.op("Max", g.op("ReduceSum", got3, g.const([1], "ax", np.int64), keepdims=0), g.const([1.0]))  # (B, 1)
        rey = g.op("Div", g.op("ReduceSum", g.op("Mul", first, got3), g.const([1], "ax", np.int64), keepdims=0),
                   count)  # (B, 3) mean over the received neighbours (eq. 2-3)
        if net.outputs == 6:  # split / mean+sum: the last 3 outputs add up
            last = g.op("Slice", per, g.const([3], "s", np.int64), g.const([6], "s", np.int64),
                        g.const([-1], "ax", np.int64))
            rey = g.op("Add", rey, g.op("ReduceSum", g.op("Mul", last, got3), g.const([1], "ax", np.int64),
                                        keepdims=0))
    else:  # the paper network: time-major (H, K, C) concatenation
        tm = g.op("Transpose", enc_nb, perm=[0, 2, 1, 3])
        flat = g.op("Reshape", tm, g.const([0, h * (net.followers - 1) * c], "shape", np.int64))
        rey = _mlp(g, flat, net.f2, net.activation_name, "f2")
    a = g.op("Add", mig, rey)
    bad = g.op("Or", g.op("IsNaN", a), g.op("IsInf", a))
    a = g.op("Where", bad, g.const([0.0]), a)
    norm = g.op("Sqrt", g.op("ReduceSum", g.op("Mul", a, a), g.const([-1], "ax", np.int64), keepdims=1))
    scale = g.op("Min", g.op("Div", g.const([net.vmax_ms]), g.op("Max", norm, g.const([1e-12]))), g.const([1.0]))
    g.nodes.append(helper.make_node("Mul", [a, scale], ["command"]))
    out = helper.make_tensor_value_info("command", tp.FLOAT, ["batch", 3])
    graph = helper.make_graph(g.nodes, "i2sl_controller", [lead_in, nb_in], [out], initializer=g.inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="i2sl", doc_string=__doc__.splitlines()[0])
    model.ir_version = 8  # readable by every ONNX Runtime since 1.14
    props = {"format": FORMAT, "kind": net.kind, "pooling": net.pooling, "history": str(h),
             "encoding": net.encoding, "channels": ",".join(channel_names(net.messages, net.ekf)),
             "trained_followers": str(net.followers), "floor_dbm": repr(float(net.floor_dbm)),
             "radio": radio, "vmax_ms": repr(float(net.vmax_ms)),
             "source_controller_sha256": source_sha256, "source": json.dumps(meta.get("source", {}), sort_keys=True)}
    if net.ekf:  # channels 12..14: that filter's estimates, which the firmware runs ahead of the network
        props["relative_filter"] = net.relative_filter
    helper.set_model_props(model, props)
    onnx.checker.check_model(model, full_check=True)
    return model


def export_onnx(controller: str | Path, out: str | Path, *, radio: str) -> Path:
    """Write the ONNX model of the controller file ``controller`` to ``out`` (atomic).

    Args:
        controller: an exported controller file (``i2sl export``'s ``.npz``).
        out: the ``.onnx`` file to write.
        radio: the sensor profile the model was trained with (``sensor=``), for the metadata.
    """
    from i2sl.artefacts.controller_file import load_controller_file
    from i2sl.artefacts.onboard import OnboardNet

    arrays, meta = load_controller_file(controller)
    net = OnboardNet(arrays, meta, source=str(controller))
    model = onnx_model(net, meta, source_sha256=str(meta["sha256"]), radio=radio)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        tmp.write_bytes(model.SerializeToString())
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


class OnnxFormat(ExportFormat):
    """``format=onnx``: the graph ONNX Runtime runs, beside the controller file (``controller=onnx``)."""

    def export(self, request: ExportRequest) -> dict:
        """``models/iter<i>/controller[_small].onnx``."""
        out = export_onnx(request.controller, onnx_path(request.models, request.iteration, small=request.small),
                          radio=request.radio)
        return net_facts(request.controller, out)


ONNX = OnnxFormat()
