"""Files written whole or not at all: a temporary beside the file takes its name when complete.

Standard library only, so the command line (an export, a trace, saved measurements) and the
services below it (measurements kept when the store refused them) share one way of writing.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO

__all__ = ["replacing"]


@contextmanager
def replacing(path: str, *, binary: bool = False) -> Iterator[tuple[IO, Callable[[], None]]]:
    """A text file (with `binary`, a bytes one: a picture) that takes `path`'s place when the block
    ends: until then it is a temporary beside it, so a full disk or an error midway leaves whatever
    was at `path` as it was.

    Yields (file, discard); after `discard()` the new file is dropped at the end instead. Raises
    OSError when the temporary cannot be made (no such directory, no permission).
    """
    import tempfile

    where = os.path.dirname(os.path.abspath(path))
    fd, part = tempfile.mkstemp(".part", f".{os.path.basename(path)}.", where, text=not binary)
    keep = [True]
    try:
        with open(fd, "wb") if binary else open(fd, "w", encoding="utf-8", newline="") as f:
            yield f, lambda: keep.clear()
            f.flush()
            os.fsync(f.fileno())
        if keep:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(part, 0o666 & ~umask)  # what open() would have given, not mkstemp's 0600
            os.replace(part, path)
    finally:
        if os.path.exists(part):
            os.unlink(part)
