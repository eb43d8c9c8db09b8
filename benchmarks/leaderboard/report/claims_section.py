"""The claims section of ``leaderboard.md``: the claims on plain labels or under readings."""

from __future__ import annotations

from collections.abc import Sequence

from benchmarks.leaderboard.analysis.claims import (
    ALPHA,
    DOES_NOT_HOLD,
    HOLDS,
    MARGIN,
    MIN_SEEDS,
    TREND,
    TREND_EFFECT,
    Claim,
    Line,
    evaluate_claims,
)
from benchmarks.leaderboard.analysis.readings import (
    AMBIGUOUS,
    NO_REFERENCE,
    THESIS,
    Reading,
    evaluate,
)
from benchmarks.leaderboard.data.model import Row, task_title

CLAIMS_INTRO = (
    "Each of the source's conclusions is a hypothesis in the source's own scope (its tasks and "
    "solvers), tested on the normalized score of the final mean policy (see Across tasks; the "
    "discounted return the solvers train on, scaled between the W = 0 policy and the task's "
    "external reference; on the LQR tasks linear in the exact gap). Diverged runs make scores "
    "heavy-tailed, so comparisons are Mann-Whitney rank tests (one-sided for superiority, on "
    f"shifted scores for non-inferiority and equivalence with the margin {MARGIN}), the effect "
    "the Hodges-Lehmann shift (median of the pairwise differences, first minus second) with its "
    "distribution-free 95% interval, and P(first > second) over the pairs of seeds; claim 3 is "
    "two Welch tests on log10 gaps, of the advantage on LQR7 and of its trend (effect of interest "
    f"{TREND_EFFECT} decades). The p-values of a line are Holm-adjusted together; alpha "
    f"{ALPHA}. Outcomes: **HOLDS** (the test rejects its null), **DOES NOT HOLD** (the data "
    "show the opposite: a significant deficit where better was claimed, a difference beyond the "
    "margin where alike was), **INCONCLUSIVE** (neither; the power line gives the effect the "
    "test could have detected with 80% power and the seeds its margin would need). A verdict "
    f"needs >= {MIN_SEEDS} seeds for every compared label. A second line under a claim (the "
    "project's wider scope or another reading of its words) is never the verdict."
)


def _interval(x: float, lo: float, hi: float) -> str:
    if x != x:
        return "-"
    edges = f" [{lo:.3g}, {hi:.3g}]" if lo == lo and hi == hi else ""
    return f"{x:.3g}{edges}"


def _p(x: float) -> str:
    return "-" if x != x else f"{x:.3g}"


def line_md(line: Line, level: str) -> list[str]:
    """One tested line: its hypothesis, test, outcome, power and comparisons."""
    lines = [f"{level} {line.scope}: **{line.verdict}**", ""] if level else []
    if line.hypothesis:
        lines += [f"- Hypothesis: {line.hypothesis}.", f"- Test: {line.test}."]
    lines += [f"- Result: {line.evidence}."]
    lines += [f"- Power: {line.power}.", ""] if line.power else [""]
    if not line.comparisons:
        return lines
    head = (
        "| task | comparison | measure | shift (95% CI) | P(first > second) | p | Holm p | "
        "opposite Holm p | detectable at 80% |"
    )
    lines += [head, "|---" * (head.count("|") - 1) + "|"]
    for x in line.comparisons:
        task = x.task if x.measure == TREND else task_title(x.task)
        prob = "-" if x.probability is None else f"{x.probability:.2f}"
        lines.append(
            f"| {task} | {x.first} - {x.second} | {x.measure} | "
            f"{_interval(x.estimate, x.low, x.high)} | {prob} | {_p(x.p)} | {_p(x.p_holm)} | "
            f"{_p(x.opposite_holm)} | {x.detectable:.3g} |"
        )
    return [*lines, ""]


def claim_md(c: Claim, level: str = "###", confirm: Claim | None = None) -> list[str]:
    """One claim: its verdict (and the confirmation set's), then each of its lines."""
    head = f"{level} {c.number}. {c.statement} **{c.verdict}**"
    if confirm is not None:
        head += f" (confirmation seeds: **{confirm.verdict}**)"
    lines = [head, ""]
    for i, line in enumerate(c.lines):
        lines += line_md(line, "" if i == 0 else f"{level}#")
    return lines


def _confirmed(a: Claim, b: Claim | None) -> str:
    """Confirmed where both seed sets give the same HOLDS or DOES NOT HOLD."""
    if b is None:
        return "-"
    if a.verdict != b.verdict:
        return "not confirmed"
    return "confirmed" if a.verdict in (HOLDS, DOES_NOT_HOLD) else f"{a.verdict.lower()} on both"


def summary(
    found: dict[str, list[Claim]], confirm: dict[str, list[Claim]] | None = None
) -> list[str]:
    """The table claim x reading -> verdict (and the confirmation seed set's, if given)."""
    confirm = confirm or {}
    cols = []
    for name in found:
        cols.append(name)
        if name in confirm:
            cols += [f"{name}, confirmation seeds", f"{name}: confirmed?"]
    head = "| claim | " + " | ".join(cols) + " |"
    lines = [head, "|---" * (len(cols) + 1) + "|"]
    for i, claim in enumerate(next(iter(found.values()))):
        cells = []
        for name, claims in found.items():
            cells.append(claims[i].verdict)
            if name in confirm:
                other = confirm[name][i]
                cells += [other.verdict, _confirmed(claims[i], other)]
        lines.append(f"| {i + 1}. {claim.statement} | {' | '.join(cells)} |")
    return lines


def plain_section(rows: Sequence[Row], confirm: Sequence[Row] | None = None) -> list[str]:
    """The claims on the rows' plain labels (every preset but tuned and crn).

    ``confirm``: the rows of the same runs on another seed set (``--confirm``); a verdict is
    confirmed where both agree.
    """
    found = evaluate_claims(rows)
    again = None if confirm is None else evaluate_claims(confirm)
    lines = ["## Claims", "", CLAIMS_INTRO, ""]
    if again is not None:
        lines += _confirm_note() + summary({"verdict": found}, {"verdict": again}) + [""]
    for i, c in enumerate(found):
        lines += claim_md(c, confirm=None if again is None else again[i])
    return lines


def _confirm_note() -> list[str]:
    return [
        "The verdicts on these seeds and on the confirmation seed set (`--confirm`: the same "
        "runs on other seeds); a verdict is confirmed only where both agree. Its comparisons "
        "are in the confirmation directory's own report.",
        "",
    ]


def readings_section(
    readings: tuple[Reading, ...],
    rows: Sequence[Row],
    reference: Sequence[Row] | None,
    note: str = "",
    confirm: Sequence[Row] | None = None,
) -> list[str]:
    """The claims under each reading: summary table, then reading by reading.

    :data:`THESIS` reads ``reference`` (None: not tested), every other reading ``rows`` (and
    ``confirm``, the same runs on the confirmation seeds, if given).
    """
    found = {r.name: evaluate(r, reference if r is THESIS else rows) for r in readings}
    again = {}
    if confirm is not None:
        again = {r.name: evaluate(r, confirm) for r in readings if r is not THESIS}
    lines = ["## Claims", "", CLAIMS_INTRO, "", *([note, ""] if note else [])]
    lines += ["Readings (which result labels stand for the plain solver labels `S`):", ""]
    lines += [*(f"- {r.name}: {r.description}." for r in readings), ""]
    lines += (_confirm_note() if again else []) + summary(found, again) + [""]
    for r in readings:
        claims = found[r.name]
        lines += [f"### Reading: {r.name}", ""]
        if claims[0].verdict in (NO_REFERENCE, AMBIGUOUS):  # then all five alike
            lines += [f"{claims[0].verdict.capitalize()}: {claims[0].evidence}.", ""]
            continue
        for i, c in enumerate(claims):
            other = again[r.name][i] if r.name in again else None
            lines += claim_md(c, "####", other)
    return lines
