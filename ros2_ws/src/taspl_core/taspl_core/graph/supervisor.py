"""Run a described graph as processes: start, watch, stop all of it together.

The pip world has no `ros2 launch`; this is its honest stand-in for the
graphs of `taspl_core.graph.description`: every node is its own process, a node that dies
is reported and takes the graph down with it (a half-running teaching loop
would silently teach nothing), and Ctrl-C stops the nodes in reverse start
order with SIGINT so they close bags, save models and restore the terminal.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path

from taspl_core.graph.description import NodeSpec, params_yaml

STOP_TIMEOUT_S = 15.0


@dataclass
class Running:
    spec: NodeSpec
    popen: subprocess.Popen


def node_command(spec: NodeSpec, executable: Path, params_dir: Path) -> list[str]:
    """The command line `ros2 run` would build: the package's files, bringup's settings,
    the user's files, the user's `set` values (later ones win)."""
    cmd = [str(executable), *spec.arguments, "--ros-args", "-r", f"__node:={spec.name}"]
    for path in spec.param_files:
        cmd += ["--params-file", str(path)]
    if spec.parameters:
        derived = params_dir / f"{spec.name}.yaml"
        derived.write_text(params_yaml(spec.name, spec.parameters))
        cmd += ["--params-file", str(derived)]
    for path in spec.user_files:
        cmd += ["--params-file", str(path)]
    if spec.overrides:
        overrides = params_dir / f"{spec.name}.set.yaml"
        overrides.write_text(params_yaml(spec.name, spec.overrides))
        cmd += ["--params-file", str(overrides)]
    return cmd


class Supervisor:
    """Owns the processes of one graph."""

    def __init__(
        self,
        resolve: Callable[[NodeSpec], Path],
        env: dict[str, str] | None = None,
        log: Callable[[str], None] | None = None,
        log_dir: Path | None = None,
    ) -> None:
        """`log_dir`: write each node's output to <log_dir>/<name>.log instead of the terminal."""
        self.resolve = resolve
        self.log_dir = log_dir
        self.env = dict(os.environ if env is None else env)
        self.log = log or _print_line
        self.running: list[Running] = []
        self.params_dir = Path(tempfile.mkdtemp(prefix="taspl_params_"))
        self._stop_requested = False

    def start(self, specs: Sequence[NodeSpec]) -> None:
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in specs:
            cmd = node_command(spec, self.resolve(spec), self.params_dir)
            output = None
            if self.log_dir is not None and not spec.interactive:
                output = (self.log_dir / f"{spec.name}.log").open("ab")
            popen = subprocess.Popen(
                cmd,
                env=self.env,
                # Only the interactive node (the keyboard) gets the terminal.
                stdin=None if spec.interactive else subprocess.DEVNULL,
                stdout=output,
                stderr=subprocess.STDOUT if output else None,
                start_new_session=not spec.interactive,
            )
            if output is not None:
                output.close()
            self.running.append(Running(spec, popen))
            self.log(f"[bringup] started {spec.executable} as {spec.name} (pid {popen.pid})")

    def request_stop(self, *_: object) -> None:
        self._stop_requested = True

    def wait(self, until: Callable[[], bool] = lambda: False, poll_s: float = 0.1) -> int:
        """Block until Ctrl-C, `until()` or a node's exit; then stop the rest.

        Returns 0 for a requested stop, else the exit status of the first node
        that ended (0 when it finished its job, like a learner after its last
        episode).
        """
        status = 0
        while not self._stop_requested and not until():
            dead = [r for r in self.running if r.popen.poll() is not None]
            if dead:
                first = dead[0]
                status = first.popen.returncode
                verdict = "finished" if status == 0 else f"died with status {status}"
                self.log(f"[bringup] {first.spec.name} {verdict}; stopping the whole graph")
                if status != 0 and self.log_dir is not None:
                    tail = (self.log_dir / f"{first.spec.name}.log").read_text(errors="replace")
                    self.log(f"[bringup] last output of {first.spec.name}:\n{tail[-3000:]}")
                break
            time.sleep(poll_s)
        self.stop()
        return status

    def stop(self) -> None:
        for r in reversed(self.running):
            if r.popen.poll() is None:
                with suppress(ProcessLookupError):
                    if r.spec.interactive:
                        r.popen.send_signal(signal.SIGINT)
                    else:
                        os.killpg(r.popen.pid, signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for r in reversed(self.running):
            try:
                r.popen.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.log(f"[bringup] {r.spec.name} did not stop on SIGINT; killing it")
                with suppress(ProcessLookupError):
                    os.killpg(r.popen.pid, signal.SIGKILL)
                r.popen.wait(5)


def _print_line(line: str) -> None:
    """To stderr; a terminal that has hung up (EIO) must not stop the graph's stop."""
    with suppress(OSError):
        print(line, file=sys.stderr, flush=True)
