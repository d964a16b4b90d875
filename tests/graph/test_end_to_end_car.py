"""Car balancing end to end: separate processes over DDS, lockstep, fixed seeds.

The oracle teaches pi_o from scratch; the taught pi_o then balances the car
in the push and pivot-moved variants with only f relearned and no
corrections; and models retrained from the teaching run's bag alone do as
well as the online ones. Criterion: tests/graph/e2e.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from taspl_core.bags.bag_io import bag_info
from tests.graph.e2e import (
    EVAL_EPISODES,
    SUCCESSES_NEEDED,
    corrections,
    read_episodes,
    run_phase,
    successes,
    with_policy_of,
)
from tests.rosgraph import ros_graph

pytestmark = [pytest.mark.graph, pytest.mark.learning]
TEACH_EPISODES = 14
"""The first ~9 episodes are the 2000 random steps that seed f; the rest are taught."""


@pytest.fixture(scope="module")
def taught(tmp_path_factory) -> Path:
    """Teach car balancing from scratch with the oracle, recording the bag."""
    root = tmp_path_factory.mktemp("car")
    with ros_graph(root) as graph:
        episodes = run_phase(
            graph,
            root / "online",
            *("--task", "car_balance", "--teacher", "oracle", "--mode", "teach"),
            *("--episodes", str(TEACH_EPISODES), "--record", "true", "--bag", str(root / "bag")),
        )
    taught = [e for e in episodes if e["mode"] == "teach"]
    assert taught, f"no teaching episode in {episodes}"
    assert corrections(episodes) > 0
    return root


def evaluate(graph, checkpoint_dir: Path, *flags: str) -> list[dict[str, str]]:
    return run_phase(
        graph,
        checkpoint_dir,
        *("--task", "car_balance", "--teacher", "none", "--mode", "execute", "--load", "both"),
        *("--episodes", str(EVAL_EPISODES), *flags),
    )


def test_oracle_teaches_car_balancing_from_scratch(graph, taught: Path) -> None:
    episodes = evaluate(graph, taught / "online")
    assert successes(episodes) >= SUCCESSES_NEEDED, episodes


@pytest.mark.parametrize("variant", ["push", "pivot_moved"])
def test_taught_policy_reused_with_only_f_relearned(graph, taught: Path, variant: str) -> None:
    ckpt = with_policy_of(taught / "online", taught / variant)
    episodes = run_phase(
        graph,
        ckpt,
        *("--task", "car_balance", "--variant", variant, "--teacher", "none"),
        *("--mode", "relearn_dynamics", "--load", "policy", "--episodes", "20"),
    )
    reused = [e for e in episodes if e["mode"] == "relearn_dynamics"][-EVAL_EPISODES:]
    assert len(reused) == EVAL_EPISODES, episodes
    assert successes(reused) >= SUCCESSES_NEEDED, reused


def test_the_bag_holds_every_step_and_applied_correction(taught: Path) -> None:
    """The learner waits for the recorder before its first episode, so nothing is lost."""
    episodes = read_episodes(taught / "online" / "episodes.csv")[:TEACH_EPISODES]  # the bag's
    counts = {t.topic: t.count for t in bag_info(taught / "bag").topics}
    assert counts["/taspl/step"] == sum(int(e["steps"]) for e in episodes), counts
    assert counts["/taspl/correction_applied"] == corrections(episodes), counts


def test_models_retrained_from_the_bag_alone_perform_as_online(
    graph, taught: Path, tmp_path: Path
) -> None:
    import subprocess

    out = tmp_path / "retrained"
    result = subprocess.run(
        ["retrain", str(taught / "bag"), "--task", "car_balance", "--out", str(out)],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert (out / "policy.pt").exists() and (out / "dynamics.pt").exists()
    episodes = evaluate(graph, out)
    assert successes(episodes) >= SUCCESSES_NEEDED, episodes
