"""Where checkpoints live (no torch import, so the data side can check for a model cheaply)."""

from __future__ import annotations

from pathlib import Path

MODEL_FILE = "model.safetensors"


def model_path(models_dir: str | Path, iteration: int) -> Path:
    """Where the model of an iteration lives: ``<models>/iter<i>/model.safetensors``."""
    return Path(models_dir) / f"iter{iteration}" / MODEL_FILE
