"""A full disk stops a run cleanly, before a write that could not finish.

HDF5 reports a write that runs out of space late or not at all: h5py raised it from a
deallocator, which swallows it, so a run went on writing NaN-filled records into a file
whose metadata claimed them (and once segfaulted); a write that did raise left the whole
file unreadable. So every output write first checks the free space of its folder and,
below what it needs plus :data:`MARGIN_BYTES`, raises :class:`DiskFullError`, a stop
(exit 3, no traceback) that leaves every file as its last complete write left it.
"""
from __future__ import annotations

import shutil
from pathlib import Path

MARGIN_BYTES = 16 * 2 ** 20


class DiskFullError(RuntimeError):
    """Too little free space in the output folder to write safely."""


def free_bytes(folder: Path) -> int:
    return shutil.disk_usage(folder).free


def ensure_space(folder: Path, need_bytes: float, what: str) -> None:
    """Raise DiskFullError unless ``folder`` has ``need_bytes`` + MARGIN_BYTES free."""
    free = free_bytes(Path(folder))
    if free < need_bytes + MARGIN_BYTES:
        raise DiskFullError(f"{free / 2 ** 20:.1f} MiB free in {folder}, too little to write {what} "
                            f"({need_bytes / 2 ** 20:.2f} MiB, with a margin of {MARGIN_BYTES / 2 ** 20:.0f} MiB): "
                            "the run stops here, every file as its last complete write left it")
