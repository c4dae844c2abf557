"""The run directory: where a run's files go, and the rule that nothing is overwritten silently.

``uavform run`` without ``--out`` picks a fresh ``runs/<name>-<UTC time>`` (with ``-2``, ``-3``
... if that exists). An explicit ``--out`` must not exist or be empty. ``plan`` / ``fly`` add
files to a folder only where those files do not exist yet. Every file is written atomically
(``contract.atomic``), so an interrupted run leaves only finished files under final names.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Iterable
from pathlib import Path


class RunDirError(RuntimeError):
    """The output folder would overwrite an earlier run's files."""


def fresh_run_dir(name: str, root: str | Path = "runs") -> Path:
    """A new folder ``root/<name>-<UTC time>`` that does not exist yet (created)."""
    root = Path(root)
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    base = root / f"{name}-{stamp}"
    candidate, n = base, 1
    while True:
        try:
            candidate.mkdir(parents=True, exist_ok=False)
            return candidate
        except FileExistsError:
            n += 1
            candidate = base.with_name(f"{base.name}-{n}")


def claim_dir(out: str | Path, files: Iterable[str], *, must_be_empty: bool) -> Path:
    """Create or accept ``out`` for writing ``files``; raise RunDirError if it would overwrite.

    must_be_empty: the folder must not exist or hold nothing (a whole run); otherwise only the
    named ``files`` must be absent (a stage adding its files to an earlier stage's folder).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"{out}: exists and is not a folder")
    if out.is_dir():
        if must_be_empty and any(out.iterdir()):
            raise RunDirError(
                f"{out}: already holds an earlier run; choose another --out (or leave it out for a fresh folder)"
            )
        clash = [f for f in files if (out / f).exists()]
        if clash:
            raise RunDirError(
                f"{out}: already holds {clash[0]}; refusing to overwrite it (choose another --out)"
            )
    out.mkdir(parents=True, exist_ok=True)
    return out
