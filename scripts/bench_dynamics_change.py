"""Detection of changed dynamics: teach as bench does, execute, change the world unannounced.

    python scripts/bench_dynamics_change.py                      # car: push and pivot_moved
    python scripts/bench_dynamics_change.py --env taspl/ObjectPulling-v0 --variant long_string
    python scripts/bench_dynamics_change.py --seeds 2 --nominal-minutes 5   # a quick look
    python scripts/bench_dynamics_change.py --seed-offset 10     # held out: seeds 10-19
    python scripts/bench_dynamics_change.py --teach teach_fit_updates=5000 --agent change_drift=0.75
    python scripts/bench_dynamics_change.py --variant push --nominal-minutes 0 \
        --agent reset_dynamics_on_relearn=false            # relearn from the current f

Per seed (taspl_core.bench.dynamics_change): `--nominal-minutes` of simulated nominal
execution (every detection a false alarm), then, per variant, 60 s nominal, the switch
mid-episode, and the run on until 120 s after the agent is back in execute. Prints one
row per (seed, variant), then a table of the variants (one row of docs/benchmarks.md's
tables, for the settings given); `--out F` keeps the rows as JSON lines.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from taspl_core.bench.cli import parse_agent_settings
from taspl_core.bench.dynamics_change import WatchSpec, check_executing_settings, teach, watch

VARIANTS = {
    "taspl/CarBalance-v0": ["push", "pivot_moved"],
    "taspl/ObjectPulling-v0": ["long_string"],
}


def one_seed(job: tuple[str, int, tuple[str, ...], float, tuple, tuple]) -> list[dict]:
    env, seed, variants, nominal_s, agent, taught = job
    policy, fdm, _ = teach(env, seed, **dict(taught))
    rows = []
    for i, variant in enumerate(variants):
        # the nominal stream once per seed: its false alarms count for every variant's row
        nominal = nominal_s if i == 0 else 0.0
        spec = WatchSpec(env, seed, variant, nominal_s=nominal, agent=taught + agent)
        rows.append(watch(spec, policy, fdm))
    return rows


def table(rows: list[dict]) -> str:
    """Per variant: detections, delay, relearning, the episodes after; then the false alarms
    of the nominal streams."""
    lines = [
        "| variant | detected (of the seeds executing at the switch) | delay s: median, worst | relearn s: median | goal after | "
        "metric after: mean, worst |",
        "|---|---|---|---|---|---|",
    ]
    for variant in dict.fromkeys(r["variant"] for r in rows):
        sel = [r for r in rows if r["variant"] == variant]
        delays = [r["delay_s"] for r in sel if r["delay_s"] is not None]
        relearn = [r["relearn_s"] for r in sel if r["detected"] and r["relearn_s"] is not None]
        goals = sum(r["goals_after"] for r in sel), sum(r["episodes_after"] for r in sel)
        metric = [r["metric_after"] for r in sel if r["metric_after"] is not None]
        lines.append(
            f"| {variant} | {sum(r['detected'] for r in sel)}/"
            f"{sum(not r['relearning_at_switch'] for r in sel)} | "
            + (f"{np.median(delays):.1f}, {max(delays):.1f} | " if delays else "- | ")
            + (f"{np.median(relearn):.0f} | " if relearn else "- | ")
            + f"{goals[0]}/{goals[1]} episodes | "
            + (f"{np.mean(metric):.3f}, {max(metric):.3f} |" if metric else "- |")
        )
    hours = sum(r["nominal_s"] for r in rows) / 3600.0
    alarms = {r["seed"]: r["false_alarms"] for r in rows if r["false_alarms"]}
    lines.append(
        f"\nFalse alarms: {sum(alarms.values())} in {hours:.1f} h of nominal execution "
        f"({sum(alarms.values()) / max(hours, 1e-9):.2f} per hour)"
        + (f"; seeds {sorted(alarms)}" if alarms else "")
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="taspl/CarBalance-v0", choices=sorted(VARIANTS))
    parser.add_argument("--variant", nargs="+", help="default: the task's variants")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument(
        "--seed-offset", type=int, default=0, help="the first seed (as bench's): held-out seeds"
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--nominal-minutes", type=float, default=30.0)
    parser.add_argument("--out", type=Path, help="JSON lines of the rows")
    parser.add_argument(
        "--agent", nargs="+", default=[], metavar="KEY=VALUE",
        help="settings of the executing agent (flat names, as the learner's parameters); "
        "teaching uses the task's defaults and --teach, so not its IIDM or its models' shapes",
    )  # fmt: skip
    parser.add_argument(
        "--teach", nargs="+", default=[], metavar="KEY=VALUE",
        help="settings of the teaching beside the task's defaults (the executing agent "
        "has them too, --agent's beside)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    variants = tuple(args.variant or VARIANTS[args.env])
    try:
        taught = parse_agent_settings(args.teach)
        settings = parse_agent_settings(args.agent)
        check_executing_settings(args.env, settings, taught)  # a bad name, value or shape
    except ValueError as exc:
        parser.error(str(exc))
    agent = tuple(settings.items())
    minutes = args.nominal_minutes * 60.0
    jobs = [
        (args.env, seed, variants, minutes, agent, tuple(taught.items()))
        for seed in range(args.seed_offset, args.seed_offset + args.seeds)
    ]
    rows: list[dict] = []
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for seed_rows in tqdm(pool.imap_unordered(one_seed, jobs), total=len(jobs), unit="seed"):
            for row in seed_rows:
                tqdm.write(json.dumps(row))
            rows += seed_rows
    rows.sort(key=lambda r: (r["variant"], r["seed"]))
    if args.out:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
