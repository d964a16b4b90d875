"""Where a lockstep tick goes: one teaching run through the real graph, profiled per process.

    source env.sh && python scripts/profile_graph.py [--task car_balance] [--episodes 14]
        [--record true] [--seed 0]

Runs `bringup --teacher oracle --mode teach` in lockstep, samples every node's CPU time
from /proc while it runs, and prints markdown tables for docs/benchmarks.md: the run's
speed (simulated seconds per wall second, start-up included), each process's CPU time per
control tick, and, with --record, the messages per tick on each topic (from the bag).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from taspl_core.bags.bag_io import bag_info
from taspl_core.method.episodes import EpisodeLog
from taspl_core.robot.task_registry import make_task

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU of a live process, or None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="car_balance")
    parser.add_argument("--episodes", type=int, default=14)
    parser.add_argument("--record", default="true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "79"}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cmd = [
            "bringup", "--task", args.task, "--teacher", "oracle", "--mode", "teach",
            "--episodes", str(args.episodes), "--seed", str(args.seed), "--record", args.record,
            "--bag", str(tmp / "bag"), "--checkpoint-dir", str(tmp / "ckpt"),
        ]  # fmt: skip
        start = time.monotonic()
        run = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True, bufsize=1)
        pids: dict[str, int] = {}
        cpu: dict[str, float] = {}

        def read_pids() -> None:  # bringup's lines name each node's pid
            for line in run.stderr:
                if m := re.match(r"\[bringup\] started \S+ as (\S+) \(pid (\d+)\)", line):
                    pids[m.group(1)] = int(m.group(2))

        threading.Thread(target=read_pids, daemon=True).start()
        while run.poll() is None:  # the last sample before each node exits is its total
            for name, pid in list(pids.items()):
                if (used := cpu_seconds(pid)) is not None:
                    cpu[name] = used
            time.sleep(0.1)
        wall = time.monotonic() - start
        rows = EpisodeLog.read(tmp / "ckpt" / "episodes.csv")
        ticks = sum(int(r["steps"]) for r in rows)
        counts = (
            {t.topic: t.count for t in bag_info(tmp / "bag").topics}
            if args.record == "true"
            else {}
        )
    period = 1.0 / make_task(args.task).control_rate
    simulated = ticks * period
    print(
        f"| run | {args.task}, {args.episodes} episodes, record {args.record}, seed {args.seed} |"
    )
    print("|---|---|")
    print(f"| ticks | {ticks} = {simulated:.0f} s simulated |")
    print(
        f"| wall (start-up included) | {wall:.1f} s: {simulated / wall:.1f}x real time, {ticks / wall:.0f} ticks/s |"
    )
    print(f"| bringup exit | {run.returncode} |\n")
    print("| process | CPU s | CPU ms per tick |\n|---|---|---|")
    for name, used in sorted(cpu.items(), key=lambda kv: -kv[1]):
        print(f"| {name} | {used:.1f} | {1e3 * used / max(ticks, 1):.2f} |")
    print(f"| all | {sum(cpu.values()):.1f} | {1e3 * sum(cpu.values()) / max(ticks, 1):.2f} |")
    if counts:
        print("\n| topic | messages | per tick |\n|---|---|---|")
        for topic, n in sorted(counts.items(), key=lambda kv: -kv[1]):
            print(f"| {topic} | {n} | {n / max(ticks, 1):.1f} |")
        print(f"| all | {sum(counts.values())} | {sum(counts.values()) / max(ticks, 1):.1f} |")


if __name__ == "__main__":
    main()
