"""Learning curves with the feedback rate, as thesis Figs. 6-4 to 6-9."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_curves(
    curves: list[dict],
    out_dir: Path,
    targets: dict[tuple[str, str], float] | None = None,
    measures: dict[tuple[str, str], tuple[str, float]] | None = None,
) -> list[Path]:
    """One PNG per (env, variant): return mean ± sd over seeds, the feedback rate, and the
    target return of `targets[(env, variant)]` (Table I's) as a dashed line; for a task
    judged by a measure of its own, `measures[(env, variant)]` = (name, target), a panel of
    that measure too (the puck's Hausdorff distance, lower is better).

    The x axis counts every environment step, random-exploration ones included
    (the curves of an offline-learned FDM start after its N_e steps, as in Fig. 6-3).
    """
    grouped: dict[tuple, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for c in curves:
        search = ", CEM IIDM" if c.get("iidm") == "cem" else ""  # curves of old runs lack it
        grouped[(c["env"], c["variant"])][f"{c['algorithm']} ({c['fdm']} FDM{search})"].append(c)
    paths = []
    for (env, variant), series in sorted(grouped.items()):
        measure = (measures or {}).get((env, variant))
        ratios = [3, 2, 1] if measure else [3, 1]
        fig, axes = plt.subplots(
            len(ratios), 1, figsize=(6.4, 2.0 + 0.5 * sum(ratios)), sharex=True,
            gridspec_kw={"height_ratios": ratios},
        )  # fmt: skip
        ax, ax_fb = axes[0], axes[-1]
        for label, runs in sorted(series.items()):
            n = min(len(r["returns"]) for r in runs)
            x = np.asarray(runs[0]["steps"][:n]) + runs[0]["explore_steps"]
            ret = np.array([r["returns"][:n] for r in runs])
            fb = np.array([r["feedback_rate"][:n] for r in runs])
            mean, sd = ret.mean(0), ret.std(0)
            (line,) = ax.plot(x, mean, label=f"{label}, {len(runs)} seeds")
            ax.fill_between(x, mean - sd, mean + sd, color=line.get_color(), alpha=0.2)
            ax_fb.plot(x, fb.mean(0), color=line.get_color())
            if measure:
                m = np.array([r["metrics"][:n] for r in runs])
                axes[1].plot(x, m.mean(0), color=line.get_color())
                axes[1].fill_between(
                    x, m.mean(0) - m.std(0), m.mean(0) + m.std(0), color=line.get_color(), alpha=0.2
                )
        if measure:
            name, goal = measure
            axes[1].axhline(goal, color="grey", linestyle="--")
            axes[1].set_ylabel(name)
        target = (targets or {}).get((env, variant))
        if target is not None:
            ax.axhline(target, color="grey", linestyle="--", label=f"target {target:g}")
        ax.set_title(f"{env} - {variant}")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=7)
        ax_fb.set_ylabel("feedback rate")
        ax_fb.set_xlabel("environment steps (incl. random exploration)")
        fig.tight_layout()
        path = out_dir / f"curves_{env}_{variant}.png".replace("/", "_")
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    return paths
