"""`i2sl verify PATH`: a dataset version or a checkpoint against its recorded hashes."""

from __future__ import annotations

from pathlib import Path

from i2sl.data.reading import verify
from i2sl.errors import UserError


def verify_path(path: Path) -> list[str]:
    """Problems found (empty: intact)."""
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such file or directory")
    if path.is_file() and path.suffix == ".safetensors":
        from i2sl.policy.checkpoint import verify_checkpoint

        return verify_checkpoint(path)
    return verify(path)
