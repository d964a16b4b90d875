"""demo: teach the simulated iiwa, change its dynamics, reuse what it learned; write a report.

    demo --out report            the whole story, headless, with the simulated teacher
    demo --out report --quick    a short version (a quarter of the episodes)

Phases, each a run of the whole graph in lockstep: car balancing (explore,
teach with the oracle, execute), the push and pivot-moved variants (pi_o
reused, only f relearned, no corrections), and object pulling taught and
reused with a longer string. With the oracle the car's phases and the puck's
run side by side, the puck's on a ROS domain of its own (printed); with a
person teaching, or a viewer, one phase at a time. The report folder gets the figures, a
summary.md of them (and summary.html, the same as one page), the bags and the checkpoints.
To watch a phase live, give --viewer-bridge and open ws://127.0.0.1:8765 in Foxglove.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from taspl_core.graph.demo_story import Phase, phase_dirs, phases, run_story
from taspl_core.graph.report import (
    describe,
    episode_paths,
    html_page,
    learning_curve,
    puck_paths,
    variant_returns,
)
from taspl_core.nodes.bag_info import project_typestore
from taspl_core.nodes.bringup import executable_path, share_dir
from taspl_core.robot.task_registry import make_task

EVAL = 10
"""Episodes of a reuse phase that are evaluated: its last ones, after f has been relearned."""
WATCH_HINT = (
    "To watch the phases live: demo --viewer-bridge ..., then in Foxglove Open connection >"
    " Foxglove WebSocket > ws://127.0.0.1:8765, with the layout"
    " share/taspl_core/foxglove/taspl_layout.json (docs/viewer.md)"
)


def _log(line: str) -> None:
    if "[bringup] started" not in line and "finished; stopping" not in line:
        print(line, file=sys.stderr, flush=True)


def _say(line: str) -> None:
    print(line, flush=True)


def _control_rate(task: str) -> float:
    return make_task(task).control_rate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("report"), help="report folder")
    parser.add_argument("--quick", action="store_true", help="a quarter of the episodes per phase")
    parser.add_argument(
        "--teacher",
        choices=("oracle", "keyboard", "joystick"),
        default="oracle",
        help="who teaches: the simulated teacher (lockstep), or you (real time)",
    )
    parser.add_argument(
        "--viewer", action="store_true", help="open the MuJoCo viewer (needs a display)"
    )
    parser.add_argument(
        "--viewer-bridge",
        action="store_true",
        help="serve each phase live to Foxglove at ws://127.0.0.1:8765 (viewer_bridge)",
    )
    args = parser.parse_args(argv)
    report = args.out
    report.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("OMP_NUM_THREADS", "1")

    start = time.monotonic()
    plan = phases(0.25 if args.quick else 1.0, args.teacher, args.viewer, args.viewer_bridge)
    if not args.viewer_bridge:
        print(WATCH_HINT, flush=True)
    results = run_story(plan, report, share_dir, executable_path, _control_rate, env, _log, _say)

    figures = write_figures(report, plan, results)
    summary = write_summary(report, plan, results, figures, time.monotonic() - start)
    print(f"\nReport: {report.resolve()}")
    print(f"  {summary.name}: what each phase did, with the numbers")
    print("  summary.html: the same with the figures, one page for a browser")
    for fig in figures:
        print(f"  {fig.name}")
    print("  bags/, checkpoints/: the recorded runs and the models (retrain, bag_info read them)")
    return 0


def _tail(rows: list[dict[str, str]], mode: str) -> list[dict[str, str]]:
    return [r for r in rows if r["mode"] == mode][-EVAL:]


def write_figures(report: Path, plan: list[Phase], results: dict) -> list[Path]:
    figures = [
        learning_curve(
            results["car_teach"],
            "Car balancing taught by the oracle",
            report / "car_learning_curve.png",
        ),
        variant_returns(
            {
                "nominal": _tail(results["car_execute"], "execute"),
                "push": _tail(results["car_push"], "relearn_dynamics"),
                "pivot moved": _tail(results["car_pivot_moved"], "relearn_dynamics"),
            },
            "Car balancing: taught pi_o, f relearned per variant",
            report / "car_variants.png",
        ),
        learning_curve(
            results["puck_teach"],
            "Object pulling taught by the oracle",
            report / "puck_learning_curve.png",
        ),
    ]
    task = make_task("object_pulling")
    store = project_typestore()
    runs = {}
    for name, label in (("puck_teach", "string 0.25 m"), ("puck_long_string", "string 0.40 m")):
        phase = next(p for p in plan if p.name == name)
        pucks, tools = episode_paths(phase_dirs(report, phase)[1], store)
        if pucks:
            runs[label] = (pucks[-1], tools[-1] if tools else pucks[-1][:0])
    figures.append(
        puck_paths(
            runs,
            task.reference.points,
            task.geometry.obstacles,
            "Puck and tool paths, last episode of each",
            report / "puck_paths.png",
        )
    )
    return figures


def write_summary(
    report: Path, plan: list[Phase], results: dict, figures: list[Path], seconds: float
) -> Path:
    lines = [
        "# TaSPL-ROS demo report",
        "",
        f"Run took {seconds / 60:.1f} min. Every phase ran the whole ROS 2 graph (sim, tracker,",
        "cartesian_controller, teacher, learner, recorder) in lockstep with fixed seeds.",
        "",
        "| phase | what | result |",
        "|---|---|---|",
    ]
    for phase in plan:
        lines.append(f"| {phase.name} | {phase.title} | {describe(results[phase.name])} |")
    lines += [
        "",
        "Reuse phases start from the taught pi_o alone: f is learned from scratch in the changed",
        "world (random exploration, then online while acting) and no corrections are given.",
        f"Their evaluation is their episodes after the exploration phase (the last {EVAL} at most):",
        "",
    ]
    for name, mode in (
        ("car_execute", "execute"),
        ("car_push", "relearn_dynamics"),
        ("car_pivot_moved", "relearn_dynamics"),
        ("puck_long_string", "relearn_dynamics"),
    ):
        lines.append(f"- {name}: {describe(_tail(results[name], mode))}")
    lines += ["", "## Figures", ""]
    for fig in figures:
        lines += [f"![{fig.stem}]({fig.name})", ""]
    path = report / "summary.md"
    path.write_text("\n".join(lines) + "\n")
    page = html_page(path.read_text(), report, "TaSPL-ROS demo report")
    (report / "summary.html").write_text(page)
    return path


if __name__ == "__main__":
    sys.exit(main())
