"""Top three labels per task and every claim's verdict, of two leaderboard reports side by side.

Reads two ``leaderboard.md`` files (e.g. a committed report and its regeneration) and prints a
Markdown section: per task the first three labels of the ranked table with their final score,
and per claim and reading the verdict in each, changed ones marked. It parses the report's
Markdown (the ranked tables and the claims' headings or summary table), so it also reads reports
written by older versions of the leaderboard.

    python -m benchmarks.report_diff OLD/leaderboard.md NEW/leaderboard.md
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence

_TASK = re.compile(r"^## (ps_envs/\S+)$")
_HEADING = re.compile(r"^#{3,4} (\d)\. .*\*\*(.+?)\*\*\s*$")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def top_three(text: str) -> dict[str, list[str]]:
    """Per task: the first three ranked rows as ``"label (final score)"``."""
    tops: dict[str, list[str]] = {}
    task = None
    for line in text.splitlines():
        m = _TASK.match(line)
        if m:
            task = m.group(1)
            tops[task] = []
        elif task is not None and re.match(r"^\| [123] \|", line):
            rank, label, score, *_ = _cells(line)
            tops[task].append(f"{label} ({score.split(' [')[0]})")
        elif line.startswith("## ") and not _TASK.match(line):
            task = None
    return tops


def verdicts(text: str) -> dict[tuple[str, str], str]:
    """``(claim number, reading) -> verdict`` of a report.

    From the claims' summary table if the report has one (one column per reading), else from
    the claims' headings (reading ``"plain"``).
    """
    claims = text[text.index("## Claims") :]
    lines = claims.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("| claim |"):
            readings = _cells(line)[1:]
            found = {}
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                claim, *values = _cells(row)
                for reading, value in zip(readings, values, strict=True):
                    found[(claim.split(".")[0], reading)] = value
            return found
    return {
        (m.group(1), "plain"): m.group(2)
        for m in (_HEADING.match(line) for line in lines)
        if m is not None
    }


def section(old: str, new: str, before: str = "before", after: str = "after") -> str:
    """The Markdown comparison of two reports' texts."""
    out = [f"| task | {before}: top three | {after}: top three |", "|---|---|---|"]
    a, b = top_three(old), top_three(new)
    for task in [*b, *(t for t in a if t not in b)]:
        out.append(
            f"| {task.removeprefix('ps_envs/')} | {', '.join(a.get(task, ['-']))} | "
            f"{', '.join(b.get(task, ['-']))} |"
        )
    out += ["", f"| claim | reading | {before} | {after} | changed |", "|---|---|---|---|---|"]
    va, vb = verdicts(old), verdicts(new)
    for key in sorted(set(va) | set(vb)):
        x, y = va.get(key, "-"), vb.get(key, "-")
        changed = "-" if "-" in (x, y) else "**yes**" if x != y else "no"
        out.append(f"| {key[0]} | {key[1]} | {x} | {y} | {changed} |")
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    """Prints the section for two report files."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", help="the earlier leaderboard.md")
    parser.add_argument("new", help="the later leaderboard.md")
    args = parser.parse_args(argv)
    with open(args.old) as f, open(args.new) as g:
        print(section(f.read(), g.read()), end="")


if __name__ == "__main__":
    main()
