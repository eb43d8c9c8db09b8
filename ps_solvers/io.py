"""Writing results so that an interrupted write never leaves a truncated file."""

from __future__ import annotations

import json
import os
from typing import Any

__all__ = ["write_json_atomic"]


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
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        with open(tmp, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
