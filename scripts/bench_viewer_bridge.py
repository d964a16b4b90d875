"""What viewer_bridge costs a lockstep teaching run: the car taught by the oracle for 14
episodes without the bridge, with it and no viewer, and with a viewer subscribed to every
topic the shipped Foxglove layout shows (reading each message as Foxglove would). Each
configuration runs `--repeats` times, interleaved; the table gives each wall time.

    source env.sh && python scripts/bench_viewer_bridge.py [--repeats 2] [--episodes 14]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.foxglove_client import FoxgloveClient  # the tests' independent client

URL = re.compile(r"serving the graph to Foxglove at (ws://[\d.]+:\d+)")


def layout_topics() -> list[str]:
    layout = Path(get_package_share_directory("taspl_core")) / "foxglove" / "taspl_layout.json"
    text = json.dumps(json.loads(layout.read_text())["configById"])
    return sorted(set(re.findall(r'"(/taspl/\w+)', text)))


async def view(url: str, proc: subprocess.Popen, counts: dict[str, int]) -> None:
    async with FoxgloveClient(url) as client:
        topics = layout_topics()
        subscribed: set[str] = set()
        while proc.poll() is None:
            if fresh := [t for t in topics if t in client.channels and t not in subscribed]:
                await client.subscribe(fresh)
                subscribed |= set(fresh)
            await client.receive_for(0.5)
        counts.update({t: len(m) for t, m in client.messages.items()})


def run(episodes: int, bridge: bool, viewer: bool, domain: int) -> tuple[float, dict]:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain)}
    with tempfile.TemporaryDirectory() as tmp:
        cmd = ["bringup", "--task", "car_balance", "--teacher", "oracle"]
        cmd += ["--episodes", str(episodes), "--checkpoint-dir", f"{tmp}/ckpt"]
        if bridge:
            cmd += ["--viewer-bridge", "true", "--set", "viewer_bridge.port=0"]
        start = time.monotonic()
        proc = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        counts: dict[str, int] = {}
        lines: list[str] = []
        for line in proc.stdout:
            lines.append(line)
            if viewer and (match := URL.search(line)):
                url = match.group(1)
                threading.Thread(
                    target=asyncio.run, args=(view(url, proc, counts),), daemon=True
                ).start()
                break
        lines += proc.stdout.readlines()
        proc.wait()
        wall = time.monotonic() - start
        if proc.returncode:
            sys.exit(f"bringup failed ({proc.returncode}):\n{''.join(lines[-40:])}")
        time.sleep(1.5)  # the viewer's last read
    return wall, counts


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=14)
    args = parser.parse_args()
    configs = {
        "no bridge": (False, False),
        "bridge, no viewer": (True, False),
        "bridge + viewer of the layout's topics": (True, True),
    }
    walls: dict[str, list[float]] = {name: [] for name in configs}
    seen: dict[str, int] = {}
    for repeat in range(args.repeats):
        for i, (name, (bridge, viewer)) in enumerate(configs.items()):
            wall, counts = run(args.episodes, bridge, viewer, 80 + 3 * repeat + i)
            walls[name].append(wall)
            seen = counts or seen
            print(f"{name}: {wall:.1f} s", file=sys.stderr, flush=True)
    base = min(walls["no bridge"])
    print(
        f"car_balance, oracle teaching, {args.episodes} episodes, lockstep; best of {args.repeats}:"
    )
    print("| configuration | wall (s), each run | best | vs no bridge |\n|---|---|---|---|")
    for name, times in walls.items():
        each = ", ".join(f"{t:.1f}" for t in times)
        print(f"| {name} | {each} | {min(times):.1f} | {100 * (min(times) / base - 1):+.1f} % |")
    print(f"viewer received: {', '.join(f'{t} {n}' for t, n in sorted(seen.items()))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
