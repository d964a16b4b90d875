"""bringup: start the whole TaSPL graph for a task with one command.

The pip set-up's stand-in for `ros2 launch taspl_core taspl.launch.py`: both
read the one graph description in taspl_core.graph. Ctrl-C stops every node
cleanly (bag closed, models saved, terminal restored); a node that dies stops
the whole graph, and the exit status says so.

    bringup --task car_balance --teacher oracle --mode teach --record true
    bringup --task object_pulling --variant long_string --mode relearn_dynamics --load true
    bringup --robot real --lockstep false --teacher joystick
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory

from taspl_core.graph.description import GraphOptions, NodeSpec, describe_graph
from taspl_core.graph.supervisor import Supervisor, node_command
from taspl_core.robot.task_registry import make_task


def executable_path(spec: NodeSpec) -> Path:
    """Where `ros2 run <package> <executable>` would find it."""
    path = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
    if not path.exists():
        raise FileNotFoundError(f"{spec.package} has no executable {spec.executable} ({path})")
    return path


def share_dir(package: str) -> Path:
    return Path(get_package_share_directory(package))


def parse_args(argv: list[str] | None) -> tuple[GraphOptions, bool]:
    parser = argparse.ArgumentParser(
        prog="bringup", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for name, default in GraphOptions().as_strings().items():
        parser.add_argument(
            f"--{name.replace('_', '-')}", dest=name, default=default, help=f"(default: {default})"
        )
    parser.add_argument("--dry-run", action="store_true", help="print the node commands and exit")
    args = vars(parser.parse_args(argv))
    dry_run = args.pop("dry_run")
    try:
        return GraphOptions.from_strings(args), dry_run
    except ValueError as exc:
        parser.error(str(exc))


def main(argv: list[str] | None = None) -> int:
    opts, dry_run = parse_args(argv)
    specs = describe_graph(opts, share_dir, make_task(opts.task).control_rate)
    try:
        for spec in specs:
            executable_path(spec)
    except FileNotFoundError as exc:
        print(
            f"bringup: {exc}; is the workspace built and sourced (source env.sh)?", file=sys.stderr
        )
        return 1
    supervisor = Supervisor(executable_path)
    if dry_run:
        for spec in specs:
            print(" ".join(node_command(spec, executable_path(spec), supervisor.params_dir)))
        return 0
    signal.signal(signal.SIGINT, supervisor.request_stop)
    signal.signal(signal.SIGTERM, supervisor.request_stop)
    supervisor.start(specs)
    return supervisor.wait()


if __name__ == "__main__":
    sys.exit(main())
