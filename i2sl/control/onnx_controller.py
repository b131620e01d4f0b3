"""``controller=onnx``: an exported ONNX controller flown through ONNX Runtime (no torch).

The companion-computer path: the same graph a drone's ONNX Runtime would run
(:mod:`i2sl.control.export_onnx`), fed the follower windows the numpy runner reads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow
from i2sl.control.export_onnx import FORMAT
from i2sl.control.onboard import refuse_unfit
from i2sl.errors import UserError


class OnnxController(ReadingsController):
    """An ONNX controller behind the readings interface: one ``session.run`` for all followers."""

    name = "onnx"

    def __init__(self, path: str | Path, *, threads: int = 1) -> None:
        try:
            import onnxruntime as ort
        except ImportError:
            raise UserError("controller=onnx needs onnxruntime (in the lock: `make venv`)") from None
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # noqa: BLE001 - ORT raises its own exception types
            raise UserError(f"{path}: not a loadable ONNX model ({str(exc).splitlines()[0]})") from None
        self.meta = dict(self.session.get_modelmeta().custom_metadata_map)
        if self.meta.get("format") != FORMAT:
            raise UserError(f"{path}: not an i2sl ONNX controller (export it with `i2sl export format=onnx`)")
        self.history = int(self.meta["history"])
        self.kind = self.meta["kind"]
        self.followers = int(self.meta["trained_followers"])
        self.floor_dbm = float(self.meta["floor_dbm"])
        self.vmax_ms = float(self.meta["vmax_ms"])

    def decide(self, leader: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
        """(B, 3) float32 commands [m/s] of (B, H, 4) leader and (B, K, H, 4) neighbour windows."""
        return self.session.run(["command"], {"leader": np.ascontiguousarray(leader, dtype=np.float32),
                                              "neighbours": np.ascontiguousarray(neighbours, dtype=np.float32)})[0]

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) setpoints [m/s], finite and bounded by the exported vmax."""
        e, f, h = window.readings.shape[:3]
        if h != self.history:
            raise ValueError(f"reading window has {h} states, the model needs {self.history}")
        return self.decide(*window.rows()).reshape(e, f, 3).astype(np.float64)


def load_onnx_controller(path: str | Path, *, vmax_ms: float, followers: int, floor_dbm: float,
                         hint: str) -> OnnxController:
    """An :class:`OnnxController` from ``path``, refusing one that cannot fly this swarm as configured.

    Raises:
        UserError: a missing or foreign file; a ``paper`` network of another swarm size; another
            sensor sensitivity or vmax than the ones it was exported with (both are in the graph).
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"no ONNX controller: {path} is missing (run `{hint}`)")
    ctrl = OnnxController(path)
    refuse_unfit(path, ctrl.kind, ctrl.followers, ctrl.floor_dbm, followers=followers, floor_dbm=floor_dbm,
                 baked_vmax_ms=ctrl.vmax_ms, vmax_ms=vmax_ms)
    return ctrl
