"""The one way every TaSPL executable runs its node: --help, spin, clean stop.

SIGINT and SIGTERM stop the spin loop instead of tearing the context down at
once, so a node gets to finish what it holds (drain queued messages, close a
bag, save models, restore a terminal) before it exits.
"""

from __future__ import annotations

import contextlib
import faulthandler
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from threadpoolctl import threadpool_limits

from taspl_core.graph.node_params import node_parameters
from taspl_core.method.settings import as_type_of, flat_settings

DRAIN_SECONDS = 0.3
TEARDOWN_S = 5.0
"""rclpy's teardown after the node's close() may take this long. Past it, the threads' stacks
go to stderr and the process exits 1 (faulthandler's watchdog needs no GIL): rclpy 7.1.6's
EventsExecutor.shutdown was seen once spinning in a QoS event handler's exit at 95 % of a
core after stray publishers, an orphan for as long as nobody killed it."""


BAD_ROS_PARAMETER = (InvalidParameterTypeException, InvalidParameterValueException)
"""rclpy's refusals of a parameter value given on the command line or in a file."""


def single_threaded_math() -> None:
    """One thread for this process's BLAS and OpenMP pools (NumPy's OpenBLAS, torch's
    intra-op threads). A node's matrices are small: a second thread costs more to wake than
    it saves, and its spin-wait takes a core from the graph's other processes (the puck's
    lockstep run on 2 cores: 47.1 s with two threads a pool, 33.7 s with one). The pools
    loaded so far are limited now, those loaded later (scipy's OpenBLAS on a first solve)
    by the environment they read as they load; torch only where it is loaded, so nodes
    without it do not pay its import."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    threadpool_limits(limits=1)
    if (torch := sys.modules.get("torch")) is not None:
        torch.set_num_threads(1)


def declare_yaml_parameters(
    node: Node, package: str, name: str, descriptions: dict[str, str]
) -> dict[str, Any]:
    """Declare every parameter in `descriptions` with its default from the package's
    config/<name>.yaml (graph.node_params, the one YAML loader); return their values."""
    defaults = node_parameters(package, name)
    missing = sorted(set(descriptions) - set(defaults))
    if missing:
        raise KeyError(f"config/{name}.yaml of {package} lacks defaults for {missing}")
    values = {}
    for key, why in descriptions.items():
        # Typed by the YAML default, not by rclpy: `--set sim.mocap_rate_hz=25` is 25.0.
        descriptor = ParameterDescriptor(description=why, dynamic_typing=True)
        value = node.declare_parameter(key, defaults[key], descriptor).value
        values[key] = as_type_of(defaults[key], value, key)
    return values


def declare_settings(node: Node, *defaults: object) -> dict[str, Any]:
    """Declare every field of the settings dataclasses `defaults` as a ROS parameter (its
    default and its why as the descriptor); returns the values the node was started with."""
    values = {}
    for cfg in defaults:
        for name, default, why in flat_settings(cfg):
            # Typed by the dataclass, not by rclpy: a YAML 5 for a float setting is fine.
            descriptor = ParameterDescriptor(description=why, dynamic_typing=True)
            values[name] = node.declare_parameter(name, default, descriptor).value
    return values


@dataclass(frozen=True)
class YamlParameters:
    """For --help: the parameters a node declares from its package's config/<node>.yaml
    (`declare_yaml_parameters`), with their descriptions."""

    package: str
    descriptions: dict[str, str]

    def described(self, name: str) -> list[tuple[str, Any, str]]:
        defaults = node_parameters(self.package, name)
        return [(key, defaults.get(key), why) for key, why in self.descriptions.items()]


def wants_help(argv: Sequence[str]) -> bool:
    return any(arg in ("-h", "--help") for arg in remove_ros_args(list(argv))[1:])


def print_help(name: str, doc: str, settings: Sequence[object] = ()) -> None:
    print(f"usage: {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]\n")
    print(doc.strip())
    if not settings:
        print(
            f"\nParameters are ROS parameters; their defaults are in this package's "
            f"config/{name}.yaml."
        )
        return
    print("\nParameters (ROS parameters; default, then why):")
    for cfg in settings:
        rows = cfg.described(name) if isinstance(cfg, YamlParameters) else flat_settings(cfg)
        for key, default, why in rows:
            print(f"  {key} = {default!r}\n      {why}")


def help_or_init(
    name: str,
    doc: str,
    argv: Sequence[str],
    settings: Sequence[object] = (),
    signals: SignalHandlerOptions = SignalHandlerOptions.ALL,
) -> int | None:
    """--help, or rclpy.init; the exit status if the node must not go on (help printed,
    or bad ROS arguments in one line), else None."""
    try:
        if wants_help(argv):
            print_help(name, doc, settings)
            return 0
        rclpy.init(args=list(argv), signal_handler_options=signals)
    except _rclpy.RCLInvalidROSArgsError as exc:  # rcl's own words, minus its source line
        print(f"{name}: {str(exc).split(', at /')[0]}", file=sys.stderr)
        return 2
    return None


def spin_node(
    make_node: Callable[[], Node],
    name: str,
    doc: str,
    argv: Sequence[str] | None = None,
    settings: Sequence[object] = (),
    done: Callable[[Node], bool] = lambda node: False,
) -> int:
    """Run `make_node()` until SIGINT/SIGTERM or `done(node)`; then drain, call its
    `close()`, exit 0. A node that cannot start for bad parameters or files (ValueError,
    KeyError, OSError, a bad value of rclpy's own parameters) exits 1 with one line. `settings`: the
    dataclasses the node declares its parameters from, for --help."""
    argv = list(sys.argv if argv is None else argv)
    if (early := help_or_init(name, doc, argv, settings, SignalHandlerOptions.NO)) is not None:
        return early
    stop = False

    def request_stop(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    single_threaded_math()
    # rclpy's events executor: the executor of the wait-set rebuilds per callback cost the
    # lockstep graph 60 ms of CPU a car tick, this one 35 (docs/benchmarks.md).
    executor = EventsExecutor()
    node = None
    try:
        try:
            node = make_node()
        # bad parameters (ours, and values of rclpy's own such as use_sim_time:=5), files,
        # devices; a parameter declared twice or not at all is a bug and keeps its traceback
        except (ValueError, KeyError, OSError, *BAD_ROS_PARAMETER) as exc:
            print(f"{name}: {exc.args[0] if isinstance(exc, KeyError) else exc}", file=sys.stderr)
            return 1
        executor.add_node(node)
        while not stop and rclpy.ok() and not done(node):
            executor.spin_once(timeout_sec=0.1)
        deadline = time.monotonic() + DRAIN_SECONDS
        while time.monotonic() < deadline and rclpy.ok():
            executor.spin_once(timeout_sec=0.02)
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
        for stream in (sys.stdout, sys.stderr):  # a watchdog's exit flushes nothing
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
        faulthandler.dump_traceback_later(TEARDOWN_S, exit=True)
        try:
            if node is not None:
                executor.remove_node(node)
                node.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()
    return 0
