"""fdm_coverage: f fitted on random play against f fitted on the expert's play."""

from __future__ import annotations

import pytest

from taspl_core.bench.fdm_coverage import behaviours, fit, play, score
from taspl_core.gym_tasks import TaskEnv


def test_play_records_each_behaviours_transitions() -> None:
    env = TaskEnv("CartPole-v1")
    states, actions, nexts, ends = play(env, behaviours(env)["random"], 50, seed=3)
    assert states.shape == nexts.shape == (50, 4)
    assert set(actions) == {0, 1}
    assert ends.any() and not ends.all()  # random play drops the pole within 50 steps
    again = play(env, behaviours(env)["random"], 50, seed=3)
    assert (again[1] == actions).all()


@pytest.mark.learning
def test_f_from_random_play_errs_where_the_lunarlander_expert_goes() -> None:
    """Random play crashes within seconds; the expert hovers, lands and rests. f fitted on
    the first predicts the second far worse than f fitted on as many of the expert's steps
    (5 seeds of `fdm_coverage`: 2.9-11.8 against 0.5-1.0 delta_scale units)."""
    env = TaskEnv("LunarLander-v3")
    held_out = play(env, behaviours(env)["expert"], 1000, seed=10_000)
    _, from_random = score(env, fit(env, "random", 0), held_out)
    _, from_expert = score(env, fit(env, "expert", 0), held_out)
    assert from_random > 3 * from_expert


def test_an_unknown_env_is_refused(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    from taspl_core.bench import fdm_coverage

    monkeypatch.setattr("sys.argv", ["fdm_coverage", "--env", "Nope-v0"])
    with pytest.raises(SystemExit) as err:
        fdm_coverage.main()
    assert err.value.code == 2
    assert "CartPole-v1" in capsys.readouterr().err
