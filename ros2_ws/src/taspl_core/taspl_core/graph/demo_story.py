"""The thesis's story on the simulated iiwa, as a sequence of graph runs.

Each phase is one run of the whole graph (the same description `bringup`
starts), in lockstep with fixed seeds, and ends when the learner has done
its episodes. The phases share checkpoint folders: teaching leaves pi_o
there, the changed-dynamics phases start from that pi_o alone and relearn f.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from taspl_core.graph.description import GraphOptions, NodeSpec, describe_graph
from taspl_core.graph.supervisor import Supervisor
from taspl_core.method.episodes import EpisodeLog


@dataclass(frozen=True)
class Phase:
    """One graph run of the demo."""

    name: str
    title: str
    options: GraphOptions
    copy_policy_from: str = ""
    """A phase whose pi_o this one starts from (its f starts from scratch)."""


def phases(
    episodes_scale: float = 1.0,
    teacher: str = "oracle",
    viewer: bool = False,
    viewer_bridge: bool = False,
) -> list[Phase]:
    """The demo's phases; `episodes_scale` < 1 gives the short variant (`demo --quick`).

    With a person teaching (keyboard, joystick) the graph runs in real time;
    the oracle teaches in lockstep.
    """

    def n(episodes: int) -> int:
        return max(2, round(episodes * episodes_scale))

    live = {
        "teacher": teacher,
        "lockstep": teacher == "oracle",
        "viewer": viewer,
        "viewer_bridge": viewer_bridge,
    }
    # The short variant also seeds f with fewer random steps (the configured N_e is 2000).
    live["explore_steps"] = 400 if episodes_scale < 1 else -1
    car = GraphOptions(task="car_balance", record=True, **live)
    puck = GraphOptions(task="object_pulling", record=True, **live)
    reuse = {"teacher": "none", "mode": "relearn_dynamics", "load": "policy"}
    run = {"teacher": "none", "mode": "execute", "load": "both"}  # a loaded f: no exploring
    return [
        Phase("car_teach", "car balancing: explore, then teach", replace(car, episodes=n(14))),
        Phase(
            "car_execute",
            "car balancing: execute the taught policy",
            replace(car, episodes=n(10), **run),
        ),
        Phase(
            "car_push",
            "push variant: pi_o reused, only f relearned",
            replace(car, variant="push", episodes=n(20), **reuse),
            copy_policy_from="car_teach",
        ),
        Phase(
            "car_pivot_moved",
            "pivot-moved variant: pi_o reused, only f relearned",
            replace(car, variant="pivot_moved", episodes=n(20), **reuse),
            copy_policy_from="car_teach",
        ),
        Phase("puck_teach", "object pulling: explore, then teach", replace(puck, episodes=n(12))),
        Phase(
            "puck_long_string",
            "long string: pi_o reused, only f relearned",
            replace(puck, variant="long_string", episodes=n(8), **reuse),
            copy_policy_from="puck_teach",
        ),
    ]


def phase_dirs(report: Path, phase: Phase) -> tuple[Path, Path]:
    """(checkpoint folder, bag folder) of a phase inside the report."""
    return report / "checkpoints" / phase.name, report / "bags" / phase.name


def run_phase(
    phase: Phase,
    report: Path,
    share_dir: Callable[[str], Path],
    resolve: Callable[[NodeSpec], Path],
    task_control_rate: float,
    env: dict[str, str],
    log: Callable[[str], None],
) -> list[dict[str, str]]:
    """Run one phase to its end with a progress bar per episode; return its episodes."""
    ckpt, bag = phase_dirs(report, phase)
    source = phase.copy_policy_from
    if source:
        ckpt.mkdir(parents=True, exist_ok=True)
        shutil.copy(report / "checkpoints" / source / "policy.pt", ckpt / "policy.pt")
    elif phase.options.load:
        ckpt = report / "checkpoints" / _teacher_phase(phase)
    bag.parent.mkdir(parents=True, exist_ok=True)
    opts = replace(
        phase.options, checkpoint_dir=str(ckpt), bag=str(bag) if phase.options.record else ""
    )
    if bag.exists():
        shutil.rmtree(bag)
    episodes_csv = ckpt / "episodes.csv"
    before = len(EpisodeLog.read(episodes_csv)) if episodes_csv.exists() else 0
    supervisor = Supervisor(resolve, env, log, log_dir=report / "logs" / phase.name)
    supervisor.start(describe_graph(opts, share_dir, task_control_rate))
    bar = tqdm(total=opts.episodes, desc=phase.name, unit="episode")

    def progress() -> bool:
        rows = EpisodeLog.read(episodes_csv)[before:] if episodes_csv.exists() else []
        if len(rows) > bar.n:
            last = rows[-1]
            bar.set_postfix(
                mode=last["mode"],
                ret=f"{float(last['episode_return']):.0f}",
                feedback=f"{float(last['feedback_rate']):.2f}",
            )
            bar.update(len(rows) - bar.n)
        return False

    start = time.monotonic()
    status = supervisor.wait(until=progress, poll_s=0.5)
    progress()
    bar.close()
    if status != 0:
        raise RuntimeError(f"phase {phase.name} failed (status {status})")
    log(f"[demo] {phase.name} done in {time.monotonic() - start:.0f} s")
    return EpisodeLog.read(episodes_csv)[before:]


def _teacher_phase(phase: Phase) -> str:
    """The teaching phase of the same task: where an execute phase loads its models."""
    return f"{phase.name.split('_')[0]}_teach"
