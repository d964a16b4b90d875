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
import os
import signal
import sys
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from taspl_core.graph.description import (
    DISCOVERY,
    GraphOptions,
    NodeSpec,
    describe_graph,
    discovery_range,
    unknown_overrides,
)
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


def declared_parameters(spec: NodeSpec) -> set[str]:
    """The parameters `spec`'s node declares: its settings dataclasses' fields, or the keys
    of its package YAML (the nodes that declare from it)."""
    if spec.executable == "learner":
        from taspl_core.method.learner_session import LearnerSettings
        from taspl_core.method.settings import AgentConfig, setting_names

        return setting_names(LearnerSettings(), AgentConfig())
    if spec.executable == "recorder":
        from taspl_core.bags.bag_io import RecorderSettings
        from taspl_core.method.settings import setting_names

        return setting_names(RecorderSettings())
    if spec.executable == "viewer_bridge":
        from taspl_core.graph.foxglove_relay import ViewerBridgeSettings
        from taspl_core.method.settings import setting_names

        return setting_names(ViewerBridgeSettings())
    if spec.executable == "cartesian_controller":
        from taspl_core.method.settings import setting_names
        from taspl_core.robot.step_gate import ControllerSettings

        return setting_names(ControllerSettings())
    names: set[str] = set()
    for path in spec.param_files:
        names |= set(yaml.safe_load(path.read_text())[spec.executable]["ros__parameters"])
    return names


def parse_args(argv: list[str] | None) -> tuple[GraphOptions, bool]:
    parser = argparse.ArgumentParser(
        prog="bringup", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    helps = GraphOptions.helps()
    for name, default in GraphOptions().as_strings().items():
        flag, extra = f"--{name.replace('_', '-')}", {}
        if name == "set":  # --set a.b=1 c.d=2 --set e.f=3
            extra = {"nargs": "+", "action": "extend", "default": [], "metavar": "NODE.PARAM=VALUE"}
        else:
            extra = {"default": default}
        parser.add_argument(flag, dest=name, help=f"{helps[name]} (default: {default!r})", **extra)
    parser.add_argument("--dry-run", action="store_true", help="print the node commands and exit")
    args = vars(parser.parse_args(argv))
    dry_run = args.pop("dry_run")
    args["set"] = " ".join(args["set"])
    try:
        return GraphOptions.from_strings(args), dry_run
    except ValueError as exc:  # a bad value: one line, no usage screen
        parser.exit(2, f"bringup: {exc}\n")


def main(argv: list[str] | None = None) -> int:
    opts, dry_run = parse_args(argv)
    try:
        specs = describe_graph(opts, share_dir, make_task(opts.task).control_rate)
        if unknown := unknown_overrides(specs, declared_parameters):
            raise ValueError(unknown)
    except ValueError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    try:
        for spec in specs:
            executable_path(spec)
    except FileNotFoundError as exc:
        print(
            f"bringup: {exc}; is the workspace built and sourced (source env.sh)?", file=sys.stderr
        )
        return 1
    env = dict(os.environ) | {DISCOVERY: discovery_range(opts, dict(os.environ))}
    supervisor = Supervisor(executable_path, env=env)
    if dry_run:
        for spec in specs:
            print(" ".join(node_command(spec, executable_path(spec), supervisor.params_dir)))
        return 0
    hint = "" if opts.network else " (--network true for a graph across hosts)"
    supervisor.log(
        f"[bringup] discovery {env[DISCOVERY]}{hint}, ROS_DOMAIN_ID {env.get('ROS_DOMAIN_ID', '0')}"
    )
    # SIGHUP too: a closed terminal must not leave the nodes (in their own sessions) running.
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, supervisor.request_stop)
    supervisor.start(specs)
    return supervisor.wait()


if __name__ == "__main__":
    sys.exit(main())
