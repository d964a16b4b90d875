"""The bench command: a --quick cell writes summary.csv, table.md and plots; bad input stops
with the valid choices."""

from __future__ import annotations

import csv

import pytest
from matplotlib.axes import Axes

from taspl_core.algorithms import piloting
from taspl_core.algorithms.evaluation import Score
from taspl_core.bench.cli import COLUMNS, main
from taspl_core.bench.pendulum_optimum import GridPolicy, PendulumModel, play
from taspl_core.bench.plots import plot_curves
from taspl_core.bench.runner import RunSpec, Variant, evaluation_starts, run
from taspl_core.envs.gym_tasks import TaskEnv, env_defaults


@pytest.fixture
def drawn(monkeypatch) -> list[float]:
    """The y of every horizontal line the plots draw (the target returns)."""
    ys: list[float] = []
    real = Axes.axhline
    monkeypatch.setattr(Axes, "axhline", lambda ax, y, **kw: ys.append(y) or real(ax, y, **kw))
    return ys


@pytest.mark.learning
def test_quick_cell_writes_summary_table_and_plots(tmp_path, drawn):
    rc = main(
        [
            "--algorithm",
            "piloting",
            "--env",
            "CartPole-v1",
            "--variant",
            "fn",
            "--set",
            "masspole=0.15",
            "--quick",
            "--seeds",
            "1",
            "--jobs",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    with open(tmp_path / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == COLUMNS
    assert [r["variant"] for r in rows] == ["fn+masspole=0.15", "original"]
    changed = rows[0]
    assert int(changed["teach_corrections"]) > 0
    table = (tmp_path / "table.md").read_text()
    assert "| CartPole-v1 | No modification | offline |" in table
    assert (tmp_path / "curves_CartPole-v1_original.png").stat().st_size > 1000
    assert sorted(drawn) == [500.0, 500.0]  # each plot's target, Table I's for CartPole
    assert len(list((tmp_path / "curves").glob("*.json"))) == 2


@pytest.mark.learning
def test_reuse_fdm_grid_teaches_once_and_labels_each_reuse_strategy(tmp_path):
    rc = main(
        [
            "--env",
            "CartPole-v1",
            "--variant",
            "fn",
            "--fdm",
            "offline",
            "--reuse-fdm",
            "true",
            "online-init",
            "--quick",
            "--seeds",
            "1",
            "--jobs",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    with open(tmp_path / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["variant"], r["fdm"]) for r in rows) == [
        ("fn", "offline>online-init"),
        ("fn", "offline>true"),
        ("original", "offline"),
    ]
    assert {r["explore_steps"] for r in rows if r["fdm"] == "offline>true"} == {"0"}


@pytest.mark.parametrize(
    "args, message",
    [
        (["--algorithm", "dagger"], "unknown algorithm 'dagger'; valid: piloting, tips"),
        (["--env", "Hopper-v5"], "unknown environment 'Hopper-v5'; valid: CartPole-v1"),
        (["--variant", "heavy"], "unknown variant 'heavy' for CartPole-v1; valid: original"),
        (["--set", "mass=2"], "unknown parameter 'mass' for CartPole-v1; valid: masspole"),
        (["--fdm", "magic"], "unknown FDM strategy 'magic'; valid: true, online, offline"),
        (["--env", "LunarLander-v3", "--fdm", "true"], "no true FDM"),
        (["--reuse-fdm", "magic"], "unknown FDM strategy 'magic'"),
        (["--agent", "horizon=2"], "unknown setting(s) horizon of CartPole-v1"),
        (["--agent", "iidm_horizon"], "--agent takes KEY=VALUE, not 'iidm_horizon'"),
        (["--agent", "iidm_horizon=1.5"], "iidm_horizon is a whole number, not 1.5"),
    ],
)
def test_bad_input_lists_the_valid_choices(tmp_path, capsys, args, message):
    assert main([*args, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


def test_pendulum_dynamic_programming_swings_up_and_beats_doing_nothing() -> None:
    """The bound quoted against Table I's Pendulum return comes from a working policy."""
    optimum = GridPolicy(PendulumModel.of(TaskEnv("Pendulum-v1")), n_theta=121, n_omega=81)
    starts = [0, 1, 2]
    planned, idle = play(optimum, starts), play(lambda s, t: 2, starts)
    assert planned.mean() > -400 and idle.mean() < -800, (planned, idle)


def test_pendulum_optimum_plays_from_the_starts_the_bench_evaluates_a_reused_policy_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The optimum quoted per variant is computed on exactly the reuse phase's starts."""
    seen: list[tuple[str, list[int]]] = []

    def record(env, act, episodes, seeds):
        seen.append((env.variant, list(seeds[:episodes])))
        return Score(0.0)

    monkeypatch.setattr(piloting, "evaluate", record)
    quick = {"explore_steps": 5, "explore_fit_updates": 1, "teach_steps": 1, "reuse_steps": 1}
    run(RunSpec("piloting", "Pendulum-v1", "offline", 0, (Variant("fn"),), quick))
    episodes = env_defaults("Pendulum-v1").eval_episodes
    assert {tuple(s) for v, s in seen if v == "fn"} == {tuple(evaluation_starts("fn", 1, episodes))}


@pytest.mark.learning
def test_a_variants_results_do_not_depend_on_the_other_variants_of_the_run() -> None:
    """Reusing in fn alone or after mph gives the same fn curve, to the last digit: the new
    FDM of each changed environment draws its weights from torch's RNG."""
    short = {"teach_steps": 100, "reuse_steps": 100, "eval_episodes": 1, "explore_fit_updates": 50}

    def fn_curve(variants: tuple[str, ...]) -> list[float]:
        spec = RunSpec(
            "piloting", "CartPole-v1", "offline", 0, tuple(map(Variant, variants)), short
        )
        out = run(spec)
        return next(c["returns"] for c in out.curves if c["variant"] == "fn")

    alone = fn_curve(("fn",))
    assert fn_curve(("mph", "fn")) == alone
    assert len(set(alone)) > 1  # a curve that moves, so equal curves mean equal runs


def test_curves_draw_the_target_return_of_their_env_and_variant(tmp_path, drawn):
    curve = {
        "algorithm": "piloting",
        "env": "CartPole-v1",
        "variant": "fn",
        "fdm": "true",
        "seed": 0,
        "explore_steps": 0,
        "steps": [0, 50],
        "returns": [10.0, 500.0],
        "feedback_rate": [0.0, 0.1],
        "corrections": [0, 3],
    }
    targets = {("CartPole-v1", "fn"): 500.0, ("CartPole-v1", "original"): 499.0}
    (path,) = plot_curves([curve], tmp_path, targets)
    assert drawn == [500.0]
    assert path.name == "curves_CartPole-v1_fn.png" and path.stat().st_size > 1000


def test_a_cem_curve_is_its_own_series_named_for_its_iidm(tmp_path, monkeypatch) -> None:
    """The discrete and the CEM IIDM's curves of one cell are two lines, told apart by the
    legend (a curve from before the iidm field counts as discrete)."""
    labels: list[str] = []
    real = Axes.plot
    monkeypatch.setattr(
        Axes, "plot", lambda ax, *a, **kw: labels.append(kw.get("label")) or real(ax, *a, **kw)
    )
    base = {"algorithm": "piloting", "env": "Pendulum-v1", "variant": "original", "fdm": "true"}
    run = {"explore_steps": 0, "steps": [0, 50], "returns": [-900.0, -200.0]}
    run |= {"feedback_rate": [0.0, 0.1], "corrections": [0, 3]}
    curves = [base | run | {"seed": 0}, base | run | {"seed": 0, "iidm": "cem"}]
    plot_curves(curves, tmp_path, {("Pendulum-v1", "original"): -200.0})
    assert [x for x in labels if x] == [
        "piloting (true FDM), 1 seeds",
        "piloting (true FDM, CEM IIDM), 1 seeds",
    ]


def test_agent_settings_reach_the_run_by_their_flat_names() -> None:
    from taspl_core.bench.cli import build_parser, make_specs

    args = build_parser().parse_args(
        ["--out", "x", "--agent", "iidm_horizon=2", "fdm_layers=16,16", "teacher_p0=0.5"]
    )
    one_layer = build_parser().parse_args(["--out", "x", "--agent", "fdm_layers=64"])
    assert env_defaults("CartPole-v1", **make_specs(one_layer)[0].overrides).fdm.layers == (64,)
    spec = make_specs(args)[0]
    cfg = env_defaults(spec.env, **spec.overrides)
    assert (cfg.iidm_horizon, cfg.fdm.layers, cfg.teacher.p0) == (2, (16, 16), 0.5)
    assert env_defaults("CartPole-v1").iidm_horizon == 1
