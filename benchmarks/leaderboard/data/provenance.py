"""Provenance of a leaderboard directory: git commit, package versions, plug-ins' origins.

Where each plug-in solver comes from: its file's hash and the distributions it imports.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import os
import subprocess
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

from ps_solvers import nevergrad_adapter

PACKAGES = ("numpy", "gymnasium", "scipy", "cma", "policy-search-gym")
_REPO = str(Path(__file__).resolve().parents[3])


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


def _sha256(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _imported(path: str) -> set[str]:
    """The top-level names of the modules a Python file imports (absolute imports only)."""
    try:
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), filename=path)
    except (OSError, SyntaxError, ValueError):
        return set()
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    return names


def _distributions(modules: set[str]) -> dict[str, str]:
    """The installed distributions providing ``modules``, with versions (no stdlib, no unknown)."""
    provides = metadata.packages_distributions()
    out: dict[str, str] = {}
    for module in sorted(modules - set(sys.stdlib_module_names)):
        for dist in provides.get(module, ()):
            try:
                out[dist] = metadata.version(dist)
            except metadata.PackageNotFoundError:  # pragma: no cover (listed but not found)
                continue
    return out


def plugin_origin(source: str) -> dict[str, Any]:
    """Where a plug-in solver comes from, as ``run.json`` and the report header record it.

    ``file.py:ATTR``: the file's path and SHA-256 and the distributions (with versions) that
    the file imports. ``module:ATTR``: the module's name, its file's SHA-256 where it has
    one, its own distribution and those it imports. ``nevergrad:NAME``: Nevergrad's version.
    """
    module_name = source.rpartition(":")[0]
    if module_name == nevergrad_adapter.PREFIX:
        return {"module": "nevergrad", "packages": _distributions({"nevergrad"})}
    if module_name.endswith(".py"):
        path = os.path.abspath(module_name)
        doc: dict[str, Any] = {"file": module_name}
    else:
        doc = {"module": module_name}
        try:
            spec = importlib.util.find_spec(module_name)
        except (ImportError, ValueError):
            spec = None
        path = spec.origin if spec is not None and spec.origin else ""
    if not os.path.isfile(path):
        return doc
    top = {module_name.split(".")[0]} if "module" in doc else set()
    return {**doc, "sha256": _sha256(path), "packages": _distributions(_imported(path) | top)}


def plugin_origins(sources: Iterable[str | None]) -> dict[str, dict[str, Any]]:
    """:func:`plugin_origin` of every distinct plug-in source (None: a built-in, skipped)."""
    return {s: plugin_origin(s) for s in dict.fromkeys(sources) if s is not None}


def origin_text(source: str, origin: dict[str, Any]) -> str:
    """One line of the report header: ``ars.py:ARS`` (sha256 1a2b3c4d5e6f; numpy 2.1.3)."""
    parts = [f"sha256 {origin['sha256'][:12]}"] if "sha256" in origin else []
    packages = origin.get("packages", {})
    parts += [", ".join(f"{k} {v}" for k, v in packages.items()) or "no packages"]
    return f"`{source}` ({'; '.join(parts)})"
