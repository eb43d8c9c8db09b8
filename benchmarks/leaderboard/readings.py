"""The claims section of ``leaderboard.md``: the source's claims under readings of the results.

The claims (:mod:`.claims`) compare plain solver labels (``DMD``, ``ADMD-1``, ...). A *reading*
says which result rows stand for those labels: the tuned preset's ``DMD[full]`` is ``DMD`` in the
reading ``tuned full``, its ``DMD[rank]`` is ``DMD`` in ``tuned rank``, and the full preset's
plain labels form the ``thesis table`` reading (another directory, passed as ``reference``).
Each reading's rows are relabelled and tested like any preset's (:func:`.claims.evaluate_claims`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

from benchmarks.leaderboard.claims import ALPHA, CLAIMS, MIN_SEEDS, Claim, evaluate_claims

PLAIN = r"(?P<solver>[^\[\]+]+)"
"""A plain solver label (no overrides, no ``+CRN``), captured as ``solver``."""


@dataclasses.dataclass(frozen=True)
class Reading:
    """Which result labels stand for the plain solver labels of the claims."""

    name: str
    pattern: str
    """A label that fully matches this regex reads as its group ``solver``; others are left out."""
    description: str
    tested: tuple[int, ...] = (1, 2, 3, 4, 5)
    """The claims this reading tests; the others are :attr:`untested`."""
    untested: str = ""
    """The verdict of the claims it does not test."""

    def plain(self, label: str) -> str | None:
        """The plain label that ``label`` reads as, or None if this reading leaves it out."""
        m = re.fullmatch(self.pattern, label)
        return m["solver"] if m else None


THESIS = Reading(
    "thesis table",
    PLAIN,
    "the plain labels of the full preset's rows (the source's hyperparameters), from the "
    "directory given by `--compare`",
)
FULL, DIAGONAL = (
    Reading(
        f"tuned {cov}",
        rf"{PLAIN}(\[{cov}\])?",
        f"`S[{cov}]` read as `S`, plus PGPE and CMA-ES (one reading each, shared by full and "
        "diagonal)",
    )
    for cov in ("full", "diagonal")
)
RANK = Reading(
    "tuned rank",
    rf"{PLAIN}\[rank\]",
    "`DMD[rank]`, `ADMD-1[rank]`, `ADMD-2[rank]` read as `DMD`, `ADMD-1`, `ADMD-2`; only the "
    "claims comparing DMD with ADMD (1-3)",
    (1, 2, 3),
    "not tested (no REPS/PGPE in the rank reading)",
)
TUNED_CRN = Reading(
    "tuned + CRN",
    rf"{PLAIN}(\[[^\]]*\])?\+CRN",
    "`S+CRN` and `S[reading]+CRN` (each solver once per task, with its best tuned reading) read "
    "as `S`",
)
TUNED = (THESIS, FULL, DIAGONAL, RANK)
"""The readings of the tuned preset's report (``thesis table`` from the reference rows)."""
NO_REFERENCE = "not tested (no thesis-table results given)"
AMBIGUOUS = "not tested (ambiguous labels)"


def relabel(rows: list[dict[str, Any]], reading: Reading) -> list[dict[str, Any]]:
    """The rows that ``reading`` keeps, each with its plain label.

    Raises:
        ValueError: two labels of one task read as the same plain label.
    """
    out: list[dict[str, Any]] = []
    seen: dict[tuple[str, str], str] = {}
    for r in rows:
        plain = reading.plain(r["label"])
        if plain is None:
            continue
        first = seen.setdefault((r["task"], plain), r["label"])
        if first != r["label"]:
            raise ValueError(
                f"{first} and {r['label']} on {r['task'].removeprefix('ps_envs/')} both read "
                f"as {plain} in the reading {reading.name}"
            )
        out.append({**r, "label": plain})
    return out


def _untested(verdict: str, evidence: str) -> list[Claim]:
    return [Claim(i, s, rule, verdict, evidence) for i, (s, rule) in enumerate(CLAIMS, 1)]


def evaluate(reading: Reading, rows: list[dict[str, Any]] | None) -> list[Claim]:
    """The five claims under ``reading``; ``rows`` None: no results given (none tested)."""
    if rows is None:
        return _untested(NO_REFERENCE, "pass `--compare DIR` with the full preset's directory")
    try:
        kept = relabel(rows, reading)
    except ValueError as err:
        return _untested(AMBIGUOUS, str(err))
    found = evaluate_claims(kept)
    why = f"the {reading.name} reading tests claims {', '.join(map(str, reading.tested))} only"
    return [
        c
        if c.number in reading.tested
        else Claim(c.number, c.statement, c.rule, reading.untested, why)
        for c in found
    ]


def num(x: float | None, lo: float | None = None, hi: float | None = None) -> str:
    """``x`` (4 digits), with its interval ``[lo, hi]`` when both edges are finite numbers."""
    if x is None or x != x:
        return "-"
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return f"{x:.4g}"
    return f"{x:.4g} [{lo:.3g}, {hi:.3g}]"


CLAIMS_INTRO = (
    "Final returns (claim 3: final LQR gaps) over seeds. Each comparison gives its effect size, "
    "the difference of the means (first minus second) with its two-sided 95% Welch interval (per "
    "comparison, not adjusted), and the Welch p-value with the rule's alternative, Holm-adjusted "
    "over the comparisons of the claim; verdicts read the Holm-adjusted p at alpha "
    f"{ALPHA}. A verdict needs >= {MIN_SEEDS} seeds for every label the claim compares."
)


def claim_md(c: Claim, level: str = "###", rule: bool = True) -> list[str]:
    """One claim: heading with the verdict, its rule (if ``rule``), the result, the comparisons."""
    lines = [f"{level} {c.number}. {c.statement} **{c.verdict}**", ""]
    lines += [f"Rule: {c.rule}.", ""] if rule else []
    lines += [f"Result: {c.evidence}.", ""]
    if not c.comparisons:
        return lines
    tested = any(x.p == x.p for x in c.comparisons)
    what = "difference of means" if tested else "difference of mean final gaps"
    head = f"| task | comparison | {what} (95% Welch CI) |" + " p | Holm p |" * tested
    lines += [head, "|---" * (head.count("|") - 1) + "|"]
    for x in c.comparisons:
        p = f" {x.p:.3g} | {x.p_holm:.3g} |" if tested else ""
        diff = num(x.diff, x.low, x.high)
        lines.append(f"| {x.task.removeprefix('ps_envs/')} | {x.first} - {x.second} | {diff} |{p}")
    return [*lines, ""]


def plain_section(rows: list[dict[str, Any]]) -> list[str]:
    """The claims on the rows' plain labels (every preset but tuned and crn)."""
    lines = ["## Claims", "", CLAIMS_INTRO, ""]
    for c in evaluate_claims(rows):
        lines += claim_md(c)
    return lines


def summary(found: dict[str, list[Claim]]) -> list[str]:
    """The table claim x reading -> verdict (``found``: reading name -> its five claims)."""
    head = "| claim | " + " | ".join(found) + " |"
    lines = [head, "|---" * (len(found) + 1) + "|"]
    for i, (statement, _) in enumerate(CLAIMS):
        cells = " | ".join(claims[i].verdict for claims in found.values())
        lines.append(f"| {i + 1}. {statement} | {cells} |")
    return lines


def readings_section(
    readings: tuple[Reading, ...],
    rows: list[dict[str, Any]],
    reference: list[dict[str, Any]] | None,
    note: str = "",
) -> list[str]:
    """The claims under each reading: summary table, the rules once, then reading by reading.

    :data:`THESIS` reads ``reference`` (None: not tested), every other reading ``rows``.
    """
    found = {r.name: evaluate(r, reference if r is THESIS else rows) for r in readings}
    lines = ["## Claims", "", CLAIMS_INTRO, "", *([note, ""] if note else [])]
    lines += ["Readings (which result labels stand for the plain solver labels `S`):", ""]
    lines += [*(f"- {r.name}: {r.description}." for r in readings), "", *summary(found), ""]
    lines += ["### Rules", ""]
    lines += [f"{i}. {s} Rule: {rule}." for i, (s, rule) in enumerate(CLAIMS, 1)] + [""]
    for r in readings:
        claims = found[r.name]
        lines += [f"### Reading: {r.name}", ""]
        if claims[0].verdict in (NO_REFERENCE, AMBIGUOUS):  # then all five alike
            lines += [f"{claims[0].verdict.capitalize()}: {claims[0].evidence}.", ""]
            continue
        for c in claims:
            lines += claim_md(c, "####", rule=False)
    return lines
