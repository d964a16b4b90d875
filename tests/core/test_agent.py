"""The step-wise PILOTING agent used by the learner node and by retraining."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from taspl_core.method import checkpoints
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

# A cart on a line: s = [x, v], actions push left / nothing / right.
SPEC = TaskSpec(
    name="toy_cart",
    state_names=("x", "v"),
    observed=(0, 1),
    num_actions=3,
    e_o=(0.05, 0.05),
    weights=(1.0, 1.0),
)
DT = 0.1


def physics(s: np.ndarray, a: int) -> np.ndarray:
    x, v = s
    v = 0.95 * v + (a - 1) * 0.05
    return np.array([x + DT * v, v])


def new_agent(seed: int = 0, mode: str = "teach", explore_steps: int = 0) -> PilotingAgent:
    cfg = AgentConfig(explore_steps=explore_steps)
    return PilotingAgent.create(SPEC, (1.0, 0.5), (0.02, 0.05), cfg, seed=seed, mode=mode)


def tick(agent: PilotingAgent, s: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
    """One control tick as a robot runs it: act, the world moves, observe, learn."""
    s_next = physics(s, agent.act(s, h).action)
    agent.observe(s_next)
    agent.learn()
    return s_next


def explore(agent: PilotingAgent, steps: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-0.5, 0.5, 2)
    for t in range(steps):
        s = tick(agent, s)
        if t % 100 == 99:
            agent.end_episode()
            s = rng.uniform(-0.5, 0.5, 2)


def test_explore_phase_fits_f_then_switches_to_the_mode_asked_for() -> None:
    agent = new_agent(explore_steps=300)
    assert agent.mode == "explore"
    explore(agent, 299)
    assert agent.mode == "explore" and np.isnan(agent.fdm_loss)
    explore(agent, 1)
    assert agent.mode == "teach" and agent.explored == 300
    assert np.isfinite(agent.fdm_loss)


def test_explore_learns_dynamics_that_pick_the_right_push() -> None:
    agent = new_agent(explore_steps=500, mode="relearn_dynamics")
    explore(agent, 1500)
    s = np.array([0.0, 0.0])
    for a in range(3):
        predicted = agent.fdm.predict_all(s)[a]
        np.testing.assert_allclose(predicted, physics(s, a), atol=0.01)
    agent.set_mode("execute")
    # A desired velocity to the right needs the right push, to the left the left one.
    assert agent.iidm(s, np.array([0.0, 0.05])) == 2
    assert agent.iidm(s, np.array([0.0, -0.05])) == 0


def test_same_seed_same_networks_and_decisions_whatever_torch_global_state() -> None:
    """A graph run is repeatable: the learner's networks depend on its seed alone."""
    torch.manual_seed(123)
    a = new_agent(seed=3, explore_steps=200)
    torch.manual_seed(456)
    state = torch.get_rng_state()
    b = new_agent(seed=3, explore_steps=200)
    assert torch.equal(torch.get_rng_state(), state)  # the global generator left as it was
    for pa, pb in zip(
        [*a.policy.parameters(), *a.fdm.parameters()],
        [*b.policy.parameters(), *b.fdm.parameters()],
        strict=True,
    ):
        assert torch.equal(pa, pb)
    explore(a, 300)
    explore(b, 300)
    a.set_mode("execute")
    b.set_mode("execute")
    s = np.array([0.1, -0.02])
    assert a.fdm_loss == b.fdm_loss
    np.testing.assert_array_equal(a.fdm.predict_all(s), b.fdm.predict_all(s))
    other = new_agent(seed=4)
    assert not torch.equal(next(a.policy.parameters()), next(other.policy.parameters()))


def test_correction_updates_policy_at_once_and_is_counted() -> None:
    agent = new_agent(mode="teach")
    o = np.array([0.2, 0.0])
    before = agent.policy.predict(o).copy()
    decision = agent.act(o, h=np.array([-1, 0]))
    agent.learn()
    assert decision.corrected
    np.testing.assert_allclose(decision.o_des, o + np.array([-0.05, 0.0]))
    after = agent.policy.predict(o)
    assert after[0] < before[0]
    assert agent.corrections == 1 and agent.ignored_corrections == 0


def test_act_leaves_pi_o_to_learn_until_the_command_is_sent() -> None:
    """The learner sends the command between act() and learn(): pi_o's updates wait, and
    a tick whose learn() is left to the next act() makes the same run to the last bit."""
    split, late = new_agent(), new_agent()
    teacher = np.random.default_rng(5)
    s = np.array([0.2, 0.0])
    for t in range(60):
        h = teacher.integers(-1, 2, size=2) if t % 3 == 0 else None
        before = [p.detach().clone() for p in split.policy.parameters()]
        decision = split.act(s, h)
        untouched = all(
            torch.equal(a, b) for a, b in zip(before, split.policy.parameters(), strict=True)
        )
        assert untouched
        split.learn()
        assert decision.action == late.act(s, h).action
        s = physics(s, decision.action)
        split.observe(s)
        late.observe(s)
    late.learn()
    for a, b in zip(
        [*split.policy.parameters(), *split.fdm.parameters()],
        [*late.policy.parameters(), *late.fdm.parameters()],
        strict=True,
    ):
        assert torch.equal(a, b)
    assert split.corrections == late.corrections > 0
    assert split.policy_loss == late.policy_loss


def test_a_tick_not_learned_from_is_learned_from_before_the_next_act() -> None:
    forgetful, whole = new_agent(mode="teach"), new_agent(mode="teach")
    o = np.array([0.2, 0.0])
    forgetful.act(o, np.array([-1, 0]))
    forgetful.act(o, None)
    whole.act(o, np.array([-1, 0]))
    whole.learn()
    whole.act(o, None)
    for a, b in zip(forgetful.policy.parameters(), whole.policy.parameters(), strict=True):
        assert torch.equal(a, b)
    assert len(forgetful.demos) == 1


def test_relearn_dynamics_freezes_policy_and_ignores_corrections() -> None:
    agent = new_agent(mode="relearn_dynamics")
    policy_before = [p.detach().clone() for p in agent.policy.parameters()]
    fdm_before = [p.detach().clone() for p in agent.fdm.parameters()]
    s = np.array([0.1, 0.0])
    for _ in range(100):
        s = tick(agent, s, h=np.array([1, 1]))
    assert agent.corrections == 0 and agent.ignored_corrections == 100
    assert all(
        torch.equal(a, b) for a, b in zip(policy_before, agent.policy.parameters(), strict=True)
    )
    assert not all(
        torch.equal(a, b) for a, b in zip(fdm_before, agent.fdm.parameters(), strict=True)
    )


def test_teaching_a_toy_task_from_corrections() -> None:
    """A teacher that says 'towards the centre, and slow down' teaches pi_o to centre the cart."""
    agent = new_agent(seed=1, explore_steps=500, mode="relearn_dynamics")
    explore(agent, 1500)
    agent.set_mode("teach")
    rng = np.random.default_rng(1)

    def teacher(s: np.ndarray) -> np.ndarray:
        x, v = s
        desired_v = -0.5 * x
        return np.array([0, np.sign(desired_v - v) if abs(desired_v - v) > 0.01 else 0])

    for _ in range(6):
        s = rng.uniform(-0.5, 0.5, 2)
        for _ in range(100):
            s = tick(agent, s, teacher(s))
        agent.end_episode()
    agent.set_mode("execute")
    finals = []
    for _ in range(5):
        s = rng.uniform(-0.5, 0.5, 2)
        for _ in range(150):
            s = tick(agent, s)
        finals.append(abs(s[0]))
    assert max(finals) < 0.1, finals


def test_checkpoints_round_trip_and_refuse_the_wrong_task(tmp_path: Path) -> None:
    agent = new_agent(explore_steps=200)
    explore(agent, 200)
    agent.save(tmp_path)
    fresh = new_agent(seed=5)
    fresh.load(tmp_path)
    s = np.array([0.3, -0.1])
    np.testing.assert_allclose(fresh.fdm.predict_all(s), agent.fdm.predict_all(s))
    np.testing.assert_allclose(fresh.policy.predict(s), agent.policy.predict(s))

    other = TaskSpec("other", ("a", "b", "c"), (0,), 3, (0.1,), (1.0, 0.0, 0.0), lambda s: s[1:])
    wrong = PilotingAgent.create(other, (1, 1, 1), (1, 1, 1))
    kept = wrong.fdm
    with pytest.raises(ValueError, match="state_dim is 2, this task needs 3"):
        wrong.load(tmp_path, "dynamics")
    assert wrong.fdm is kept

    (tmp_path / "policy.pt").write_bytes(b"not a checkpoint")
    kept_policy = fresh.policy
    with pytest.raises(checkpoints.CheckpointError, match=r"policy\.pt: unreadable"):
        fresh.load(tmp_path, "both")
    assert fresh.policy is kept_policy


def test_an_agent_never_writes_over_the_checkpoint_it_loaded(tmp_path: Path) -> None:
    """Each agent saves its own version; the links name the newest, earlier ones stay."""
    taught = new_agent(explore_steps=200)
    explore(taught, 200)
    taught.save(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*-*.pt")}
    resumed = new_agent(seed=3)
    resumed.load(tmp_path)
    explore(resumed, 50)
    resumed.save(tmp_path)
    resumed.save(tmp_path)  # later saves of one agent replace its own version only
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*-0001.pt")} == before
    assert sorted(p.name for p in tmp_path.glob("*-*.pt")) == [
        "dynamics-0001.pt", "dynamics-0002.pt", "policy-0001.pt", "policy-0002.pt",
    ]  # fmt: skip
    assert (tmp_path / "policy.pt").resolve().name == "policy-0002.pt"


def test_unknown_mode_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="valid: explore, teach, execute, relearn_dynamics"):
        new_agent().set_mode("dance")


def test_an_angle_crossing_pi_is_stored_as_the_small_step_it_is() -> None:
    """The puck's bearing phi wraps at +-pi; f must learn the 0.04 rad step, not -6.24 rad."""
    spec = TaskSpec(
        name="bearing",
        state_names=("x", "phi"),
        observed=(0,),
        num_actions=3,
        e_o=(0.1,),
        weights=(1.0, 0.1),
        null_prior=lambda s: np.asarray(s)[..., 1:],
        angular=(1,),
    )
    agent = PilotingAgent.create(spec, (1.0, 1.0), (0.1, 0.1), AgentConfig(), seed=0)
    s, s_next = np.array([0.0, np.pi - 0.02]), np.array([0.1, -np.pi + 0.02])
    agent.dynamics.add(s, 1, s_next)
    _, _, stored = agent.dynamics.buffer.sample(1, np.random.default_rng(0))
    np.testing.assert_allclose(stored[0], [0.1, np.pi + 0.02])
    np.testing.assert_array_equal(spec.unwrap_next(s, s), s)
    with pytest.raises(ValueError, match="angular"):
        TaskSpec("bad", ("x",), (0,), 2, (0.1,), (1.0,), angular=(1,))


def test_explore_asked_for_keeps_exploring_and_f_learns_online() -> None:
    """After the initial phase, or with none, explore is open-ended: random actions, f on
    the online schedule, no refit of the initial phase and no switch."""
    agent = new_agent(explore_steps=100)
    explore(agent, 100)
    assert agent.mode == "teach" and agent.dynamics.seeded
    agent.set_mode("explore")
    fits = []
    original_fit = agent.dynamics.fit
    agent.dynamics.fit = lambda n: fits.append(n) or original_fit(n)
    explore(agent, 50)
    assert agent.mode == "explore" and agent.explored == 100
    assert fits == [agent.cfg.fdm_online_updates] * 5  # every T = 10 transitions
    never = new_agent(mode="explore")  # no initial phase asked for
    explore(never, 30)
    assert never.mode == "explore" and np.isfinite(never.fdm_loss)


def test_a_corrected_tick_runs_the_iidm_once() -> None:
    agent = new_agent()
    calls = []
    iidm = agent.iidm
    agent.iidm = lambda s, o, **options: calls.append(o) or iidm(s, o, **options)
    agent.act(np.array([0.2, 0.0]), np.array([1, 0]))
    assert len(calls) == 1


def test_a_save_with_one_non_finite_model_writes_neither(tmp_path: Path) -> None:
    """pi_o and f are a pair: a NaN f must not leave a new policy.pt beside the old f."""
    import torch

    agent = new_agent(explore_steps=200)
    explore(agent, 200)
    agent.save(tmp_path)
    before = {
        p.name: (p.readlink() if p.is_symlink() else p.read_bytes()) for p in tmp_path.iterdir()
    }
    with torch.no_grad():
        next(agent.fdm.parameters()).fill_(float("nan"))
    with pytest.raises(checkpoints.CheckpointError, match=r"dynamics\.pt: not saved"):
        agent.save(tmp_path)
    assert {
        p.name: (p.readlink() if p.is_symlink() else p.read_bytes()) for p in tmp_path.iterdir()
    } == before


def test_files_copied_in_are_kept_under_numbers_below_the_new_runs(tmp_path: Path) -> None:
    taught = new_agent(explore_steps=200)
    explore(taught, 200)
    taught.save(tmp_path / "a")
    for name in ("policy.pt", "dynamics.pt"):  # a user copies a checkpoint in, as plain files
        (tmp_path / name).write_bytes((tmp_path / "a" / name).read_bytes())
    new_agent(seed=2).save(tmp_path)
    assert sorted(p.name for p in tmp_path.glob("*-*.pt")) == [
        "dynamics-0001.pt", "dynamics-0002.pt", "policy-0001.pt", "policy-0002.pt",
    ]  # fmt: skip
    assert (tmp_path / "policy-0001.pt").read_bytes() == (tmp_path / "a" / "policy.pt").read_bytes()
    assert (tmp_path / "policy.pt").resolve().name == "policy-0002.pt"  # the newest


def test_the_last_actions_prediction_is_made_once_and_again_when_f_changes() -> None:
    """f's prediction of the last action's outcome serves the detector and the person's view
    alike; a fit, a loaded f or a reset between act() and observe() makes it anew."""
    agent = new_agent(mode="execute", explore_steps=300)
    explore(agent, 100)
    s = np.array([0.1, 0.0])
    a = agent.act(s).action
    first = agent.last_prediction()
    assert first is agent.last_prediction()  # one f pass, kept
    np.testing.assert_array_equal(first, agent.predict_next(s, a))
    agent.set_mode("execute")  # leaving the random steps early fits f on them
    fitted = agent.last_prediction()
    assert not np.array_equal(fitted, first)
    np.testing.assert_array_equal(fitted, agent.predict_next(s, a))
    agent.reset_dynamics()
    np.testing.assert_array_equal(agent.last_prediction(), agent.predict_next(s, a))
    agent.observe(physics(s, a))
    assert agent.last_prediction() is None  # no action since


@pytest.mark.parametrize("updates", [0, 200])
def test_when_teaching_ends_f_takes_teach_fit_updates_steps_on_e(updates: int) -> None:
    """teach -> execute fits f on all of E (cfg.teach_fit_updates); execute after relearning
    f, or with the setting 0, leaves f as it is."""

    def weights(agent: PilotingAgent) -> list[torch.Tensor]:
        return [p.detach().clone() for p in agent.fdm.parameters()]

    cfg = AgentConfig(explore_steps=0, teach_fit_updates=updates)
    agent = PilotingAgent.create(SPEC, (1.0, 0.5), (0.02, 0.05), cfg, seed=0, mode="teach")
    explore(agent, 300)
    before, version = weights(agent), agent.dynamics.version
    agent.set_mode("execute")
    changed = not all(torch.equal(a, b) for a, b in zip(before, weights(agent), strict=True))
    assert changed == bool(updates) and agent.dynamics.version == version + bool(updates)
    agent.set_mode("relearn_dynamics")
    explore(agent, 10)
    before = weights(agent)
    agent.set_mode("execute")
    assert all(torch.equal(a, b) for a, b in zip(before, weights(agent), strict=True))
