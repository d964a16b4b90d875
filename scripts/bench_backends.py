"""The same bench grid on both backends: wall time of each, Ray's start-up, its overhead
per run, and whether the two summary.csv files are the same bytes.

    python scripts/bench_backends.py                     # 20 runs: CartPole, piloting + tips
    python scripts/bench_backends.py --quick --jobs 2    # extra flags go to bench
"""

from __future__ import annotations

import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GRID = ["--algorithm", "piloting", "tips", "--env", "CartPole-v1", "--variant", "fn"]
GRID += ["--seeds", "10"]


def timed_bench(args: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(["bench", *args], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def ray_start_and_stop(jobs: int) -> tuple[float, float]:
    import ray

    start = time.perf_counter()
    ray.init(num_cpus=jobs, include_dashboard=False, logging_level=logging.WARNING)
    ray.get(ray.remote(lambda: None).remote())  # a worker up and answering
    up = time.perf_counter()
    ray.shutdown()
    return up - start, time.perf_counter() - up


def main(extra: list[str]) -> int:
    jobs = 2
    if "--jobs" in extra:
        at = extra.index("--jobs")
        jobs, extra = int(extra[at + 1]), extra[:at] + extra[at + 2 :]
    grid = [*GRID, *extra, "--jobs", str(jobs)]
    with tempfile.TemporaryDirectory() as tmp:
        walls = {
            b: timed_bench([*grid, "--backend", b, "--out", f"{tmp}/{b}"]) for b in ("local", "ray")
        }
        same = (
            Path(f"{tmp}/local/summary.csv").read_bytes()
            == Path(f"{tmp}/ray/summary.csv").read_bytes()
        )
        runs = sum(1 for _ in Path(f"{tmp}/local/runs").glob("*.json"))
    up, down = ray_start_and_stop(jobs)
    print(f"bench {' '.join(grid)}: {runs} runs, {jobs} CPUs")
    print("| backend | wall (s) | s per run |\n|---|---|---|")
    for backend, wall in walls.items():
        print(f"| {backend} | {wall:.1f} | {wall / runs:.2f} |")
    per_run = (walls["ray"] - walls["local"] - up - down) / runs
    print(f"Ray start-up {up:.1f} s, shut-down {down:.1f} s; Ray's overhead beyond them "
          f"{per_run:+.2f} s a run; summary.csv identical: {'yes' if same else 'NO'}")  # fmt: skip
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
