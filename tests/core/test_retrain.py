"""Retraining rebuilds D and E from a bag's topics and fits the models on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taspl_core.bags.bag_io import BagWriter
from taspl_core.bags.retraining import check_topics, extract, retrain
from taspl_core.nodes.bag_info import project_typestore
from tests.core.test_agent import SPEC, new_agent, physics

TYPES = {
    "/taspl/state": "taspl_msgs/msg/TaskState",
    "/taspl/step": "taspl_msgs/msg/StepCommand",
    "/taspl/correction_applied": "taspl_msgs/msg/Correction",
    "/taspl/status": "taspl_msgs/msg/LearnerStatus",
}


def write_teaching_bag(path: Path, episodes: int = 4, steps: int = 100, skip=()) -> int:
    """A bag as a teaching run leaves it: the toy cart, random pushes, a teacher's corrections."""
    store = project_typestore()
    t = store.types
    bag = BagWriter(path, store)
    for topic, msgtype in TYPES.items():
        if topic not in skip:
            bag.add_topic(topic, msgtype)
    rng = np.random.default_rng(0)
    tick = 0
    corrections = 0

    def write(topic: str, msg) -> None:
        if topic not in skip:
            bag.write(topic, tick * 50_000_000, store.serialize_cdr(msg, TYPES[topic]))

    for episode in range(episodes):
        s = rng.uniform(-0.5, 0.5, 2)
        for _ in range(steps):
            stamp = t["builtin_interfaces/msg/Time"](
                sec=tick // 20, nanosec=(tick % 20) * 50_000_000
            )
            header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="")
            write(
                "/taspl/state",
                t["taspl_msgs/msg/TaskState"](header, s, ["x", "v"], np.array([0, 1], np.uint8)),
            )
            write(
                "/taspl/status",
                t["taspl_msgs/msg/LearnerStatus"](
                    header, "teach", episode, tick, 0.0, 0.0, 0.0, 0.0, 0
                ),
            )
            a = int(rng.integers(3))
            vec = t["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)
            write("/taspl/step", t["taspl_msgs/msg/StepCommand"](header, a, vec))
            if tick % 5 == 0:
                h = np.array([0, -np.sign(s[0])], dtype=np.int8)
                write(
                    "/taspl/correction_applied", t["taspl_msgs/msg/Correction"](header, h, "oracle")
                )
                corrections += 1
            s = physics(s, a)
            tick += 1
        tick += 3  # the reset between episodes
    bag.close()
    return corrections


def test_extract_pairs_and_triplets_respecting_episodes(tmp_path: Path) -> None:
    corrections = write_teaching_bag(tmp_path / "bag")
    data = extract([tmp_path / "bag"], new_agent(), project_typestore())
    o, o_hat = data.pairs
    assert len(o) == corrections
    np.testing.assert_allclose(o_hat[:, 0], o[:, 0])  # h was 0 on x
    np.testing.assert_allclose(np.abs(o_hat[:, 1] - o[:, 1]), SPEC.e_o[1])
    s, a, s2 = data.triplets
    assert len(s) == 4 * 99  # the last state of each episode has no successor in it
    for i in range(0, len(s), 37):
        np.testing.assert_allclose(s2[i], physics(s[i], a[i]))


def test_retrained_dynamics_predict_the_recorded_physics(tmp_path: Path) -> None:
    write_teaching_bag(tmp_path / "bag", episodes=10)
    agent = new_agent()
    data = extract([tmp_path / "bag"], agent, project_typestore())
    result = retrain(agent, data, "both", policy_updates=300, fdm_updates=1500, progress=False)
    assert result["triplets"] == 10 * 99 and result["pairs"] > 0
    s = np.array([0.1, 0.02])
    for action in range(3):
        np.testing.assert_allclose(agent.fdm.predict_all(s)[action], physics(s, action), atol=0.01)
    # The teacher always asked to slow towards -sign(x): pi_o learned that.
    assert agent.policy.predict(np.array([0.3, 0.0]))[1] < 0
    assert agent.policy.predict(np.array([-0.3, 0.0]))[1] > 0


def test_a_bag_without_the_topics_is_refused_by_name(tmp_path: Path) -> None:
    write_teaching_bag(tmp_path / "bag", episodes=1, skip={"/taspl/step", "/taspl/status"})
    check_topics([tmp_path / "bag"], "policy")
    with pytest.raises(
        ValueError, match="lacks /taspl/status, /taspl/step, needed to retrain dynamics"
    ):
        check_topics([tmp_path / "bag"], "dynamics")


@pytest.mark.parametrize("damage", ["truncated", "no_metadata"])
def test_retrain_on_a_damaged_bag_is_one_line(tmp_path: Path, capsys, damage: str) -> None:
    from taspl_core.nodes import retrain as retrain_cli

    bag = tmp_path / "bag"
    write_teaching_bag(bag, episodes=2)
    mcap = next(bag.glob("*.mcap"))
    if damage == "truncated":
        mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    else:
        (bag / "metadata.yaml").unlink()
    with pytest.raises(SystemExit) as stopped:
        retrain_cli.main([str(bag), "--task", "car_balance", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert stopped.value.code == 1
    assert err.startswith(f"retrain: cannot read bag {bag}") and err.count("\n") == 1, err
    assert "bag_info --recover" in err and not (tmp_path / "out").exists()
