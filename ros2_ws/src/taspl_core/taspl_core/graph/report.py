"""The demo's report: figures like the thesis's (6-10 to 6-13), a markdown summary and the
same summary as one HTML page with the figures inside it (readable offline, sent as one file).

Everything is drawn from what the run left on disk: each phase's
episodes.csv and its bag, so a report can be redrawn from a finished run.
"""

from __future__ import annotations

import base64
import re
from collections.abc import Sequence
from pathlib import Path

import markdown
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from taspl_core.bags.bag_io import read_messages

Rows = list[dict[str, str]]


def _returns(rows: Rows) -> np.ndarray:
    return np.array([float(r["episode_return"]) for r in rows])


def learning_curve(rows: Rows, title: str, path: Path) -> Path:
    """Return and feedback rate per episode, explore and teach phases shaded (Figs. 6-10, 6-12)."""
    episodes = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    modes = [r["mode"] for r in rows]
    for i, mode in enumerate(modes):
        if mode == "explore":
            ax.axvspan(i - 0.5, i + 0.5, color="0.92", lw=0)
    ax.plot(episodes, _returns(rows), "o-", color="tab:blue", label="episode return")
    ax.set_xlabel("episode")
    ax.set_ylabel("return", color="tab:blue")
    twin = ax.twinx()
    rates = [float(r["feedback_rate"]) for r in rows]
    twin.bar(episodes, rates, color="tab:orange", alpha=0.4, width=0.6, label="feedback rate")
    twin.set_ylabel("feedback rate (corrections / step)", color="tab:orange")
    twin.set_ylim(0, max(1.0, max(rates, default=0) * 1.1))
    ax.set_title(title + "  (grey: random exploration seeding f)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def variant_returns(results: dict[str, Rows], title: str, path: Path) -> Path:
    """Mean and spread of the evaluation returns in each environment (Fig. 6-11)."""
    names = list(results)
    means = [float(_returns(results[n]).mean()) for n in names]
    stds = [float(_returns(results[n]).std()) for n in names]
    rates = [np.mean([r["success"] == "True" for r in results[n]]) for n in names]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    bars = ax.bar(
        names,
        means,
        yerr=stds,
        capsize=6,
        color=["tab:blue", "tab:green", "tab:purple"][: len(names)],
    )
    for bar, rate in zip(bars, rates, strict=True):
        ax.annotate(
            f"{rate:.0%} success",
            (bar.get_x() + bar.get_width() / 2, bar.get_height()),
            ha="center",
            va="top",
            xytext=(0, -4),
            textcoords="offset points",
        )
    ax.set_ylabel("return (mean, std)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def episode_paths(
    bag: Path, typestore, state_topic: str = "/taspl/state", tool_topic: str = "/mocap/tool/pose"
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per episode (split at the learner's resets), the puck path and the tool path in x, y."""
    pucks: list[list[np.ndarray]] = [[]]
    tools: list[list[np.ndarray]] = [[]]
    last_t = None
    for topic, t, msg in read_messages([bag], [state_topic, tool_topic], typestore):
        if topic == state_topic:
            if last_t is not None and t - last_t > 0.5e9 and pucks[-1]:
                pucks.append([])
                tools.append([])
            last_t = t
            pucks[-1].append(np.asarray(msg.s[:2]))
        else:
            p = msg.pose.position
            tools[-1].append(np.array([p.x, p.y]))
    return [np.array(p) for p in pucks if p], [np.array(t) for t in tools if len(t)]


def puck_paths(
    runs: dict[str, tuple[np.ndarray, np.ndarray]],
    reference: np.ndarray,
    obstacles: Sequence[tuple[float, float, float]],
    title: str,
    path: Path,
) -> Path:
    """Puck and tool paths of each run against the reference path (Fig. 6-13)."""
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(reference[:, 0], reference[:, 1], "k--", lw=2, label="reference")
    for x, y, r in obstacles:
        ax.add_patch(plt.Circle((x, y), r, color="0.6"))
    colours = ["tab:blue", "tab:red", "tab:green"]
    for (name, (puck, tool)), colour in zip(runs.items(), colours, strict=False):
        ax.plot(puck[:, 0], puck[:, 1], "-", color=colour, lw=2, label=f"puck, {name}")
        if len(tool):
            ax.plot(tool[:, 0], tool[:, 1], ":", color=colour, lw=1.5, label=f"tool, {name}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1))  # off the paths
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def describe(rows: Rows) -> str:
    r = _returns(rows)
    successes = sum(row["success"] == "True" for row in rows)
    corrections = sum(int(row["corrections"]) for row in rows)
    metric = [float(row["metric"]) for row in rows if row["metric"] not in ("", "nan")]
    text = (
        f"{len(rows)} episodes, return {r.mean():.1f} +- {r.std():.1f}, "
        f"{successes}/{len(rows)} reached the goal, {corrections} corrections"
    )
    if metric:
        text += f", Hausdorff distance {np.mean(metric):.3f} m (best {np.min(metric):.3f} m)"
    return text


PAGE_STYLE = (
    "body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.3em .6em}"
    "img{max-width:100%;display:block;margin:1em 0}"
)
IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+\.png)\)")


def html_page(summary_md: str, folder: Path, title: str) -> str:
    """The markdown summary as one HTML page, each PNG it names (relative to `folder`)
    inlined as a data URI."""

    def inline(match: re.Match[str]) -> str:
        data = base64.b64encode((folder / match.group(2)).read_bytes()).decode()
        return f"![{match.group(1)}](data:image/png;base64,{data})"

    body = markdown.markdown(IMAGE.sub(inline, summary_md), extensions=["tables"])
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
        f"<style>{PAGE_STYLE}</style></head>\n<body>\n{body}\n</body></html>\n"
    )
