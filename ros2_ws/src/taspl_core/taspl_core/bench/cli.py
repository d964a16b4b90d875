"""`bench`: run the thesis's Gymnasium experiments, one cell or a grid, across cores
or on a Ray cluster.

    bench --algorithm piloting tips --env CartPole-v1 --variant fn mph --seeds 10 --out DIR
    bench ... --backend ray [--address HOST:PORT] --out DIR
    bench ... --resume DIR          (after an interruption: only the runs DIR lacks)

Each (algorithm, env, fdm, seed) is one run: teach in the original
environment, then reuse in every --variant (and/or the --set change). Writes
DIR/summary.csv, DIR/table.md (thesis Table I), DIR/curves/*.json,
DIR/curves_<env>_<variant>.png and each run's result in DIR/runs/ as it finishes.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from itertools import product
from pathlib import Path

import yaml
from tqdm import tqdm

from taspl_core.bench import plots, table
from taspl_core.bench.backends import (
    BACKENDS,
    BackendError,
    Failure,
    RunStore,
    describe,
    execute,
    make_backend,
)
from taspl_core.bench.runner import ALGORITHMS, RunSpec, Variant
from taspl_core.envs.gym_tasks import ORIGINAL, env_names, get_task, parse_sets
from taspl_core.method.agent import IIDMS
from taspl_core.method.dynamics import FDM_STRATEGIES

QUICK = {"teach_steps": 300, "reuse_steps": 100, "eval_episodes": 1, "explore_fit_updates": 500}
"""--quick: small enough for CI (one CartPole cell takes a few seconds)."""

COLUMNS = [
    "algorithm",
    "env",
    "variant",
    "fdm",
    "iidm",
    "seed",
    "final_return",
    "steps_to_return",
    "target_return",
    "teach_steps",
    "teach_corrections",
    "teach_feedback_rate",
    "reuse_steps",
    "reuse_corrections",
    "explore_steps",
]
METRIC_COLUMNS = ["metric", "final_metric", "steps_to_metric", "target_metric"]
"""For the tasks judged by a measure of their own beside the return (the puck's Hausdorff)."""


def _split(values: list[str]) -> list[str]:
    """Grid flags take several values, space- or comma-separated."""
    return [v for item in values for v in item.split(",") if v]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--algorithm",
        nargs="+",
        default=["piloting"],
        help=f"one or more of: {', '.join(ALGORITHMS)}",
    )
    p.add_argument(
        "--env",
        nargs="+",
        default=["CartPole-v1"],
        help=f"one or more of: {', '.join(env_names())}",
    )
    p.add_argument(
        "--variant",
        nargs="*",
        default=[],
        help="changed environments to reuse the policy in (thesis §5-2 names, "
        "e.g. fn mph; 'all' for every variant of the env)",
    )
    p.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="physics parameters of the changed environment (applied on top of "
        "each --variant, or as a variant of its own)",
    )
    p.add_argument(
        "--fdm", nargs="+", default=["offline"], help=f"FDM strategies: {', '.join(FDM_STRATEGIES)}"
    )
    p.add_argument(
        "--reuse-fdm",
        nargs="*",
        default=[],
        help="FDM strategies in the changed environments, if not the same as --fdm",
    )
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 per cell")
    p.add_argument("--seed-offset", type=int, default=0)
    p.add_argument("--out", type=Path, help="output directory")
    p.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="the --out of an interrupted bench of this grid: run only what DIR/runs lacks",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="parallel workers (with --backend ray and no --address: the local Ray's CPUs)",
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: a process pool on this machine; ray: each run a Ray task",
    )
    p.add_argument(
        "--address", help="with --backend ray: an existing Ray cluster (HOST:PORT or 'auto')"
    )
    p.add_argument(
        "--iidm",
        choices=IIDMS,
        help="the IIDM's search (AgentConfig.iidm): discrete, each action of the task's set "
        "(the default of the tasks that have one); cem, the task's continuous action box",
    )
    p.add_argument("--quick", action="store_true", help=f"short runs for CI: {QUICK}")
    p.add_argument("--teach-steps", type=int, help="override the env's teaching steps")
    p.add_argument("--reuse-steps", type=int, help="override the env's reuse steps")
    p.add_argument("--eval-episodes", type=int, help="evaluation episodes per point")
    p.add_argument(
        "--agent",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="the agent's settings by their flat names (AgentConfig, as the learner's "
        "parameters), e.g. null_target=steer iidm_horizon=2 fdm_layers=64,64",
    )
    return p


def parse_agent_settings(items: list[str]) -> dict[str, object]:
    """KEY=VALUE pairs as YAML scalars (2, 0.5, steer, true); a comma makes a list."""
    settings: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--agent takes KEY=VALUE, not {item!r}")
        parts = [yaml.safe_load(v) for v in value.split(",")]
        settings[key] = parts if "," in value else parts[0]
    return settings


def _variants(env: str, names: list[str], sets: dict[str, float]) -> tuple[Variant, ...]:
    if names == ["all"]:
        names = list(get_task(env).variants)
    if not names and sets:
        names = [ORIGINAL]
    return tuple(Variant(n, sets) for n in names)


def make_specs(args: argparse.Namespace) -> list[RunSpec]:
    overrides: dict[str, object] = dict(QUICK) if args.quick else {}
    overrides |= parse_agent_settings(args.agent)
    for key in ("teach_steps", "reuse_steps", "eval_episodes", "iidm"):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    sets = parse_sets(_split(args.set))
    specs = []
    grid = product(
        _split(args.algorithm), _split(args.env), _split(args.fdm), _split(args.reuse_fdm) or [""]
    )
    for algo, env, fdm, reuse_fdm in grid:
        get_task(env)
        variants = _variants(env, _split(args.variant), sets)
        for seed in range(args.seed_offset, args.seed_offset + args.seeds):
            spec = RunSpec(algo, env, fdm, seed, variants, overrides, reuse_fdm)
            specs.append(spec.validate())
    return specs


def _unique(items: list[dict]) -> list[dict]:
    """One entry per (algorithm, env, variant, fdm, seed): with several --reuse-fdm values
    each run teaches the same original policy again, deterministically, so keep it once."""
    seen: dict[tuple, dict] = {}
    for item in items:
        key = (item["algorithm"], item["env"], item["variant"], item["fdm"], item["seed"])
        seen.setdefault(key, item)
    return list(seen.values())


def write_outputs(out: Path, rows: list[dict], curves: list[dict]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows, curves = _unique(rows), _unique(curves)
    rows = sorted(rows, key=lambda r: (r["algorithm"], r["env"], r["fdm"], r["variant"], r["seed"]))
    with open(out / "summary.csv", "w", newline="") as fh:
        measured = any(r.get("metric") for r in rows)
        writer = csv.DictWriter(fh, fieldnames=COLUMNS + METRIC_COLUMNS * measured)
        writer.writeheader()
        writer.writerows(rows)
    (out / "table.md").write_text(table.render(rows, curves))
    cdir = out / "curves"
    cdir.mkdir(exist_ok=True)
    for c in curves:
        name = f"{c['algorithm']}_{c['env']}_{c['variant']}_{c['fdm']}_s{c['seed']}.json"
        (cdir / name.replace("/", "_")).write_text(json.dumps(c))
    targets = {(r["env"], r["variant"]): r["target_return"] for r in rows}
    measures = {
        (r["env"], r["variant"]): (r["metric"], float(r["target_metric"]))
        for r in rows
        if r.get("metric")
    }
    plots.plot_curves(curves, out, targets, measures)


def _check_args(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.resume and args.out and args.resume != args.out:
        p.error("--resume DIR writes to DIR: give --out DIR or neither")
    args.out = args.out or args.resume
    if not args.out:
        p.error("give --out DIR (or --resume DIR)")
    if args.address and args.backend != "ray":
        p.error("--address names a Ray cluster: use it with --backend ray")
    if args.jobs < 1:
        p.error("--jobs takes 1 or more")


def run_grid(
    args: argparse.Namespace, specs: list[RunSpec], store: RunStore
) -> tuple[list[RunSpec], list[Failure]]:
    """Run the specs DIR/runs lacks (every spec, without --resume), storing each as it
    finishes; the specs whose stored output belongs in the outputs, and the failures."""
    stored = [s for s in specs if args.resume and store.load(s) is not None]
    todo = [s for s in specs if s not in stored]
    if args.resume:
        print(f"bench: {len(stored)} of {len(specs)} runs already in {store.dir}")
    failures: list[Failure] = []
    if not todo:
        return stored, failures
    bar = tqdm(total=len(specs), initial=len(stored), desc="bench runs", unit="run")
    try:
        backend = make_backend(args.backend, min(args.jobs, len(todo)), args.address)
    except BackendError:
        bar.close()
        raise
    try:
        for spec, outcome in execute(todo, backend, lambda line: bar.write(line, file=sys.stderr)):
            if isinstance(outcome, Failure):
                failures.append(outcome)
            else:
                store.save(spec, outcome)
                stored.append(spec)
            bar.update(1)
    finally:
        backend.close()
        bar.close()
    return stored, failures


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _check_args(parser, args)
    try:
        specs = make_specs(args)
    except ValueError as err:
        print(f"bench: {err}", file=sys.stderr)
        return 2
    try:  # before the runs, not after them: a long bench must not end unable to write
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / ".write-test").touch()
        (args.out / ".write-test").unlink()
    except OSError as err:
        print(f"bench: cannot write to --out {args.out}: {err.strerror or err}", file=sys.stderr)
        return 2
    store = RunStore(args.out)
    try:
        kept, failures = run_grid(args, specs, store)
    except KeyboardInterrupt:
        print(f"bench: interrupted; finished runs are in {store.dir}, and "
              f"`bench ... --resume {args.out}` runs the rest", file=sys.stderr)  # fmt: skip
        return 130
    except BackendError as err:
        print(f"bench: {err}", file=sys.stderr)
        return 2
    # every output from the stored runs: a resumed grid writes what an unbroken one does
    outputs = [o for s in kept if (o := store.load(s)) is not None]
    write_outputs(
        args.out, [r for o in outputs for r in o.rows], [c for o in outputs for c in o.curves]
    )
    print((args.out / "table.md").read_text())
    if failures:
        print(f"bench: {len(failures)} of {len(specs)} runs failed and are left out of "
              f"{args.out}; `bench ... --resume {args.out}` runs them again:", file=sys.stderr)  # fmt: skip
        for f in failures:
            print(f"  {describe(f.spec)}: {f.error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
