"""``controller=c``: the C export (:mod:`i2sl.control.export_c`) compiled for the host, via ctypes.

The code a flight controller would run, fed the follower windows the numpy runner reads, one
``i2sl_decide_batch`` call for all followers of all worlds.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import ReadingWindow
from i2sl.errors import UserError


def _define(header: Path, name: str) -> str:
    for line in header.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0] == "#define" and parts[1] == name:
            return parts[2]
    raise UserError(f"{header}: no {name} (export it again: `i2sl export format=c`)")


class CController(ReadingsController):
    """The compiled C controller behind the readings interface."""

    name = "c"

    def __init__(self, library: str | Path, header: str | Path) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.lib.i2sl_decide_batch.restype = ctypes.c_int32
        self.lib.i2sl_decide_batch.argtypes = [ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32, ctypes.c_void_p]
        header = Path(header)
        self.history = int(_define(header, "I2SL_HISTORY"))
        self.slots = int(_define(header, "I2SL_SLOTS"))
        self.vmax_ms = float(_define(header, "I2SL_VMAX_MS").rstrip("f"))
        self.floor_dbm = float(_define(header, "I2SL_FLOOR_DBM").rstrip("f"))
        self.followers = int(_define(header, "I2SL_TRAINED_FOLLOWERS"))
        self.kind = "paper" if "#define I2SL_KIND_PAPER 1" in header.read_text() else "set"

    def decide(self, slots: np.ndarray) -> np.ndarray:
        """(B, 3) float32 commands [m/s] of (B, 1 + K, H, 4) slot windows (slot 0 the leader)."""
        r = np.ascontiguousarray(slots, dtype=np.float32)
        b, s = r.shape[0], r.shape[1]
        if s > self.slots:
            raise UserError(f"{s - 1} neighbour slots: the C controller was exported for at most {self.slots - 1}")
        out = np.zeros((b, 3), np.float32)
        failed = self.lib.i2sl_decide_batch(r.ctypes.data, b, s - 1, out.ctypes.data)
        if failed:
            raise UserError(f"the C controller refused {failed} of {b} windows (neighbour count {s - 1})")
        return out

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) setpoints [m/s]: slot 0 the leader, then the other followers or the k strongest."""
        e, f, h, _, c = window.readings.shape
        if h != self.history:
            raise ValueError(f"reading window has {h} states, the model needs {self.history}")
        lead = window.leader().reshape(e * f, 1, h, c)
        nb = np.moveaxis(window.neighbours(), 2, 3).reshape(e * f, -1, h, c)  # (B, K, H, 4)
        return self.decide(np.concatenate([lead, nb], axis=1)).reshape(e, f, 3).astype(np.float64)
