"""Writing results so that an interrupted write never leaves a truncated file."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from typing import IO, Any

__all__ = ["atomic_open", "write_json_atomic"]


@contextlib.contextmanager
def atomic_open(path: str, mode: str = "w") -> Iterator[IO[Any]]:
    """A file that replaces ``path`` when the block ends, or leaves nothing if it raises.

    Written to a temporary file in the same folder, flushed and fsynced, then renamed over
    ``path`` (``os.replace``): a reader sees the old file or the complete new one.
    """
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        with open(tmp, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json_atomic(path: str, doc: Any, indent: int = 1) -> None:
    """Writes ``doc`` as JSON to ``path`` atomically.

    The text goes to a temporary file in the same folder, is flushed and fsynced, then renamed
    over ``path`` (``os.replace``): a reader sees the old file or the complete new one, never a
    torn one, and a failed write (e.g. an unserializable value) leaves no temporary file.

    Raises:
        TypeError: ``doc`` is not JSON-serializable (nothing is written).
        OSError: the folder is missing or not writable.
    """
    text = json.dumps(doc, indent=indent) + "\n"
    with atomic_open(path) as f:
        f.write(text)
