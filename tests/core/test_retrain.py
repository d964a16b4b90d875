"""Retraining rebuilds D and E from a bag's topics and fits the models on them."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from taspl_core.bags.bag_io import BagWriter, read_messages, recover
from taspl_core.bags.retraining import check_topics, extract, retrain
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.settings import AgentConfig
from taspl_core.nodes.bag_info import project_typestore
from taspl_core.robot.steps import CONTINUOUS_ACTION, StepBox, checked_action
from tests.core.test_agent import SPEC, new_agent, physics

TYPES = {
    "/taspl/state": "taspl_msgs/msg/TaskState",
    "/taspl/step": "taspl_msgs/msg/StepCommand",
    "/taspl/correction_applied": "taspl_msgs/msg/Correction",
    "/taspl/status": "taspl_msgs/msg/LearnerStatus",
}


OLD_DEFINITIONS = {
    "taspl_msgs/msg/TaskState": "std_msgs/Header header\nfloat64[] s\nstring[] names\n"
    "uint8[] observed\n",
    "taspl_msgs/msg/LearnerStatus": "std_msgs/Header header\nstring mode\nuint32 episode\n"
    "uint32 step\nfloat64 episode_return\nfloat64 feedback_rate\nfloat64 fdm_loss\n"
    "float64 policy_loss\nuint32 rejected\n",
}
"""TaskState and LearnerStatus as bags recorded them before they grew their last fields."""


def old_typestore():
    """The project's types with TaskState and LearnerStatus as they were."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    old = {}
    for name, text in OLD_DEFINITIONS.items():
        old.update(get_types_from_msg(text, name))
    store.register(old)
    store.register({k: v for k, v in project_typestore().fielddefs.items() if k not in old})
    return store


def write_teaching_bag(
    path: Path,
    episodes: int = 4,
    steps: int = 100,
    skip=(),
    store=None,
    killed=False,
    box: StepBox | None = None,
    late_clock: bool = False,
    late_service: bool = False,
    drop_end_state: bool = False,
) -> int:
    """A bag as a teaching run leaves it: the toy cart, random pushes, a teacher's corrections.
    Each episode is `steps` states the learner stepped from, then the state it ended at, with
    no step and the status between episodes (the next episode's number, episode_step 0).
    `killed`: flushed after each episode and never closed, as a recorder killed mid-run.
    `box`: continuous steps, the push a - 1 for box action a in [-1, 1]; a discrete step's
    push is its index - 1, its delta (index - 1) x 2 cm along x, as `box` would have it.
    `late_clock`: the status between episodes stamped like the state before the last, as a
    learner stamping it with a clock that had not yet caught up would. `late_service`: after
    each episode a service's status (the next episode's, at its first step) stamped like
    the last step's state by a lagging clock. `drop_end_state`: the state each episode
    ended at is not in the bag, as a real-time recorder may miss it (best effort), and each
    episode's first state has no step, as when a paused real-time learner drops it."""
    store = store or project_typestore()
    types = store.types

    class Build:  # a message by field name, leaving out fields the store's type lacks
        def __getitem__(self, name: str):
            cls = types[name]
            return lambda *args, **kw: cls(
                *args, **{k: v for k, v in kw.items() if k in cls.__dataclass_fields__}
            )

    t = Build()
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

    def header_of(tick: int):
        stamp = t["builtin_interfaces/msg/Time"](sec=tick // 20, nanosec=(tick % 20) * 50_000_000)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id="")

    def write_state(header, s: np.ndarray) -> None:
        state = t["taspl_msgs/msg/TaskState"](
            header=header, s=s, names=["x", "v"], observed=np.array([0, 1], np.uint8),
            units=["m", "m/s"],
        )  # fmt: skip
        write("/taspl/state", state)

    def write_status(header, episode: int, episode_step: int) -> None:
        status = t["taspl_msgs/msg/LearnerStatus"](
            header=header, mode="teach", episode=episode, step=tick, episode_return=0.0,
            feedback_rate=0.0, recent_feedback_rate=0.0, fdm_loss=0.0, policy_loss=0.0,
            rejected=0, episode_step=episode_step, episode_corrections=0, paused=False,
        )  # fmt: skip
        write("/taspl/status", status)

    for episode in range(episodes):
        s = rng.uniform(-0.5, 0.5, 2)
        if drop_end_state:  # and no step from the episode's first state (paused there)
            write_state(header_of(tick), rng.uniform(-0.5, 0.5, 2))
            tick += 1
        for n in range(steps):
            header = header_of(tick)
            write_state(header, s)
            write_status(header, episode, n + 1)
            if box is None:
                a, index = int(rng.integers(3)), None
                delta = (0.02 * (a - 1), 0.0, 0.0)
            else:
                b = float(rng.uniform(-1.0, 1.0))
                a, index, delta = b + 1.0, CONTINUOUS_ACTION, box.delta([b])
            vec = t["geometry_msgs/msg/Vector3"](*(float(v) for v in delta))
            step = t["taspl_msgs/msg/StepCommand"](header, a if index is None else index, vec)
            write("/taspl/step", step)
            if tick % 5 == 0:
                h = np.array([0, -np.sign(s[0])], dtype=np.int8)
                write(
                    "/taspl/correction_applied", t["taspl_msgs/msg/Correction"](header, h, "oracle")
                )
                corrections += 1
            s = physics(s, a)
            tick += 1
        if not drop_end_state:
            write_state(header_of(tick), s)  # the episode ends here: no step
        write_status(header_of(tick - 1 if late_clock else tick), episode + 1, 0)
        if late_service:
            write_status(header_of(tick - 1), episode + 1, 1)
        tick += 3  # the reset between episodes
        if killed:
            bag.flush()
    if not killed:
        bag.close()
    return corrections


def toy_steps(box: StepBox, continuous: bool):
    """checked_action for the toy cart whose three discrete steps are box's -1, 0 and +1."""
    toy = SimpleNamespace(steps=box, actions=box.delta(np.array([[-1.0], [0.0], [1.0]])))
    return checked_action(toy, continuous, 1e-6)


def test_extract_pairs_and_triplets_respecting_episodes(tmp_path: Path) -> None:
    corrections = write_teaching_bag(tmp_path / "bag")
    data = extract([tmp_path / "bag"], new_agent(), project_typestore())
    o, o_hat = data.pairs
    assert len(o) == corrections
    np.testing.assert_allclose(o_hat[:, 0], o[:, 0])  # h was 0 on x
    np.testing.assert_allclose(np.abs(o_hat[:, 1] - o[:, 1]), SPEC.e_o[1])
    s, a, s2 = data.triplets
    assert len(s) == 4 * 100  # every step, its successor the episode's last state for the last
    for i in [*range(0, len(s), 37), 99, 100]:
        np.testing.assert_allclose(s2[i], physics(s[i], a[i]))


def test_e_does_not_depend_on_when_the_status_between_episodes_was_stamped(
    tmp_path: Path,
) -> None:
    """A learner once stamped it with its clock, a tick early or not as DDS delivered /clock:
    E lost the transitions it relabelled, and the retrained f differed run to run."""
    bags = {
        "on_time": {},
        "late": {"late_clock": True},
        "late_service": {"late_service": True},
        "both": {"late_clock": True, "late_service": True},
    }
    for name, late in bags.items():
        write_teaching_bag(tmp_path / name, **late)
    on_time, *others = (extract([tmp_path / b], new_agent(), project_typestore()) for b in bags)
    assert len(on_time.triplets[0]) == 4 * 100
    for other in others:
        for x, y in zip(on_time.triplets, other.triplets, strict=True):
            np.testing.assert_array_equal(x, y)


def test_a_step_is_never_paired_with_the_next_episodes_state(tmp_path: Path) -> None:
    """Real time: the recorder missed the state an episode ended at, and the next episode's
    first state has no step: the last step has no successor, not that state."""
    write_teaching_bag(tmp_path / "bag", drop_end_state=True)
    s, a, s2 = extract([tmp_path / "bag"], new_agent(), project_typestore()).triplets
    assert len(s) == 4 * 99
    np.testing.assert_allclose(s2, [physics(x, u) for x, u in zip(s, a, strict=True)])


def test_a_bag_recorded_before_the_messages_grew_fields_still_retrains(tmp_path: Path) -> None:
    corrections = write_teaching_bag(tmp_path / "old", episodes=2, store=old_typestore())
    data = extract([tmp_path / "old"], new_agent(), project_typestore())
    assert len(data.pairs[0]) == corrections and len(data.triplets[0]) == 2 * 100
    (_, _, first), *_ = read_messages([tmp_path / "old"], ["/taspl/state"], project_typestore())
    assert first.names == ["x", "v"] and not hasattr(first, "units")  # read as recorded


def test_an_old_bag_cut_off_is_recovered_with_its_own_types(tmp_path: Path) -> None:
    write_teaching_bag(tmp_path / "old", episodes=2, store=old_typestore(), killed=True)
    assert not (tmp_path / "old" / "metadata.yaml").exists()
    info = recover(tmp_path / "old", tmp_path / "saved", project_typestore())
    assert info.topics and all(t.count > 0 for t in info.topics)
    states = list(read_messages([tmp_path / "saved"], ["/taspl/state"], project_typestore()))
    assert len(states) > 50 and states[0][2].names == ["x", "v"]


def test_retrained_dynamics_predict_the_recorded_physics(tmp_path: Path) -> None:
    write_teaching_bag(tmp_path / "bag", episodes=10)
    agent = new_agent()
    data = extract([tmp_path / "bag"], agent, project_typestore())
    result = retrain(agent, data, "both", policy_updates=300, fdm_updates=1500, progress=False)
    assert result["triplets"] == 10 * 100 and result["pairs"] > 0
    s = np.array([0.1, 0.02])
    for action in range(3):
        np.testing.assert_allclose(agent.fdm.predict_all(s)[action], physics(s, action), atol=0.01)
    # The teacher always asked to slow towards -sign(x): pi_o learned that.
    assert agent.policy.predict(np.array([0.3, 0.0]))[1] < 0
    assert agent.policy.predict(np.array([-0.3, 0.0]))[1] > 0


def test_continuous_steps_retrain_a_continuous_f_and_are_refused_by_a_discrete_one(
    tmp_path: Path,
) -> None:
    """E's actions are the box actions of the steps' deltas: f learns the push of an action
    no discrete step has. A discrete agent cannot index them: its f is refused with why,
    while its pi_o still retrains from the corrections."""
    box = StepBox(axes=((1.0, 0.0, 0.0),), scale=0.02)
    write_teaching_bag(tmp_path / "bag", episodes=10, box=box)
    spec = SPEC.with_continuous_actions(1)
    agent = PilotingAgent.create(spec, (1.0, 0.5), (0.02, 0.05), AgentConfig(iidm="cem"), seed=0)
    data = extract([tmp_path / "bag"], agent, project_typestore(), toy_steps(box, True))
    s, a, s2 = data.triplets
    assert a.shape == (10 * 100, 1) and len(np.unique(a)) == len(a) and not data.refused
    for i in range(0, len(s), 37):
        np.testing.assert_allclose(s2[i], physics(s[i], a[i, 0] + 1.0))
    retrain(agent, data, "dynamics", policy_updates=0, fdm_updates=1500, progress=False)
    x = np.array([0.1, 0.02])
    for b in (-0.8, 0.6):
        np.testing.assert_allclose(
            agent.predict_next(x, np.array([b])), physics(x, b + 1), atol=0.01
        )

    discrete = new_agent()
    data = extract([tmp_path / "bag"], discrete, project_typestore())
    assert "action 4294967295 is none of" in data.refused and "--iidm cem" in data.refused
    before = discrete.policy.predict(x)
    for which in ("dynamics", "both"):  # refused before pi_o is touched
        with pytest.raises(ValueError, match="action 4294967295 is none of"):
            retrain(discrete, data, which, policy_updates=10, fdm_updates=10, progress=False)
    np.testing.assert_array_equal(discrete.policy.predict(x), before)
    assert retrain(discrete, data, "policy", policy_updates=10, fdm_updates=0, progress=False)
    checked = extract([tmp_path / "bag"], discrete, project_typestore(), toy_steps(box, False))
    assert "retrain f with --iidm cem, or pi_o alone with --which policy" in checked.refused
    with pytest.raises(ValueError, match="need the step_action"):
        extract([tmp_path / "bag"], agent, project_typestore())


def test_a_continuous_f_retrains_from_discrete_steps_and_refuses_steps_off_its_axes(
    tmp_path: Path,
) -> None:
    """A bag of discrete steps: the continuous agent's actions are their deltas' box actions
    (index - 1 here); a step along an axis the box lacks is refused, not projected."""
    write_teaching_bag(tmp_path / "bag", episodes=2)
    agent = PilotingAgent.create(
        SPEC.with_continuous_actions(1), (1.0, 0.5), (0.02, 0.05), AgentConfig(iidm="cem")
    )
    along_x = StepBox(axes=((1.0, 0.0, 0.0),), scale=0.02)
    data = extract([tmp_path / "bag"], agent, project_typestore(), toy_steps(along_x, True))
    s, a, s2 = data.triplets
    assert set(np.unique(a)) == {-1.0, 0.0, 1.0}
    for i in range(0, len(s), 23):
        np.testing.assert_allclose(s2[i], physics(s[i], a[i, 0] + 1.0))
    along_y = StepBox(axes=((0.0, 1.0, 0.0),), scale=0.02)
    data = extract([tmp_path / "bag"], agent, project_typestore(), toy_steps(along_y, True))
    assert "is no continuous step" in data.refused and not len(data.triplets[0])
    # a discrete f checks each step's delta too: these are another task's steps
    data = extract([tmp_path / "bag"], new_agent(), project_typestore(), toy_steps(along_y, False))
    assert "is not the task's" in data.refused and not len(data.triplets[0])
    data = extract([tmp_path / "bag"], new_agent(), project_typestore(), toy_steps(along_x, False))
    assert not data.refused and len(data.triplets[0]) == 2 * 100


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
