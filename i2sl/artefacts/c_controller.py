"""``controller=c``: the C export (:mod:`i2sl.artefacts.export_c`) compiled for the host, via ctypes.

The code a flight controller would run, fed the follower windows the numpy runner reads, one
``i2sl_decide_batch`` call for all followers of all worlds.
"""

from __future__ import annotations

import ctypes
import os
import tempfile
from pathlib import Path

import numpy as np

from i2sl.artefacts.layout import C_HEADER, C_LIBRARY
from i2sl.artefacts.runner import ExportedRunner, check_channels, recorded_channels
from i2sl.contracts.readings import ReadingWindow
from i2sl.errors import UserError


def load_library(library: str | Path) -> ctypes.CDLL:
    """The shared library at ``library``, loaded from a private copy (deleted once loaded).

    glibc's dlopen hands back an already loaded library of the same path name, so a library
    rebuilt at a path this process loaded before (another export in the same directory, a test
    after another) would otherwise be the old code, reading windows of its own layout.
    """
    data = Path(library).read_bytes()
    fd, tmp = tempfile.mkstemp(prefix="i2sl-c-", suffix=".so")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        return ctypes.CDLL(tmp)
    finally:
        os.unlink(tmp)


def _defines(header: Path) -> dict[str, str]:
    """``#define NAME VALUE`` lines of the exported header."""
    parts = (line.split() for line in header.read_text().splitlines())
    return {p[1]: p[2] for p in parts if len(p) >= 3 and p[0] == "#define"}


class CController(ExportedRunner):
    """The compiled C controller behind the readings interface."""

    name = "c"
    what = "C controller"

    def __init__(self, library: str | Path, header: str | Path) -> None:
        self.lib = load_library(library)
        self.lib.i2sl_decide_batch.restype = ctypes.c_int32
        self.lib.i2sl_decide_batch.argtypes = [ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32, ctypes.c_void_p]
        d = _defines(Path(header))
        try:
            self.history, self.slots = int(d["I2SL_HISTORY"]), int(d["I2SL_SLOTS"])
            self.vmax_ms, self.floor_dbm = float(d["I2SL_VMAX_MS"].rstrip("f")), float(d["I2SL_FLOOR_DBM"].rstrip("f"))
            self.followers = int(d["I2SL_TRAINED_FOLLOWERS"])
            self.raw_channels = int(d["I2SL_CHANNELS"])  # 4, 12 with the messages, 15 with the relative filter
        except KeyError as exc:
            raise UserError(f"{header}: no {exc} (export it again: `i2sl export format=c`)") from None
        recorded = d.get("I2SL_RELATIVE_FILTER")
        self.messages, self.relative_filter = recorded_channels(self.raw_channels, f"{header}: I2SL_CHANNELS",
                                                                recorded.strip('"') if recorded else None)
        self.source = str(header)
        self.kind = "paper" if "I2SL_KIND_PAPER" in d else "set"
        self.baked_vmax_ms = self.vmax_ms  # the bound is in the code

    @classmethod
    def needs(cls, path: Path) -> tuple[Path, Path]:
        """The host build and the header of an export directory (a misfit names the header)."""
        return path / C_LIBRARY, path / C_HEADER

    @classmethod
    def open(cls, path: Path, *, vmax_ms: float, name: str) -> CController:
        """The host build of an export directory, its numbers read from the header."""
        lib, header = cls.needs(path)
        return cls(lib, header)

    @property
    def max_neighbours(self) -> int:
        """The most neighbour slots its entry point takes (I2SL_SLOTS - 1)."""
        return self.slots - 1

    def decide(self, slots: np.ndarray) -> np.ndarray:
        """(B, 3) float32 commands [m/s] of (B, 1 + K, H, C) slot windows (slot 0 the leader).

        The shape is checked before the C code reads the memory: C is the header's I2SL_CHANNELS.
        """
        r = np.ascontiguousarray(slots, dtype=np.float32)
        check_channels(r, self.raw_channels, self.source, self.messages, self.relative_filter is not None)
        if r.ndim != 4 or r.shape[2] != self.history:
            raise UserError(f"windows of shape {r.shape}: the C controller takes (B, 1 + K, {self.history}, "
                            f"{self.raw_channels})")
        b, s = r.shape[0], r.shape[1]
        if s > self.slots:
            raise UserError(f"{s - 1} neighbour slots: the C controller was exported for at most {self.slots - 1}")
        out = np.zeros((b, 3), np.float32)
        failed = self.lib.i2sl_decide_batch(r.ctypes.data, b, s - 1, out.ctypes.data)
        if failed:
            raise UserError(f"the C controller refused {failed} of {b} windows (neighbour count {s - 1})")
        return out

    def decide_window(self, window: ReadingWindow) -> np.ndarray:
        """(E * F, 3) setpoints [m/s]: slot 0 the leader, then the other followers or the k strongest."""
        return self.decide(window.slots())
