"""Atomic file writes: a file appears under its final name only once it is complete.

Every file of a run directory is written through ``atomic_path``: the writer gets a temporary
name in the same folder, and the temporary file is renamed (``os.replace``, atomic on POSIX)
only if the writer returns without an exception. An interrupted run therefore leaves no
half-written file under the name of a finished one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".part" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; a run's files are ordinary files
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def save_npz(path: str | Path, **arrays: Any) -> None:
    """``numpy.savez`` through ``atomic_path``. Not compressed: a run's float arrays shrink by
    only about 18 % under deflate (the complex flight: 11.9 MB against 14.6 MB) for 1.0-1.4 s
    of CPU, a second of every run's wall time; ``numpy.load`` reads either."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def save_json(path: str | Path, data: Any) -> None:
    """Indented JSON through ``atomic_path``."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


def save_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
