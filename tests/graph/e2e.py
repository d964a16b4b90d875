"""Helpers of the end-to-end graph tests: run `bringup` phases, read their episodes."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from taspl_core.graph.demo_story import phases
from tests.rosgraph import RosGraph

PHASE_TIMEOUT_S = 420.0
DEMO_TIMEOUT_S = 1100
WITH_THE_DEMO = pytest.mark.timeout(DEMO_TIMEOUT_S + 1500)
"""The time of a test that uses `demo_report`: the first to ask runs the demo."""
EVAL_EPISODES = 10
SUCCESSES_NEEDED = 8
"""Success criterion of the car task: the car centred (|x| < 3 cm) and nearly still
(|xdot| < 3 cm/s) within the 50 s episode, in at least 8 of 10 evaluation episodes."""


def run_phase(graph: RosGraph, checkpoint_dir: Path, *flags: str) -> list[dict[str, str]]:
    """One `bringup` run to its end; returns the episodes it added to episodes.csv."""
    log = checkpoint_dir / "episodes.csv"
    before = len(read_episodes(log))
    proc = graph.spawn(["bringup", "--checkpoint-dir", str(checkpoint_dir), *flags], name="bringup")
    try:
        status = proc.popen.wait(PHASE_TIMEOUT_S)
    except Exception:
        proc.stop()
        raise
    assert status == 0, f"bringup {' '.join(flags)} failed ({status}):\n{proc.log()[-6000:]}"
    return read_episodes(log)[before:]


def read_episodes(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def successes(episodes: list[dict[str, str]]) -> int:
    return sum(e["success"] == "True" for e in episodes)


def corrections(episodes: list[dict[str, str]]) -> int:
    return sum(int(e["corrections"]) for e in episodes)


def demo_checkpoints(report: Path, phase: str, target: Path) -> Path:
    """A copy of a demo phase's checkpoint folder (models, episodes.csv) for a test to run on,
    so the shared report stays as the demo wrote it."""
    shutil.copytree(report / "checkpoints" / phase, target)
    return target


def demo_episodes(phase: str) -> int:
    """How many episodes the demo's `phase` runs (graph/demo_story.phases)."""
    return next(p.options.episodes for p in phases() if p.name == phase)
