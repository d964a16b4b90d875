"""Object pulling end to end: taught by the oracle, then run with a longer string.

Criterion: the mean Hausdorff distance between the puck's path and the
reference path over the evaluation episodes stays under HAUSDORFF_BOUND_M
for the taught pi_o: half of the 0.49 m of a puck that is never moved (the
untaught pi_o asks to stay). For scale: the closed-form expert acting
through the true dynamics reaches 0.090 m (0.25 m string),
docs/robot-world.md. The run is repeatable on one kind of CPU (fixed seeds,
lockstep; floating point differs between CPUs). With the puck's learner
settings (steer, look-ahead 2, an ensemble of five f's, the relearn bonus,
the IIDM's own w) and TEACH_EPISODES of teaching (3 of exploration among
them, about the bench's 4000 teaching steps), seed 0's taught puck reaches
the goal in 10 of the 12 episodes on the AMD VM (docs/benchmarks.md, "The
demo" and "The puck in the graph").

With the 0.40 m string the same pi_o, frozen, with f learned afresh in that
world (2000 exploration steps, then online while pi_o acts) and no
corrections, is held to the same bound over the relearn episodes that follow,
then over EVAL execute episodes with that f, as the original was judged. The
teaching and the long string's relearning are the demo's runs (`demo_report`,
taught once per session); the execute runs are this test's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.graph.e2e import (
    WITH_THE_DEMO,
    corrections,
    demo_checkpoints,
    demo_episodes,
    read_episodes,
    run_phase,
)

pytestmark = [pytest.mark.graph, pytest.mark.learning, WITH_THE_DEMO]
HAUSDORFF_BOUND_M = 0.25
EVAL = 5
TEACH_EPISODES = demo_episodes("puck_teach")
"""The demo's puck teaching (12: 3 of them the 2000 random steps)."""


def mean_hausdorff(episodes: list[dict[str, str]]) -> float:
    return float(np.mean([float(e["metric"]) for e in episodes]))


def execute(graph, checkpoints: Path, *flags: str) -> list[dict[str, str]]:
    return run_phase(
        graph,
        checkpoints,
        *("--task", "object_pulling", "--teacher", "none", "--mode", "execute", "--load", "both"),
        *("--episodes", str(EVAL), *flags),
    )


def test_puck_taught_and_reused_with_a_longer_string(
    graph, demo_report: Path, tmp_path: Path
) -> None:
    taught = read_episodes(demo_report / "checkpoints" / "puck_teach" / "episodes.csv")
    assert len(taught) == TEACH_EPISODES and corrections(taught) > 0, taught
    executed = execute(graph, demo_checkpoints(demo_report, "puck_teach", tmp_path / "online"))
    assert corrections(executed) == 0, executed
    assert mean_hausdorff(executed) < HAUSDORFF_BOUND_M, executed

    reused = read_episodes(demo_report / "checkpoints" / "puck_long_string" / "episodes.csv")
    assert corrections(reused) == 0, reused
    last = [e for e in reused if e["mode"] == "relearn_dynamics"]
    assert last, reused
    assert mean_hausdorff(last) < HAUSDORFF_BOUND_M, reused
    # Then judged as the original was: EVAL episodes of pi_o with the relearned f.
    long_string = execute(
        graph,
        demo_checkpoints(demo_report, "puck_long_string", tmp_path / "long_string"),
        *("--variant", "long_string"),
    )
    assert mean_hausdorff(long_string) < HAUSDORFF_BOUND_M, long_string
