"""``controller=onnx``: an exported ONNX controller flown through ONNX Runtime (no torch).

The companion-computer path: the same graph a drone's ONNX Runtime would run
(:mod:`i2sl.artefacts.export_onnx`), fed the follower windows the numpy runner reads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i2sl.artefacts.export_onnx import FORMAT
from i2sl.artefacts.runner import ExportedRunner, check_channels, recorded_channels
from i2sl.contracts.readings import ReadingWindow, channel_names
from i2sl.errors import UserError


class OnnxController(ExportedRunner):
    """An ONNX controller behind the readings interface: one ``session.run`` for all followers."""

    name = "onnx"
    what = "ONNX controller"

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
        self.baked_vmax_ms = self.vmax_ms  # the bound is in the graph
        self.raw_channels = len(self.meta.get("channels", ",".join(channel_names(False))).split(","))  # 4, 12 or 15
        self.messages, self.relative_filter = recorded_channels(self.raw_channels, path, self.meta.get("relative_filter"))
        self.source = str(path)

    @classmethod
    def open(cls, path: Path, *, vmax_ms: float, name: str) -> OnnxController:
        """The runner of an ``.onnx`` export (its i2sl metadata checked)."""
        return cls(path)

    def decide(self, leader: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
        """(B, 3) float32 commands [m/s] of (B, H, C) leader and (B, K, H, C) neighbour windows."""
        ekf = self.relative_filter is not None
        check_channels(leader, self.raw_channels, self.source, self.messages, ekf)
        check_channels(neighbours, self.raw_channels, self.source, self.messages, ekf)
        return self.session.run(["command"], {"leader": np.ascontiguousarray(leader, dtype=np.float32),
                                              "neighbours": np.ascontiguousarray(neighbours, dtype=np.float32)})[0]

    def decide_window(self, window: ReadingWindow) -> np.ndarray:
        """(E * F, 3) setpoints [m/s], finite and bounded by the exported vmax."""
        return self.decide(*window.rows())
