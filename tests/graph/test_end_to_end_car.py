"""Car balancing end to end: separate processes over DDS, lockstep, fixed seeds.

The oracle teaches pi_o from scratch; the taught pi_o then balances the car
in the push and pivot-moved variants with only f relearned and no
corrections; and models retrained from the teaching run's bag alone do as
well as the online ones. The teaching, executing and reuse runs are the
demo's (`demo_report`: the graph a user's `make demo` runs, taught once per
session). Criterion: tests/graph/e2e.py.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from taspl_core.bags.bag_io import bag_info
from tests.graph.e2e import (
    EVAL_EPISODES,
    SUCCESSES_NEEDED,
    WITH_THE_DEMO,
    corrections,
    demo_episodes,
    read_episodes,
    run_phase,
    successes,
)

pytestmark = [pytest.mark.graph, pytest.mark.learning, WITH_THE_DEMO]
TEACH_EPISODES = demo_episodes("car_teach")
"""The demo's car teaching (14): the first ~9 episodes are the 2000 random steps that seed f."""


def episodes_of(report: Path, phase: str) -> list[dict[str, str]]:
    return read_episodes(report / "checkpoints" / phase / "episodes.csv")


def test_oracle_teaches_car_balancing_from_scratch(demo_report: Path) -> None:
    episodes = episodes_of(demo_report, "car_teach")  # teaching, then car_execute's runs
    taught = [e for e in episodes[:TEACH_EPISODES] if e["mode"] == "teach"]
    assert taught and corrections(taught) > 0, episodes
    executed = episodes[TEACH_EPISODES:]
    assert demo_episodes("car_execute") == EVAL_EPISODES
    assert [e["mode"] for e in executed] == ["execute"] * EVAL_EPISODES, executed
    assert corrections(executed) == 0, executed
    assert successes(executed) >= SUCCESSES_NEEDED, executed


@pytest.mark.parametrize("variant", ["push", "pivot_moved"])
def test_taught_policy_reused_with_only_f_relearned(demo_report: Path, variant: str) -> None:
    episodes = episodes_of(demo_report, f"car_{variant}")
    assert corrections(episodes) == 0, episodes
    reused = [e for e in episodes if e["mode"] == "relearn_dynamics"][-EVAL_EPISODES:]
    assert len(reused) == EVAL_EPISODES, episodes
    assert successes(reused) >= SUCCESSES_NEEDED, reused


def test_the_bag_holds_every_step_and_applied_correction(demo_report: Path) -> None:
    """The learner waits for the recorder before its first episode, so nothing is lost."""
    episodes = episodes_of(demo_report, "car_teach")[:TEACH_EPISODES]  # the bag's
    counts = {t.topic: t.count for t in bag_info(demo_report / "bags" / "car_teach").topics}
    assert counts["/taspl/step"] == sum(int(e["steps"]) for e in episodes), counts
    assert counts["/taspl/correction_applied"] == corrections(episodes), counts


def test_models_retrained_from_the_bag_alone_perform_as_online(
    graph, demo_report: Path, tmp_path: Path
) -> None:
    out, bag = tmp_path / "retrained", demo_report / "bags" / "car_teach"
    result = subprocess.run(
        ["retrain", str(bag), "--task", "car_balance", "--out", str(out)],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert (out / "policy.pt").exists() and (out / "dynamics.pt").exists()
    steps = {t.topic: t.count for t in bag_info(bag).topics}["/taspl/step"]
    assert f"triplets {steps}," in result.stdout  # E as the learner's: each step, its successor
    episodes = run_phase(
        graph,
        out,
        *("--task", "car_balance", "--teacher", "none", "--mode", "execute", "--load", "both"),
        *("--episodes", str(EVAL_EPISODES)),
    )
    assert successes(episodes) >= SUCCESSES_NEEDED, episodes
