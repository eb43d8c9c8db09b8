"""The claims section of ``leaderboard.md``: the claims on plain labels or under readings."""

from __future__ import annotations

from collections.abc import Sequence

from benchmarks.leaderboard.claims import (
    ALPHA,
    CLAIMS,
    MIN_SEEDS,
    Claim,
    Comparison,
    evaluate_claims,
)
from benchmarks.leaderboard.model import Row, task_title
from benchmarks.leaderboard.readings import AMBIGUOUS, NO_REFERENCE, THESIS, Reading, evaluate
from benchmarks.leaderboard.scoring import METRIC_EXACT
from benchmarks.leaderboard.text import num

CLAIMS_INTRO = (
    "Final results over seeds by the ranking rule: final returns, on the LQR tasks final exact "
    "gaps of the mean policy (lower is better; a comparison on gaps is marked (gap)). Each "
    "comparison gives its effect size, "
    "the difference of the means (first minus second) with its two-sided 95% Welch interval (per "
    "comparison, not adjusted), and the Welch p-value with the rule's alternative, Holm-adjusted "
    "over the comparisons of the claim; verdicts read the Holm-adjusted p at alpha "
    f"{ALPHA}. A verdict needs >= {MIN_SEEDS} seeds for every label the claim compares."
)


def _measure(x: Comparison) -> str:
    return " (gap)" if x.metric == METRIC_EXACT else ""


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
        task = task_title(x.task)
        lines.append(f"| {task} | {x.first} - {x.second}{_measure(x)} | {diff} |{p}")
    return [*lines, ""]


def plain_section(rows: Sequence[Row]) -> list[str]:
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
    rows: Sequence[Row],
    reference: Sequence[Row] | None,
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
