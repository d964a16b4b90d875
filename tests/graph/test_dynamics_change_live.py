"""The live graph: the world changes under the executing learner, unannounced, and it notices.

The whole lockstep car graph (sim, tracker, controller, learner in execute with
the models the demo's graph taught) runs nominal past the detector's warm-up
with no alarm; then the simulator switches to the push variant mid-episode
(SetVariant keep_state, no reset) and nobody tells the learner: within 10 s of
simulated time its LearnerStatus leaves execute (f relearned afresh, pi_o kept), and /diagnostics
carries its WARN saying so.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from taspl_msgs.msg import LearnerStatus
from taspl_msgs.srv import SetVariant
from tests.graph.e2e import WITH_THE_DEMO, demo_checkpoints

pytestmark = [pytest.mark.graph, pytest.mark.learning, WITH_THE_DEMO]


@pytest.fixture
def models(demo_report: Path, tmp_path: Path) -> Path:
    """The car's pi_o and f as the oracle taught them through the graph (the demo's)."""
    return demo_checkpoints(demo_report, "car_teach", tmp_path / "taught")


def sim_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def test_a_mid_episode_switch_to_push_is_detected_within_10_s(graph, models: Path) -> None:
    bringup = graph.spawn(
        [
            "bringup", "--task", "car_balance", "--teacher", "none", "--mode", "execute",
            "--load", "both", "--checkpoint-dir", str(models),
        ],
        name="bringup",
    )  # fmt: skip
    with (
        graph.subscription(LearnerStatus, "/taspl/status") as status,
        graph.subscription(DiagnosticArray, "/diagnostics") as diagnostics,
    ):
        # nominal: past the detector's 200-tick warm-up and as long again, no alarm
        graph.wait_until(lambda: bool(status) and status[-1].step >= 400, 240, "400 ticks")
        assert {s.mode for s in status} == {"execute"}, "a false alarm in the nominal world"
        push = SetVariant.Request(variant="push", keep_state=True)
        res = graph.call(SetVariant, "/sim/set_variant", push)
        assert res.success and "mid-episode" in res.message, res.message
        switched = sim_seconds(status[-1].header.stamp)
        graph.wait_until(lambda: status[-1].mode != "execute", 120, "the learner to notice")
        left = next(s for s in status if s.mode != "execute")
        assert sim_seconds(left.header.stamp) - switched <= 10.0
        assert left.mode == "explore"  # f afresh from N_e random steps: bench's reuse
        graph.wait_until(
            lambda: any(
                st.level == DiagnosticStatus.WARN and "the dynamics changed" in st.message
                for msg in diagnostics
                for st in msg.status
                if st.name == "learner"
            ),
            20,
            "the learner's WARN on /diagnostics",
        )
    assert bringup.alive, bringup.log()[-3000:]
    assert "the dynamics changed" in bringup.log()
