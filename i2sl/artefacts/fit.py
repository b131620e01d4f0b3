"""The one fit check: may a trained model (any form: checkpoint, npz, ONNX, C) fly this swarm and radio?

Every loader of a model asks :func:`refuse_unfit` with what the model was trained or exported
for and what the run configures, so the same misfit is refused with the same line everywhere.

Beside it, what is a warning and not a refusal: :func:`trained_radio_note` says when a run flies
a model-based controller under another radio than the one its model was trained under (another
``sensor=`` profile, or the same profile with other numbers). Flying under another radio is a
fair robustness test, but the user should know it is one; the commands print the note as one
line and record it (``trained_radio`` in metrics.json / summary.json).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i2sl.contracts.readings import refuse_channels
from i2sl.errors import UserError

MODEL_CONTROLLERS = ("learned", "exported", "distilled", "onnx", "c")  # controllers made from models/iter<i>


def refuse_unfit(path: str | Path, kind: str, trained_followers: int, trained_floor_dbm: float, *, followers: int,
                 floor_dbm: float, baked_vmax_ms: float | None = None, vmax_ms: float | None = None,
                 k_strongest: int | None = None, trained_messages: bool = False,
                 messages: bool | None = None, trained_filter: str | None = None,
                 relative_filter: str | None = None) -> None:
    """Refuse a model that cannot fly this swarm and radio.

    Args:
        path: the model's file or directory (named in the message).
        kind: ``model.name`` it was trained with: ``paper`` (a fixed input size) or ``set``.
        trained_followers: the swarm size it was trained for.
        trained_floor_dbm: the sensor sensitivity it was trained with [dBm] (lost readings carry it).
        followers: ``swarm.followers`` of this run.
        floor_dbm: ``sensor.sensitivity_dbm`` of this run [dBm].
        baked_vmax_ms: for a format with the bound in its code (ONNX, C), that bound [m/s].
        vmax_ms: ``flocking.vmax_ms`` of this run [m/s] (checked against ``baked_vmax_ms``).
        k_strongest: ``sensor.k_strongest`` of this run, where the loader checks it (the checkpoint's).
        trained_messages: the model reads the 8 message and own-state channels (``sensor.messages``).
        messages: ``sensor.messages`` of this run (None: not checked here, nor the filter).
        trained_filter: the relative filter whose channels the model reads (``sensor.relative_filter``
            of its training run, with ``sensor.relative_ekf``), None when it reads none.
        relative_filter: the same of this run (checked with ``messages``).

    Raises:
        UserError: another vmax than the one built in; a ``paper`` network of another swarm size, or
            under the k strongest readings; another sensor sensitivity.
    """
    if baked_vmax_ms is not None and vmax_ms is not None and not np.isclose(baked_vmax_ms, vmax_ms):
        raise UserError(f"{path}: exported with the bound vmax {baked_vmax_ms} m/s built in, this run's "
                        f"flocking.vmax_ms is {vmax_ms} (export it again)")
    if kind == "paper" and trained_followers != followers:
        raise UserError(f"{path}: a model=paper network trained for {trained_followers} followers cannot fly "
                        f"swarm.followers={followers} (its input size is fixed; model=set generalises)")
    if kind == "paper" and k_strongest:
        raise UserError(f"sensor.k_strongest={k_strongest}: a model=paper network ({path}) reads every "
                        "follower in id order; the k strongest neighbours need model=set")
    if messages is not None and trained_messages != messages:
        raise UserError(refuse_channels(path, trained_messages))
    if messages is not None and trained_filter != relative_filter:
        raise UserError(refuse_filter(path, trained_filter, relative_filter))
    if trained_floor_dbm != floor_dbm:
        raise UserError(f"{path}: trained with sensor sensitivity {trained_floor_dbm} dBm, "
                        f"this run's sensor.sensitivity_dbm is {floor_dbm}")


def _flat(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _same(a: object, b: object) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return float(a) == float(b)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def trained_radio_note(path: str | Path, trained: dict | None, flown: dict) -> dict | None:
    """The note when the model ``path`` was trained under another radio than this run's, else None.

    Args:
        path: the model file (named in the message).
        trained: the ``sensor`` config the model was trained under, as a nested dict (its
            checkpoint's metadata); None when the model does not record it (no note).
        flown: this run's ``sensor`` config as a nested dict (``dataclasses.asdict(cfg.sensor)``).

    Returns:
        ``{"trained": profile, "flown": profile, "differs": [keys], "model": path, "message": line}``.
    """
    if not isinstance(trained, dict):
        return None
    a, b = _flat(trained), _flat(flown)
    differs = sorted(k for k in set(a) | set(b) if k != "profile" and not _same(a.get(k), b.get(k)))
    if not differs and a.get("profile") == b.get("profile"):
        return None
    t_name, f_name = str(a.get("profile")), str(b.get("profile"))
    detail = "" if t_name != f_name else (" with other numbers: " + ", ".join(
        f"sensor.{k} {a.get(k)} -> {b.get(k)}" for k in differs[:3]) + (", ..." if len(differs) > 3 else ""))
    msg = (f"warning: the model {path} was trained under sensor={t_name}; this run flies sensor={f_name}{detail} "
           "(a robustness test, not the radio it learned)")
    return {"trained": t_name, "flown": f_name, "differs": differs, "model": str(path), "message": msg}


def refuse_filter(path: str | Path, trained: str | None, flown: str | None) -> str:
    """The line refusing a model whose relative-filter channels (12..14) this run fills otherwise or not at all."""
    if trained is None:
        return (f"{path}: the model reads no relative filter's estimates; this run's readings carry "
                f"sensor.relative_filter={flown}'s: fly it with sensor.relative_ekf=false")
    return (f"{path}: the model reads the estimates of sensor.relative_filter={trained} (channels 12..14); this run "
            + (f"fills them with {flown}'s" if flown else "has none") +
            f": fly it with sensor.relative_ekf=true sensor.relative_filter={trained}")
