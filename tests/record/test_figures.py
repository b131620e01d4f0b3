"""The PNG figure writers: files exist, are real PNGs of the expected size, with content."""

from __future__ import annotations

import struct
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from i2sl.record import plot_distances, plot_grid, plot_trajectories
from i2sl.record.figures import DPI, FIGSIZE_IN

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) [px] from the IHDR chunk; fails unless the file is a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def _pixels(path: Path) -> np.ndarray:
    return mpimg.imread(path)


def _assert_figure(path: Path, size_in: tuple[float, float]) -> None:
    assert path.is_file()
    assert path.stat().st_size > 10_000, f"{path} only {path.stat().st_size} bytes"
    w, h = _png_size(path)
    assert (w, h) == (round(size_in[0] * DPI), round(size_in[1] * DPI))
    img = _pixels(path)[..., :3]
    # something besides white background and black text was drawn (the coloured tracks)
    coloured = (img.max(axis=-1) - img.min(axis=-1)) > 0.3
    assert coloured.mean() > 0.002


def test_trajectories(tmp_path: Path, flight_log) -> None:
    path = plot_trajectories(tmp_path / "sub" / "traj.png", flight_log, 1, title="flight 1")
    _assert_figure(path, FIGSIZE_IN)


def test_trajectories_leader_is_blue(tmp_path: Path, flight_log) -> None:
    path = plot_trajectories(tmp_path / "traj.png", flight_log, 0)
    img = _pixels(path)[..., :3]
    blue = (np.abs(img - np.array([0x1F, 0x77, 0xB4]) / 255.0).max(axis=-1) < 0.05)
    assert blue.sum() > 200  # the thick leader track


def test_distances(tmp_path: Path, flight_log) -> None:
    path = plot_distances(tmp_path / "dist.png", flight_log, 1, collision_m=0.5)
    _assert_figure(path, FIGSIZE_IN)
    img = _pixels(path)[..., :3]
    orange = (np.abs(img - np.array([0xFF, 0x7F, 0x0E]) / 255.0).max(axis=-1) < 0.05)
    blue = (np.abs(img - np.array([0x1F, 0x77, 0xB4]) / 255.0).max(axis=-1) < 0.05)
    assert orange.sum() > 100  # the d_min curve
    assert blue.sum() > 100  # the d_max curve


@pytest.mark.parametrize("kind", ["trajectory", "distances"])
def test_grid(tmp_path: Path, flight_log, kind: str) -> None:
    panels = [("iteration 1", flight_log, 0), ("iteration 2", flight_log, 1),
              ("oracle", flight_log, 0), ("baseline", flight_log, 1)]
    path = plot_grid(tmp_path / f"grid_{kind}.png", panels, kind)
    w, h = _png_size(path)
    assert w > h  # 3 columns x 2 rows
    assert path.stat().st_size > 20_000


def test_grid_rejects_bad_kind(tmp_path: Path, flight_log) -> None:
    with pytest.raises(ValueError):
        plot_grid(tmp_path / "x.png", [("a", flight_log, 0)], "heatmap")  # type: ignore[arg-type]


def test_no_pyplot_figures_left_open(tmp_path: Path, flight_log) -> None:
    import matplotlib.pyplot as plt

    before = len(plt.get_fignums())
    for k in range(3):
        plot_distances(tmp_path / f"d{k}.png", flight_log, 0)
    assert len(plt.get_fignums()) == before
