"""The ``ps-solve`` console script: Ctrl-C while it is still importing exits 130 as well.

Importing :mod:`ps_solvers.cli` (numpy, Gymnasium, the solvers) takes a second or more; this
module imports nothing heavy (``ps_solvers/__init__`` is lazy), so the import happens inside
the ``try`` below.
"""

from __future__ import annotations

import sys


def main() -> int:
    """Runs ``ps-solve`` (:func:`ps_solvers.cli.main`); 130 if interrupted while importing."""
    try:
        from ps_solvers.cli import main as run
    except KeyboardInterrupt:
        print("ps-solve: interrupted", file=sys.stderr)
        return 130
    return run()
