"""`i2sl export iteration=i`: the iteration's model as a torch-free controller file (.npz).

The file (``models/iter<i>/controller.npz``) is flown by :mod:`i2sl.artefacts.onboard` with numpy
alone, gives the torch model's commands (tested to 1e-5 m/s on recorded windows), and is checked
against its sha256 whenever it is loaded.
"""

from __future__ import annotations

from pathlib import Path

from i2sl.artefacts.export_format import ExportRequest
from i2sl.artefacts.formats import EXPORT_FORMATS, export_format_of
from i2sl.artefacts.layout import controller_path, model_path
from i2sl.config.schema import I2SLConfig
from i2sl.errors import UserError


def export_model(source: Path, out: Path, vmax_ms: float) -> dict:
    """Export the checkpoint ``source`` to the controller file ``out``; facts about it."""
    from i2sl.artefacts.export_npz import export_net
    from i2sl.artefacts.onboard import load_onboard_net
    from i2sl.policy.checkpoint import load_checkpoint, read_header

    net, model_cfg, meta = load_checkpoint(source)
    src = {"checkpoint": str(source), "tensor_sha256": read_header(source)["tensor_sha256"],
           "iteration": meta.get("iteration"), "dataset_version": meta.get("dataset_version")}
    path = export_net(out, net, model_cfg, vmax_ms=vmax_ms, source=src)
    onboard = load_onboard_net(path)  # read back: the hash and every shape check once more
    return {"controller": str(path), "checkpoint": str(source), "model": model_cfg.name,
            "hidden": model_cfg.hidden, "layers": model_cfg.layers, "activation": model_cfg.activation,
            "parameters": onboard.parameters(), "flops_per_decision": onboard.flops(onboard.followers - 1),
            "bytes": path.stat().st_size}


def run_export(cfg: I2SLConfig) -> dict:
    """Export iteration i's controller in ``cfg.format``.

    ``npz``: ``models/iter<i>/model.safetensors`` to ``models/iter<i>/controller.npz``. ``onnx``:
    that file (written first), or with ``controller=distilled`` the distilled
    ``controller_small.npz``, to the ``.onnx`` beside it.
    """
    it = cfg.iteration.index
    small = cfg.controller == "distilled"
    fmt = export_format_of(cfg.format)
    if small and not fmt.exports_distilled:
        raise UserError(f"controller=distilled: the distilled controller is written by `i2sl distill` as .npz; "
                        f"export it to another format ({' or '.join(f'format={n}' for n, f in EXPORT_FORMATS.items() if f.exports_distilled)})")
    facts: dict = {"iteration": it, "format": cfg.format}
    npz = controller_path(cfg.paths.models, it, small=small)
    if small:
        if not npz.is_file():
            raise UserError(f"no distilled controller: {npz} is missing (run `i2sl distill iteration={it}`)")
    else:
        source = model_path(cfg.paths.models, it)
        if not source.is_file():
            raise UserError(f"no model for iteration {it}: {source} is missing (run `i2sl train iteration={it}`)")
        facts.update(export_model(source, npz, cfg.flocking.vmax_ms))
    facts.update(fmt.export(ExportRequest(controller=npz, models=Path(cfg.paths.models), iteration=it, small=small,
                                          radio=cfg.sensor.profile)))
    return facts
