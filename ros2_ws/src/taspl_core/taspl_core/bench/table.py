"""summary.csv rows -> table.md in the form of thesis Table I."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from taspl_core.envs.gym_tasks import ORIGINAL, get_task


def describe(env: str, variant: str) -> str:
    if variant == ORIGINAL:
        return "No modification"
    task = get_task(env)
    if variant in task.variants:
        return f"{variant}: {task.variants[variant][0]}"
    return variant


def mean_curve_steps(curves: list[dict], target: float) -> int | None:
    """Steps at which the seed-averaged learning curve first reaches `target`."""
    if not curves:
        return None
    n = min(len(c["returns"]) for c in curves)
    mean = np.mean([c["returns"][:n] for c in curves], axis=0)
    for step, ret in zip(curves[0]["steps"][:n], mean, strict=True):
        if ret >= target - 1e-9:
            return int(step)
    return None


def _measure(rs: list[dict]) -> str:
    """The task's own measure over seeds, lower is better: mean ± sd, the worst seed, target."""
    values = np.array([float(r["final_metric"]) for r in rs])
    target = float(rs[0]["target_metric"])
    at = int((values <= target + 1e-9).sum())
    return (
        f"{values.mean():.3f} ± {values.std():.3f} ({values.max():.3f}) [{target:g}] "
        f"({at}/{len(rs)})"
    )


def render(rows: list[dict], curves: list[dict]) -> str:
    """Markdown: one line per (env, variant, fdm), a column group per algorithm."""
    algorithms = sorted({r["algorithm"] for r in rows}, key=lambda a: (a != "piloting", a))
    groups: dict[tuple, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        groups[(r["env"], r["variant"], r["fdm"])][r["algorithm"]].append(r)
    by_key: dict[tuple, list[dict]] = defaultdict(list)
    for c in curves:
        by_key[(c["env"], c["variant"], c["fdm"], c["algorithm"])].append(c)
    measures = sorted({r["metric"] for r in rows if r.get("metric")})
    head = ["Environment", "Modification", "FDM"]
    for a in algorithms:
        head += [f"{a}: return (mean ± sd, worst)", f"{a}: steps to target", f"{a}: corrections"]
        head += [f"{a}: {m} (mean ± sd, worst) [target]" for m in measures]
    lines = [
        "Returns are the last evaluation (no feedback) of each seed; *steps to target* is where "
        "the seed-averaged curve first reaches the Table I return (target, in brackets), counted "
        "after any random-exploration phase, with how many seeds reached it on their own. "
        "Corrections: mean per seed while teaching in the original environment / while reusing "
        "in the changed one."
        + (
            f" {', '.join(measures)}: the task's own measure (lower is better) at the last "
            "evaluation, with how many seeds are at or below its target."
            if measures
            else ""
        ),
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    order = sorted(groups, key=lambda k: (k[0], k[1] != ORIGINAL, k[1], k[2]))
    for env, variant, fdm in order:
        cells = [env, describe(env, variant), fdm]
        for a in algorithms:
            rs = groups[(env, variant, fdm)].get(a, [])
            if not rs:
                cells += [""] * (3 + len(measures))
                continue
            finals = np.array([float(r["final_return"]) for r in rs])
            target = float(rs[0]["target_return"])
            reached = sum(1 for r in rs if str(r["steps_to_return"]) != "")
            steps = mean_curve_steps(by_key[(env, variant, fdm, a)], target)
            corr = "reuse" if variant != ORIGINAL else "teach"
            teach_c = np.mean([int(r["teach_corrections"]) for r in rs])
            reuse_c = np.mean([int(r["reuse_corrections"]) for r in rs])
            cells += [
                f"{finals.mean():.1f} ± {finals.std():.1f} ({finals.min():.1f}, n={len(rs)})",
                f"{'not reached' if steps is None else steps} [{target:g}] ({reached}/{len(rs)})",
                f"{teach_c:.0f}" if corr == "teach" else f"{teach_c:.0f} / {reuse_c:.0f}",
            ]
            cells += [_measure(rs) if rs[0].get("metric") == m else "" for m in measures]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
