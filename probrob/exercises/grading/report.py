"""The instructor's report of a graded class: ``report.md`` and ``report.png``.

Drawn from the outcomes only: the versions and the digest of every exercise's tests, the
statuses per exercise, every test's pass rate (over the students who submitted the
exercise), the most common failure messages of each test grouped by their last line (the
assertion or the exception, numbers masked), the distribution of the students' total
scores, who timed out or crashed, and the grader's own overhead (wall time beyond the tests'
time).
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path
from typing import Any

__all__ = ["pass_rates", "failure_groups", "score_distribution", "write_report"]

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", re.IGNORECASE)


def pass_rates(grades: Any) -> dict[str, dict[str, float]]:
    """Exercise -> test name -> the share of submitting students who passed it."""
    rates: dict[str, dict[str, float]] = {}
    for info in grades.exercises:
        graded = [o for o in grades.outcomes if o.exercise == info.exercise.id
                  and o.status != "missing_file"]
        rates[info.exercise.id] = {
            t["name"]: (sum(1 for o in graded for r in o.tests if r.id == t["id"] and r.points > 0)
                        / len(graded)) if graded else 0.0 for t in info.tests}
    return rates


def failure_key(message: str) -> str:
    """The line a failure is known by: its last ``E`` line (or last line), numbers masked."""
    lines = [ln.strip() for ln in message.strip().splitlines() if ln.strip()]
    errors = [ln[1:].strip() for ln in lines if ln.startswith("E ")]
    if len(errors) > 1 and errors[0].endswith(":"):       # "AssertionError:" says too little
        errors[0] = f"{errors[0]} {errors[1]}"
    line = (errors[0] if errors else lines[-1] if lines else "(no message)")
    line = re.sub(r"^(?:[A-Za-z_]\w*\.)+(?=\w+(?:Error|Exception)\b)", "", line)  # a.b.Error
    return _NUMBER.sub("#", line[:160])


def failure_groups(grades: Any, top: int = 3) -> dict[str, dict[str, list[tuple[str, int]]]]:
    """Exercise -> test -> its ``top`` most common failure messages, with counts."""
    groups: dict[str, dict[str, Counter]] = {}
    for o in grades.outcomes:
        for t in o.tests:
            if t.outcome in ("failed", "error") and t.message:
                groups.setdefault(o.exercise, {}).setdefault(t.name, Counter())[failure_key(t.message)] += 1
    return {ex: {name: c.most_common(top) for name, c in tests.items()} for ex, tests in groups.items()}


def score_distribution(grades: Any, bins: int = 10) -> tuple[list[float], list[int]]:
    """Every student's total as a percentage of the points possible, and a histogram."""
    possible = sum(i.max_points for i in grades.exercises) or 1.0
    totals = {s.id: 0.0 for s in grades.students}
    for o in grades.outcomes:
        totals[o.student] = totals.get(o.student, 0.0) + o.points
    shares = [100.0 * v / possible for v in totals.values()]
    counts = [0] * bins
    for v in shares:
        counts[min(int(v / (100.0 / bins)), bins - 1)] += 1
    return shares, counts


def _figure(grades: Any, rates: dict, shares: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    labels = [f"{ex}: {name}" for ex, tests in rates.items() for name in tests]
    values = [100 * v for tests in rates.values() for v in tests.values()]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, max(3.0, 0.22 * len(labels) + 1)),
                                   gridspec_kw={"width_ratios": [2, 1]})
    ax1.barh(range(len(labels)), values, color="tab:blue")
    ax1.set_yticks(range(len(labels)), labels, fontsize=6)
    ax1.invert_yaxis()
    ax1.set_xlim(0, 100)
    ax1.set_xlabel("students passing (%)")
    ax1.set_title("pass rate per test")
    ax2.hist(shares, bins=10, range=(0, 100), color="tab:green", edgecolor="white")
    ax2.set_xlabel("total score (% of the points possible)")
    ax2.set_ylabel("students")
    ax2.set_title("score distribution")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(grades: Any, figure: bool = True) -> Path:
    """Write ``report.md`` (and ``report.png``) into ``grades.out_dir``; return the report's path."""
    out = Path(grades.out_dir)
    rates = pass_rates(grades)
    groups = failure_groups(grades)
    shares, counts = score_distribution(grades)
    versions = grades.settings.get("versions", {})
    lines = ["# Grading report", "",
             f"{len(grades.students)} students, {len(grades.exercises)} exercises; "
             + ", ".join(f"{k} {v}" for k, v in versions.items()) + "; "
             f"time limit {grades.settings.get('timeout_s')} s, memory limit "
             f"{grades.settings.get('memory_mb')} MB.", "",
             "![pass rates and scores](report.png)" if figure else "", "",
             "## Exercises", "", "| exercise | points | tests digest | " + " | ".join(
                 ("passed", "partial", "failed", "other")) + " |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: |"]
    for info in grades.exercises:
        c = Counter(o.status for o in grades.outcomes if o.exercise == info.exercise.id)
        other = sum(v for k, v in c.items() if k not in ("passed", "partial", "failed"))
        lines.append(f"| {info.exercise.id} | {info.max_points:g} | `{info.digest[:16]}` | "
                     f"{c['passed']} | {c['partial']} | {c['failed']} | {other} |")
    lines += ["", "## Pass rate per test", ""]
    for info in grades.exercises:
        ex = info.exercise.id
        lines += [f"### {ex}", "", "| test | points | pass rate | most common failures |",
                  "| --- | ---: | ---: | --- |"]
        for t in info.tests:
            common = "; ".join(f"{n}x `{msg}`" for msg, n in groups.get(ex, {}).get(t["name"], []))
            lines.append(f"| {t['name']} | {t['points']:g} | {100 * rates[ex][t['name']]:.0f}% | "
                         f"{common.replace('|', '/')} |")
        lines.append("")
    lines += ["## Score distribution", "", "| total score | students |", "| --- | ---: |"]
    lines += [f"| {10 * k}-{10 * (k + 1)}% | {n} |" for k, n in enumerate(counts)]
    stopped = [o for o in grades.outcomes
               if o.status not in ("passed", "partial", "failed", "missing_file")]
    lines += ["", "## Timeouts, crashes, shortcuts and other statuses", ""]
    lines += [f"- {o.student} / {o.exercise}: **{o.status}** {o.message}" for o in stopped] or ["none"]
    missing = Counter(o.exercise for o in grades.outcomes if o.status == "missing_file")
    if missing:
        lines += ["", "Not submitted: " + ", ".join(f"{ex} {n}" for ex, n in missing.items()) + "."]
    runs = [o for o in grades.outcomes if o.elapsed_s > 0]
    if runs:
        wall = sum(o.elapsed_s for o in runs) / len(runs)
        own = sum(o.tests_s for o in runs) / len(runs)
        lines += ["", "## Grader time", "",
                  f"{len(runs)} runs: {wall:.2f} s per (student, exercise) on average, of which "
                  f"the tests' own time {own:.2f} s (overhead {wall - own:.2f} s)."]
    if figure:
        _figure(grades, rates, shares, out / "report.png")
    path = out / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path
