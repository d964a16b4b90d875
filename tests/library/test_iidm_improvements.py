"""The agent's settings beyond the thesis's IIDM, each pinned on a case it must change:
the look-ahead, the ensemble f and its uncertainty penalty, n(s, o_des) (`steer`) and
the agent's own w (`iidm_weights`)."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch

from taspl_core.method import checkpoints
from taspl_core.method.agent import PilotingAgent, iidm_for
from taspl_core.method.dynamics import new_fdm
from taspl_core.method.iidm import IIDM, true_model
from taspl_core.method.models import FdmEnsemble, ForwardModel, Trainer, fdm_loss
from taspl_core.method.settings import AgentConfig, flat_settings, from_flat
from taspl_core.method.task_spec import TaskSpec

# A delayed toy: s = [x, v]; an action sets v, and x moves by the v of the step before.
# One step after any action x has not moved, so only a look-ahead sees where it goes.
VELOCITIES = np.array([0.0, 1.0, -1.0])
DELAYED = TaskSpec(
    name="delayed",
    state_names=("x", "v"),
    observed=(0,),
    num_actions=3,
    e_o=(1.0,),
    weights=(1.0, 0.0),
    null_prior=lambda s: np.asarray(s)[..., 1:],
)


def delayed_true(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    s = np.atleast_2d(s)
    return np.stack([s[:, 0] + s[:, 1], VELOCITIES[np.asarray(a)]], axis=1)


def test_the_look_ahead_picks_the_action_a_two_step_true_model_would() -> None:
    model = true_model(delayed_true, 3)
    s, o_des = np.array([0.0, 0.0]), np.array([-1.0])
    one = IIDM(DELAYED, model)
    two = IIDM(DELAYED, model, horizon=2)
    assert np.ptp(one.costs(s, o_des)) == 0.0  # one step: every action looks the same
    by_hand = [
        np.sum((delayed_true(delayed_true(s, [a]), [a])[0, :1] - o_des) ** 2) for a in range(3)
    ]
    assert two(s, o_des) == int(np.argmin(by_hand)) == 2
    assert two(s, np.array([1.0])) == 1


def test_the_horizon_and_the_penalty_are_checked() -> None:
    with pytest.raises(ValueError, match="at least one control period"):
        IIDM(DELAYED, true_model(delayed_true, 3), horizon=0)
    with pytest.raises(ValueError, match="no n\\(s, o_des\\)"):
        IIDM(DELAYED, true_model(delayed_true, 3), steer=True)


def test_the_uncertainty_penalty_avoids_the_action_the_members_disagree_on() -> None:
    # Two members: action 0 lands 0.3 short for both; action 1 lands on the target on
    # average, but one member says +1 and the other -1.
    def members(s: np.ndarray) -> np.ndarray:
        base = np.zeros((2, 3, 2))
        base[:, 0, 0] = 0.7
        base[:, 1, 0] = [2.0, 0.0]
        base[:, 2, 0] = -1.0
        return base

    s, o_des = np.zeros(2), np.array([1.0])
    assert IIDM(DELAYED, members)(s, o_des) == 1
    assert IIDM(DELAYED, members, uncertainty=1.0)(s, o_des) == 0
    # negative, a bonus: the action whose outcome f knows least (action 1 again, even when
    # the target is where action 0 lands)
    assert IIDM(DELAYED, members)(s, np.array([0.7])) == 0
    assert IIDM(DELAYED, members, uncertainty=-1.0)(s, np.array([0.7])) == 1


def test_the_agents_own_w_changes_the_choice_and_the_tasks_is_the_default() -> None:
    # s = [0, 0], o_des = 1, n(s) = v = 0. Action 1 lands x on o_des but sets v to 1;
    # action 2 lands x 0.1 short and leaves v. The task's w (1, 0) ignores v: action 1.
    def outcomes(s: np.ndarray) -> np.ndarray:
        return np.array([[0.0, 0.0], [1.0, 1.0], [0.9, 0.0]])

    s, o_des = np.zeros(2), np.array([1.0])
    assert iidm_for(DELAYED, outcomes, AgentConfig())(s, o_des) == 1
    # as the learner's parameters and YAML give it: a list of numbers
    cfg = from_flat(AgentConfig(), {"iidm_weights": [1, 1]})
    assert cfg.iidm_weights == (1.0, 1.0) and isinstance(cfg.iidm_weights[0], float)
    with pytest.raises(ValueError, match="iidm_weights is a number, not 'a'"):
        from_flat(AgentConfig(), {"iidm_weights": ["a", 1]})
    assert iidm_for(DELAYED, outcomes, cfg)(s, o_des) == 2
    assert dict((n, v) for n, v, _ in flat_settings(AgentConfig()))["iidm_weights"] == []
    for bad in [(1.0,), (1.0, -0.5), (0.0, 0.0), (1.0, float("nan"))]:
        with pytest.raises(ValueError, match="iidm_weights needs 2 non-negative values"):
            iidm_for(DELAYED, outcomes, AgentConfig(iidm_weights=bad))


def _ensemble(seed: int = 0) -> FdmEnsemble:
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return FdmEnsemble([ForwardModel(2, 3, (32, 32), (1.0, 1.0), (1.0, 1.0)) for _ in range(5)])


def test_ensemble_disagreement_rises_off_the_data() -> None:
    rng = np.random.default_rng(0)
    fdm = _ensemble()
    trainer = Trainer(fdm, 0.005)
    for _ in range(600):
        batches = []
        for _ in range(fdm.num_members):
            s = np.column_stack([rng.uniform(-1, 1, 64), rng.choice(VELOCITIES, 64)])
            a = rng.integers(3, size=64)
            batches.append((s, a, delayed_true(s, a)))
        s, a, s2 = (np.stack(p) for p in zip(*batches, strict=True))
        trainer.step(fdm_loss(fdm, s, a, s2))

    def spread(x: float) -> float:
        return float(fdm.predict_all(np.array([x, 0.0])).std(axis=0).mean())

    near, far = np.mean([spread(x) for x in (-0.5, 0.0, 0.5)]), spread(6.0)
    assert far > 5 * near, (near, far)
    # trained, the members agree with the truth on the data
    pred = fdm.predict_all(np.array([0.5, 1.0])).mean(axis=0)
    np.testing.assert_allclose(
        pred, delayed_true(np.array([[0.5, 1.0]] * 3), np.arange(3)), atol=0.1
    )


def test_an_ensemble_checkpoint_reads_back_as_the_same_ensemble(tmp_path) -> None:
    fdm = _ensemble()
    checkpoints.save(tmp_path / "dynamics.pt", fdm, "delayed", DELAYED.state_names)
    back, meta = checkpoints.load(tmp_path / "dynamics.pt", "fdm", "delayed", state_dim=2)
    assert meta["members"] == 5 and isinstance(back, FdmEnsemble)
    s = np.array([0.3, -1.0])
    np.testing.assert_array_equal(back.predict_all(s), fdm.predict_all(s))


def _members(seed: int = 0) -> list[ForwardModel]:
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return [ForwardModel(2, 3, (32, 32), (1.0, 1.0), (0.5, 1.0)) for _ in range(5)]


def test_each_member_of_the_stacked_ensemble_learns_bit_for_bit_as_a_model_of_its_own() -> None:
    # The ensemble trains its members in one batched pass; the figures measured when they
    # were K separate models must stay what the code gives.
    alone = _members()
    fdm = FdmEnsemble(copy.deepcopy(alone))
    trainer = Trainer(fdm, 0.005)
    # the reference: K models of their own, one loss over their stacked predictions (the
    # ensemble as it was before its weights were stacked)
    opt = torch.optim.Adam([p for m in alone for p in m.parameters()], lr=0.005, foreach=False)
    rng = np.random.default_rng(1)
    for _ in range(50):
        s = rng.uniform(-1, 1, (5, 16, 2))
        a = rng.integers(3, size=(5, 16))
        s2 = np.stack([delayed_true(s[k], a[k]) for k in range(5)])
        trainer.step(fdm_loss(fdm, s, a, s2))
        s_t, a_t = torch.as_tensor(s, dtype=torch.float32), torch.as_tensor(a)
        pred = torch.stack([m(s_t[k], a_t[k]) for k, m in enumerate(alone)])
        target = torch.as_tensor(s2, dtype=torch.float32)
        opt.zero_grad()
        (((pred - target) / fdm.delta_scale) ** 2).mean().backward()
        opt.step()
    state = np.array([0.3, -1.0])
    together = fdm.predict_all(state)
    for k, m in enumerate(alone):
        np.testing.assert_array_equal(together[k], m.predict_all(state))
    # the look-ahead's per-member states, too
    ahead = fdm.predict_all(together)
    np.testing.assert_array_equal(ahead[2], alone[2].predict_all(together[2]))
    # and one state, as ForwardModel takes it: each member's next state
    one = fdm(torch.tensor([0.3, -1.0]), torch.tensor(2))
    assert one.shape == (5, 2)
    torch.testing.assert_close(one[4], alone[4](torch.tensor([0.3, -1.0]), torch.tensor(2)))


def test_an_ensemble_saved_as_separate_members_still_loads(tmp_path) -> None:
    members = _members(seed=3)
    old_layout = {"state_scale": torch.ones(2), "delta_scale": torch.tensor([0.5, 1.0])}
    for k, m in enumerate(members):
        old_layout |= {f"members.{k}.{key}": value for key, value in m.state_dict().items()}
    fdm = _ensemble()
    checkpoints.save(tmp_path / "dynamics.pt", fdm, "delayed", DELAYED.state_names)
    blob = torch.load(tmp_path / "dynamics.pt", weights_only=True)
    torch.save(blob | {"state_dict": old_layout}, tmp_path / "dynamics.pt")
    back, _ = checkpoints.load(tmp_path / "dynamics.pt", "fdm", "delayed", state_dim=2)
    s = np.array([0.3, -1.0])
    np.testing.assert_array_equal(
        back.predict_all(s), np.stack([m.predict_all(s) for m in members])
    )


def test_models_that_do_not_fit_the_agent_are_refused_on_adopt_and_nothing_changes() -> None:
    # what the executing agent of bench_dynamics_change met as a matmul error a minute in
    agent = PilotingAgent.create(DELAYED, (1.0, 1.0), (1.0, 1.0), AgentConfig(), seed=0)
    policy, fdm, iidm = agent.policy, agent.fdm, agent.iidm
    wider = PilotingAgent.create(
        DELAYED, (1.0, 1.0), (1.0, 1.0), AgentConfig(fdm_ensemble=3), seed=1
    )
    other = dataclasses.replace(DELAYED, name="other", observed=(0, 1), e_o=(1.0, 1.0))
    seeing_more = PilotingAgent.create(other, (1.0, 1.0), (1.0, 1.0), AgentConfig(), seed=2)
    for models, told in (({"fdm": wider.fdm}, "fdm: an f of 3 member"),
                         ({"policy": seeing_more.policy}, "policy: obs_dim is 2, this task needs 1"),
                         ({"policy": wider.policy, "fdm": new_fdm(  # a good pi_o, a bad f
                             dataclasses.replace(DELAYED, num_actions=4), (1.0, 1.0), (1.0, 1.0),
                             AgentConfig())}, "fdm: num_actions is 4, this task needs 3")):  # fmt: skip
        with pytest.raises(checkpoints.CheckpointError, match=told):
            agent.adopt(**models)
        assert agent.policy is policy and agent.fdm is fdm and agent.iidm is iidm
    agent.adopt(wider.policy, PilotingAgent.create(DELAYED, (1.0, 1.0), (1.0, 1.0)).fdm)
    assert agent.policy is wider.policy and agent.iidm is not iidm


def test_an_f_of_another_size_is_refused_and_the_agents_models_kept(tmp_path) -> None:
    cfg = AgentConfig(fdm_ensemble=3, uncertainty_penalty=0.5)
    single = PilotingAgent.create(DELAYED, (1.0, 1.0), (1.0, 1.0), AgentConfig(), seed=0)
    single.save(tmp_path)
    ensemble = PilotingAgent.create(DELAYED, (1.0, 1.0), (1.0, 1.0), cfg, seed=1)
    kept = ensemble.fdm
    with pytest.raises(checkpoints.CheckpointError, match="set fdm_ensemble=1 to use"):
        ensemble.load(tmp_path, "dynamics")
    assert ensemble.fdm is kept and ensemble.iidm.uncertainty == 0.5
    # a single f saved before checkpoints named their members still loads as one
    path = tmp_path / "dynamics.pt"
    blob = torch.load(path, weights_only=True)
    del blob["meta"]["members"]
    path.unlink()
    torch.save(blob, path)
    assert single.load(tmp_path, "dynamics") == [path]
    # the task is named before the size, and a member count that is no count is refused
    for meta, told in (({"task": "other"}, "trained for task 'other'"),
                       ({"members": 0}, "an f of 0 members; refused"),
                       ({"members": True}, "an f of True members; refused")):  # fmt: skip
        path.unlink()
        torch.save({**blob, "meta": {**blob["meta"], **meta}}, path)
        with pytest.raises(checkpoints.CheckpointError, match=told):
            ensemble.load(tmp_path, "dynamics")


def test_the_agent_builds_f_and_the_iidm_from_its_settings() -> None:
    cfg = AgentConfig(fdm_ensemble=3, uncertainty_penalty=0.5, iidm_horizon=2)
    agent = PilotingAgent.create(DELAYED, (1.0, 1.0), (1.0, 1.0), cfg, seed=0)
    assert isinstance(agent.fdm, FdmEnsemble) and agent.fdm.num_members == 3
    assert agent.iidm.horizon == 2 and agent.iidm.uncertainty == 0.5
    bonus = PilotingAgent.create(
        DELAYED, (1.0, 1.0), (1.0, 1.0), dataclasses.replace(cfg, disagreement_bonus=2.0)
    )
    bonus.set_mode("relearn_dynamics")
    assert bonus.iidm.uncertainty == -2.0  # seeks f's spread while f relearns
    bonus.set_mode("execute")
    assert bonus.iidm.uncertainty == 0.5
    assert agent.iidm.predict(np.zeros(2)).shape == (3, 3, 2)
    rng = np.random.default_rng(1)
    for _ in range(cfg.explore_steps + 30):  # explore, fit, then act through the IIDM
        s = np.array([rng.uniform(-1, 1), rng.choice(VELOCITIES)])
        d = agent.act(s)
        agent.observe(delayed_true(s, [d.action])[0])
    assert agent.mode == "teach" and np.isfinite(agent.fdm_loss)
    with pytest.raises(ValueError, match="fdm_ensemble"):
        new_fdm(DELAYED, (1.0, 1.0), (1.0, 1.0), dataclasses.replace(cfg, fdm_ensemble=0))


def test_the_puck_steers_the_string_towards_o_des_only_when_asked() -> None:
    from taspl_sim.tasks.object_pulling import ObjectPullingTask
    from taspl_sim.tasks.world import TaskWorld

    world = TaskWorld(ObjectPullingTask())
    s = world.reset(np.random.default_rng(0))
    spec = world.task.spec
    model = true_model(world.true_dynamics, spec.num_actions)
    # pi_o wants the puck to go a little to the side of the string (+90 degrees)
    side = np.array([np.cos(s[3] + np.pi / 2), np.sin(s[3] + np.pi / 2)])
    o_des = s[:2] + 0.02 * side
    keep, steer = IIDM(spec, model), IIDM(spec, model, steer=True)
    target = steer.target(s, o_des)
    assert target[3] == pytest.approx(s[3] + np.pi / 2 - 2 * np.pi * (s[3] > np.pi / 2))
    moved = world.task.actions[steer(s, o_des)][:2]
    assert moved @ side > 0.004  # the tool swings the string round towards o_des
    assert world.task.actions[keep(s, o_des)][:2] @ side < moved @ side


def test_angles_are_compared_the_short_way_round() -> None:
    spec = dataclasses.replace(
        DELAYED, weights=(0.0, 1.0), null_prior=lambda s: np.array([np.pi - 0.01]), angular=(1,)
    )
    iidm = IIDM(spec, lambda s: np.array([[0.0, -np.pi + 0.01], [0.0, 0.5], [0.0, 3.0]]))
    assert iidm(np.zeros(2), np.zeros(1)) == 0
    assert iidm.costs(np.zeros(2), np.zeros(1))[0] == pytest.approx(0.02**2)


def test_the_decision_timing_benchmark_runs_each_task_with_its_own_settings(capsys) -> None:
    from taspl_core.bench import iidm_timing

    med, p99 = iidm_timing.time_task("taspl/ObjectPulling-v0", 50)
    assert 0.0 < med <= p99
    for name in ("Pendulum-v1", "taspl/ObjectPulling-v0"):  # the CEM's table
        med, p99 = iidm_timing.time_task(name, 50, continuous=True)
        assert 0.0 < med <= p99


def test_an_ensemble_averages_angles_the_short_way_round_and_wraps_the_look_ahead() -> None:
    spec = dataclasses.replace(
        DELAYED, weights=(0.0, 1.0), null_prior=lambda s: np.array([0.0]), angular=(1,)
    )

    def members(s: np.ndarray) -> np.ndarray:  # action 0: both members about pi off the target
        out = np.zeros((2, 3, 2))
        out[:, 0, 1] = [np.pi - 0.05, -np.pi + 0.05]
        out[:, 1, 1] = [0.3, 0.3]
        out[:, 2, 1] = [0.5, 0.5]
        return out

    costs = IIDM(spec, members).costs(np.zeros(2), np.zeros(1))
    assert costs[0] == pytest.approx(np.pi**2, rel=0.01)  # not 0: the members agree it is pi off
    assert int(np.argmin(costs)) == 1
    seen = []

    def spinning(s: np.ndarray) -> np.ndarray:  # each step turns the angle by 2 rad
        seen.append(np.array(s, dtype=float, ndmin=2)[:, 1].copy())
        s = np.repeat(np.atleast_2d(s), 3, axis=0) if np.ndim(s) == 1 else np.array(s)
        return s + np.array([0.0, 2.0])

    IIDM(spec, spinning, horizon=3).predict(np.array([0.0, 2.0]))
    assert all(np.all(np.abs(angles) <= np.pi) for angles in seen)  # f is fed wrapped angles


def test_fdm_coverage_scores_an_ensemble_by_its_mean_and_checkpoints_refuse_no_members(
    tmp_path,
) -> None:
    from taspl_core.bench.fdm_coverage import predict
    from taspl_core.method.dynamics import Dynamics

    fdm = _ensemble()
    dynamics = Dynamics(
        DELAYED, "online", AgentConfig(fdm_ensemble=5), np.random.default_rng(0), fdm
    )
    s = np.array([0.2, 1.0])
    np.testing.assert_allclose(predict(dynamics, s), fdm.predict_all(s).mean(axis=0))
    path = tmp_path / "dynamics.pt"
    checkpoints.save(path, fdm, "delayed", DELAYED.state_names)
    blob = torch.load(path, weights_only=True)
    blob["meta"]["members"] = 0
    torch.save(blob, path)
    with pytest.raises(checkpoints.CheckpointError, match="0 members"):
        checkpoints.load(path, "fdm", "delayed")


def test_the_puck_leaves_the_string_where_it_is_when_o_des_is_the_puck() -> None:
    from taspl_sim.tasks.object_pulling import ObjectPullingTask

    task = ObjectPullingTask()
    s = np.array([0.45, -0.3, 0.24, 1.2])
    np.testing.assert_allclose(task.steer(s, s[:2]), [task.geometry.reach, 1.2])
    assert task.steer(s, s[:2] + np.array([0.0, 0.02]))[1] == pytest.approx(np.pi / 2)
