"""Provenance of a leaderboard directory: the git commit and the installed package versions."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

PACKAGES = ("numpy", "gymnasium", "scipy", "cma", "policy-search-gym")
_REPO = str(Path(__file__).resolve().parents[2])


def git_commit(where: str = _REPO) -> str:
    """``git rev-parse HEAD`` in ``where`` (default: this repository), or "unknown"."""
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, check=True
        )
        return res.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def versions() -> dict[str, str]:
    """Installed versions of :data:`PACKAGES` ("missing" if not installed)."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out
