"""The source's claims under readings of the results.

The claims (:mod:`.claims`) compare plain solver labels (``DMD``, ``ADMD-1``, ...). A *reading*
says which result rows stand for those labels: the tuned preset's ``DMD[full]`` is ``DMD`` in the
reading ``tuned full``, its ``DMD[rank]`` is ``DMD`` in ``tuned rank``, and the full preset's
plain labels form the ``thesis table`` reading (another directory, passed as ``reference``).
Each reading's rows are relabelled and tested like any preset's (:func:`.claims.evaluate_claims`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from benchmarks.leaderboard.analysis.claims import Claim, Line, evaluate_claims, untested
from benchmarks.leaderboard.data.model import Label, Row, task_title


@dataclasses.dataclass(frozen=True)
class Reading:
    """Which result labels stand for the plain solver labels of the claims."""

    name: str
    keeps: Callable[[Label], bool]
    """Whether a label stands for its solver in this reading (others are left out)."""
    description: str
    tested: tuple[int, ...] = (1, 2, 3, 4, 5)
    """The claims this reading tests; the others are :attr:`untested`."""
    untested: str = ""
    """The verdict of the claims it does not test."""

    def plain(self, label: Label) -> Label | None:
        """The plain label that ``label`` reads as, or None if this reading leaves it out."""
        return Label(label.solver) if self.keeps(label) else None


def _tuned(reading: str) -> Callable[[Label], bool]:
    """Labels ``S[reading]``, and plain ``S`` (PGPE, CMA-ES: one reading each)."""
    return lambda lab: lab.reading in (None, reading) and not lab.overrides and not lab.crn


THESIS = Reading(
    "thesis table",
    lambda lab: lab.plain,
    "the plain labels of the full preset's rows (the source's hyperparameters), from the "
    "directory given by `--compare`",
)
FULL, DIAGONAL = (
    Reading(
        f"tuned {cov}",
        _tuned(cov),
        f"`S[{cov}]` read as `S`, plus PGPE and CMA-ES (one reading each, shared by full and "
        "diagonal)",
    )
    for cov in ("full", "diagonal")
)
RANK = Reading(
    "tuned rank",
    lambda lab: lab.reading == "rank" and not lab.overrides and not lab.crn,
    "`DMD[rank]`, `ADMD-1[rank]`, `ADMD-2[rank]` read as `DMD`, `ADMD-1`, `ADMD-2`; only the "
    "claims comparing DMD with ADMD (1-3)",
    (1, 2, 3),
    "not tested (no REPS/PGPE in the rank reading)",
)
TUNED_CRN = Reading(
    "tuned + CRN",
    lambda lab: bool(lab.crn),
    "`S+CRN` and `S[reading]+CRN` (each solver once per task, with its best tuned reading) read "
    "as `S`",
)
TUNED = (THESIS, FULL, DIAGONAL, RANK)
"""The readings of the tuned preset's report (``thesis table`` from the reference rows)."""
NO_REFERENCE = "not tested (no thesis-table results given)"
AMBIGUOUS = "not tested (ambiguous labels)"


def relabel(rows: Sequence[Row], reading: Reading) -> list[Row]:
    """The rows that ``reading`` keeps, each with its plain label.

    Raises:
        ValueError: two labels of one task read as the same plain label.
    """
    out: list[Row] = []
    seen: dict[tuple[str, Label], Label] = {}
    for r in rows:
        plain = reading.plain(r.label)
        if plain is None:
            continue
        first = seen.setdefault((r.task, plain), r.label)
        if first != r.label:
            raise ValueError(
                f"{first} and {r.label} on {task_title(r.task)} both read "
                f"as {plain} in the reading {reading.name}"
            )
        out.append(dataclasses.replace(r, label=plain))
    return out


def evaluate(reading: Reading, rows: Sequence[Row] | None) -> list[Claim]:
    """The five claims under ``reading``; ``rows`` None: no results given (none tested)."""
    if rows is None:
        return untested(NO_REFERENCE, "pass `--compare DIR` with the full preset's directory")
    try:
        kept = relabel(rows, reading)
    except ValueError as err:
        return untested(AMBIGUOUS, str(err))
    found = evaluate_claims(kept)
    why = f"the {reading.name} reading tests claims {', '.join(map(str, reading.tested))} only"
    return [
        c
        if c.number in reading.tested
        else Claim(c.number, c.statement, (Line("source", "", "", reading.untested, why),))
        for c in found
    ]
