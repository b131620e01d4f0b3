"""Files that appear whole or not at all: write a temporary sibling, then rename it over the target.

The ground floor (no other i2sl import): the ledger's run records, the staging area's markers and
the workflow's tables all write through :func:`atomic_file`; a reader never sees a torn file,
and a failed write leaves neither a partial target nor its temporary.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Iterator
from pathlib import Path


def temp_sibling(path: Path, suffix: str = ".tmp") -> Path:
    """A fresh hidden name beside ``path`` (``.<name>.<8 hex><suffix>``): same directory, same filesystem."""
    path = Path(path)
    return path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}{suffix}")


@contextlib.contextmanager
def atomic_file(path: Path, *, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write; it replaces ``path`` only if the block succeeds.

    On an error (or Ctrl-C) the temporary is removed and ``path`` is left as it was.
    """
    path = Path(path)
    tmp = temp_sibling(path, suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str, *, fsync: bool = False) -> None:
    """Write ``text`` to ``path`` through a temporary sibling (flushed to disk first when ``fsync``)."""
    with atomic_file(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())


def compile_shared_library(compiler: list[str], source: Path, out: Path) -> str | None:
    """Compile C ``source`` into a shared library at ``out`` (``compiler``: the command and its flags,
    then ``-shared -fPIC -o <tmp> <source> -lm``) through a temporary sibling renamed over ``out``.

    Returns None, or the compiler's first three lines of errors (joined by " / ") with ``out``
    left as it was: the caller says it in its own words.
    """
    import subprocess

    out = Path(out)
    tmp = temp_sibling(out)
    res = subprocess.run([*compiler, "-shared", "-fPIC", "-o", str(tmp), str(source), "-lm"],
                         capture_output=True, text=True, check=False)
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        return " / ".join(res.stderr.strip().splitlines()[:3])
    os.replace(tmp, out)
    return None
