"""Explicit randomness: every generator derives from the root seed, keyed by its purpose."""

from __future__ import annotations

import zlib

import numpy as np


def derive_rng(seed: int, *purpose: str | int) -> np.random.Generator:
    """A generator for ``purpose`` under root ``seed`` (stable across runs and machines).

    The purpose path (e.g. ``("collect", "shard", 3)``) becomes the SeedSequence spawn key, so
    streams for different purposes are independent and adding one never shifts another.
    """
    key = tuple(p if isinstance(p, int) else zlib.crc32(p.encode()) for p in purpose)
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=key))
