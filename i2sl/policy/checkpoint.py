"""Self-describing checkpoints without pickle: safetensors weights + JSON metadata in one file."""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from i2sl.errors import UserError
from i2sl.policy.config import ModelConfig
from i2sl.policy.features import FeatureLayout
from i2sl.policy.models import I2SLNet

CHECKPOINT_FORMAT = "i2sl-checkpoint/1"


def save_checkpoint(path: Path, net: I2SLNet, model_cfg: ModelConfig, meta: dict) -> Path:
    """Write weights, normalisation and metadata atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {
        "format": CHECKPOINT_FORMAT,
        "model": json.dumps(model_cfg.__dict__),
        "layout": json.dumps(net.layout.to_dict()),
        "meta": json.dumps(meta, default=str),
    }
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tensors = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    header["tensor_sha256"] = tensor_hash(tensors)
    save_file(tensors, str(tmp), metadata=header)
    os.replace(tmp, path)
    return path


def tensor_hash(tensors: dict[str, torch.Tensor]) -> str:
    """sha256 over tensor names, dtypes, shapes and bytes (sorted by name)."""
    h = hashlib.sha256()
    for k in sorted(tensors):
        t = tensors[k].detach().contiguous().cpu()
        h.update(f"{k}|{t.dtype}|{tuple(t.shape)}\n".encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def verify_checkpoint(path: Path) -> list[str]:
    """Problems of a checkpoint file: unreadable, foreign, or weights that do not match their hash."""
    try:
        read_header(path)
        from safetensors import safe_open

        with safe_open(str(path), framework="pt") as fh:
            recorded = (fh.metadata() or {}).get("tensor_sha256")
        tensors = load_file(str(path))
    except UserError as exc:
        return [str(exc)]
    except (SafetensorError, OSError, ValueError) as exc:
        return [f"{path}: cannot read weights ({exc})"]
    if recorded is None:
        return [f"{path}: no tensor hash recorded"]
    if tensor_hash(tensors) != recorded:
        return [f"{path}: weights do not match the recorded hash (file changed or damaged)"]
    return []


def read_header(path: Path) -> dict:
    """The JSON metadata of a checkpoint (model config, layout, meta), refusing foreign files."""
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise UserError(f"model file not found: {path}")
    try:
        with safe_open(str(path), framework="pt") as fh:
            header = fh.metadata() or {}
    except (SafetensorError, OSError, ValueError) as exc:
        raise UserError(f"{path}: not a readable i2sl checkpoint ({exc})") from None
    if header.get("format") != CHECKPOINT_FORMAT:
        raise UserError(f"{path}: not an i2sl checkpoint (format {header.get('format')!r})")
    try:
        out = {k: json.loads(header[k]) for k in ("model", "layout", "meta")}
        out["tensor_sha256"] = header.get("tensor_sha256")
        return out
    except (KeyError, json.JSONDecodeError):
        raise UserError(f"{path}: checkpoint metadata is damaged") from None


def _layout_fields(head: dict) -> dict:
    """The header's layout; a relative-filter model saved before its layout named the filter takes
    the name from its training config (``sensor.relative_filter``, absent before the Gaussian sum: ekf)."""
    layout = dict(head["layout"])
    if layout.get("ekf") and "relative_filter" not in layout:
        sensor = (head.get("meta") or {}).get("config", {}).get("sensor", {})
        layout["relative_filter"] = str(sensor.get("relative_filter", "ekf")) if isinstance(sensor, dict) else "ekf"
    return layout


def load_checkpoint(path: Path) -> tuple[I2SLNet, ModelConfig, dict]:
    """Rebuild the network exactly; extra or missing tensors are refused."""
    head = read_header(path)
    model_cfg = ModelConfig(**head["model"])
    layout = FeatureLayout(**_layout_fields(head))
    net = I2SLNet(model_cfg, layout)
    try:
        tensors = load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise UserError(f"{path}: cannot read weights ({exc})") from None
    expected = net.state_dict()
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise UserError(f"{path}: checkpoint tensors do not match the model (missing {missing}, extra {extra})")
    for k, v in tensors.items():
        if v.shape != expected[k].shape:
            raise UserError(f"{path}: tensor {k} has shape {tuple(v.shape)}, expected {tuple(expected[k].shape)}")
    if tensor_hash(tensors) != head.get("tensor_sha256"):
        raise UserError(f"{path}: weights do not match the checkpoint's recorded hash (file changed or damaged)")
    net.load_state_dict(tensors, strict=True)
    net.eval()
    return net, model_cfg, head["meta"]
