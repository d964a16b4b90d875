"""Where bench's runs execute: here (`local`: in this process or a process pool) or as
Ray tasks (`ray`: a local Ray instance or a cluster). Either way each run is retried once
if it fails, results come back as runs finish, and each finished run is kept in
DIR/runs/ at once, so an interrupted grid resumes where it stopped (`--resume DIR`).

A run's result depends only on its spec (runner.run seeds everything from it), so the
backend and the order runs finish in change nothing in the outputs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import multiprocessing as mp
import os
import signal
import socket
from collections import deque
from collections.abc import Callable, Hashable, Iterator
from contextlib import suppress
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any, Protocol

from taspl_core.bench.runner import RunOutput, RunSpec, run

BACKENDS = ("local", "ray")
RETRIES = 1
"""A failed run (an exception, a worker lost) runs once more: a lost worker is usually the
machine's fault, and a run that fails twice fails for its own reason."""


class Backend(Protocol):
    def submit(self, spec: RunSpec) -> Hashable:
        """Start `spec`; the handle names it to `wait_one`."""

    def wait_one(self, handles: list[Hashable]) -> tuple[Hashable, RunOutput | BaseException]:
        """Block until one of `handles` has finished; its output, or what it raised."""

    def close(self) -> None: ...


class InProcess:
    """--jobs 1: each run in this process, in submission order (a debugger sees it)."""

    def __init__(self) -> None:
        self._specs: dict[int, RunSpec] = {}

    def submit(self, spec: RunSpec) -> Hashable:
        handle = len(self._specs)
        self._specs[handle] = spec
        return handle

    def wait_one(self, handles: list[Hashable]) -> tuple[Hashable, RunOutput | BaseException]:
        handle = min(handles)  # type: ignore[type-var]
        try:
            return handle, run(self._specs[handle])
        except Exception as exc:  # a run's failure is reported, the grid goes on
            return handle, exc

    def close(self) -> None:
        pass


class WorkerLost(RuntimeError):
    """A run's process ended before it answered (killed, out of memory, a crash in C)."""


class RunFailed(RuntimeError):
    """What a pool worker's run raised, as the one line `_one_line` made of it there."""


def _serve(conn: Connection) -> None:
    """A pool worker: runs the specs it is sent until it is sent None. Ctrl-C is the
    driver's to handle; it ends the workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while (job := conn.recv()) is not None:
        handle, spec = job
        try:
            conn.send((handle, run(spec)))
        except Exception as exc:  # sent as text: not every exception pickles
            conn.send((handle, RunFailed(_one_line(exc))))


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    handle: int | None = None


class ProcessPool:
    """--jobs N: N spawned worker processes on this machine, each running one spec at a
    time, so a worker that dies fails only its own run (it is replaced for the next)."""

    def __init__(self, jobs: int) -> None:
        self._ctx = mp.get_context("spawn")
        self._jobs = jobs
        self._workers: list[_Worker] = []
        self._queue: deque[tuple[int, RunSpec]] = deque()
        self._done: dict[int, RunOutput | BaseException] = {}
        self._count = 0

    def _start_worker(self) -> _Worker:
        ours, theirs = self._ctx.Pipe()
        process = self._ctx.Process(target=_serve, args=(theirs,), daemon=True)
        process.start()
        theirs.close()
        worker = _Worker(process, ours)
        self._workers.append(worker)
        return worker

    def _drop(self, worker: _Worker) -> None:
        worker.process.join(timeout=1)
        worker.conn.close()
        self._workers.remove(worker)

    def _dispatch(self) -> None:
        idle = [w for w in self._workers if w.handle is None]
        while self._queue and (idle or len(self._workers) < self._jobs):
            worker = idle.pop() if idle else self._start_worker()
            handle, spec = self._queue.popleft()
            try:
                worker.conn.send((handle, spec))
            except OSError:  # it died while idle (killed, out of memory): a new one takes it
                self._queue.appendleft((handle, spec))
                self._drop(worker)
                continue
            worker.handle = handle

    def submit(self, spec: RunSpec) -> Hashable:
        self._count += 1
        self._queue.append((self._count, spec))
        self._dispatch()
        return self._count

    def _collect(self) -> None:
        busy = [w for w in self._workers if w.handle is not None]
        ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
        for worker in busy:
            if worker.conn in ready:
                try:
                    handle, outcome = worker.conn.recv()
                except EOFError:  # it died as it answered
                    ready.add(worker.process.sentinel)
                else:
                    self._done[handle] = outcome
                    worker.handle = None
                    continue
            if worker.process.sentinel in ready:
                worker.process.join()
                self._done[worker.handle] = WorkerLost(
                    f"its worker (pid {worker.process.pid}) exited with {worker.process.exitcode}"
                )
                self._drop(worker)
        self._dispatch()

    def wait_one(self, handles: list[Hashable]) -> tuple[Hashable, RunOutput | BaseException]:
        while not (finished := [h for h in handles if h in self._done]):
            self._collect()
        return finished[0], self._done.pop(finished[0])  # type: ignore[index]

    def close(self) -> None:
        for worker in self._workers:
            if worker.handle is None:
                with suppress(OSError):  # one that died idle needs no goodbye
                    worker.conn.send(None)
            else:  # interrupted mid-run: its result is not wanted
                worker.process.terminate()
        for worker in self._workers:
            worker.process.join(timeout=10)
            worker.conn.close()
        self._workers.clear()


def _host_port(address: str) -> tuple[str, int] | None:
    """HOST:PORT of a Ray head (also as ray://HOST:PORT); None for 'auto' and the like."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    return (host.strip("[]"), int(port)) if sep and host and port.isdigit() else None


class BackendError(RuntimeError):
    """A backend that cannot start (Ray not installed, its cluster unreachable): one line."""


class RayTasks:
    """Each run one Ray task of one CPU, on the cluster at `address` or, without one, on a
    local Ray instance of `jobs` CPUs. Ray's own retries are off: RETRIES is the one rule."""

    def __init__(self, jobs: int, address: str | None) -> None:
        import logging

        try:
            import ray
        except ImportError:
            raise BackendError("--backend ray needs Ray: pip install -r requirements.txt") from None

        self._ray = ray
        where = f"the Ray cluster at {address}" if address else f"a local Ray of {jobs} CPUs"
        if address and (head := _host_port(address)):
            try:  # Ray itself retries an unreachable head for minutes
                socket.create_connection(head, timeout=5).close()
            except OSError as exc:
                raise BackendError(f"cannot reach {where}: {exc.strerror or exc}") from None
        try:
            if address:
                ray.init(address=address, logging_level=logging.WARNING)
            else:
                ray.init(num_cpus=jobs, include_dashboard=False, logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise BackendError(f"cannot start {where}: {_one_line(exc)}") from None
        self._run = ray.remote(num_cpus=1, max_retries=0)(run)

    def submit(self, spec: RunSpec) -> Hashable:
        return self._run.remote(spec)

    def wait_one(self, handles: list[Hashable]) -> tuple[Hashable, RunOutput | BaseException]:
        (ready,), _ = self._ray.wait(handles, num_returns=1)
        try:
            return ready, self._ray.get(ready)
        except self._ray.exceptions.RayTaskError as exc:  # the run raised: its own exception
            return ready, exc.cause if isinstance(exc.cause, BaseException) else exc
        except self._ray.exceptions.RayError as exc:  # a worker or node lost
            return ready, exc

    def close(self) -> None:
        self._ray.shutdown()


def make_backend(name: str, jobs: int, address: str | None = None) -> Backend:
    if name == "ray":
        return RayTasks(jobs, address)
    return InProcess() if jobs == 1 else ProcessPool(jobs)


@dataclass
class Failure:
    spec: RunSpec
    error: str


def describe(spec: RunSpec) -> str:
    """A run as a person names it on the command line."""
    reuse = f" --reuse-fdm {spec.reuse_fdm}" if spec.reuse_fdm else ""
    return f"{spec.algorithm} {spec.env} --fdm {spec.fdm}{reuse} seed {spec.seed}"


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, RunFailed):
        return str(exc)
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def execute(
    specs: list[RunSpec], backend: Backend, report: Callable[[str], None]
) -> Iterator[tuple[RunSpec, RunOutput | Failure]]:
    """Each spec's output as it finishes; a run that fails is reported and retried
    RETRIES times, then given as a Failure while the rest of the grid goes on."""
    pending = {backend.submit(spec): (spec, 1) for spec in specs}
    while pending:
        handle, outcome = backend.wait_one(list(pending))
        spec, attempt = pending.pop(handle)
        if not isinstance(outcome, BaseException):
            yield spec, outcome
            continue
        error = _one_line(outcome)
        if attempt <= RETRIES:
            report(f"bench: run {describe(spec)} failed ({error}); retrying it")
            pending[backend.submit(spec)] = (spec, attempt + 1)
        else:
            report(f"bench: run {describe(spec)} failed {attempt} times ({error}); left out")
            yield spec, Failure(spec, error)


class RunStore:
    """DIR/runs/: one JSON file per finished run, holding its spec and its output, written
    whole or not at all, so a grid killed at any moment leaves only complete runs."""

    def __init__(self, out: Path) -> None:
        self.dir = out / "runs"

    @staticmethod
    def key(spec: RunSpec) -> str:
        spec_json = json.dumps(dataclasses.asdict(spec), sort_keys=True)
        digest = hashlib.sha256(spec_json.encode()).hexdigest()[:12]
        name = f"{spec.algorithm}_{spec.env}_{spec.fdm}_{spec.reuse_fdm}_s{spec.seed}"
        return f"{name.replace('/', '_')}-{digest}"

    def _path(self, spec: RunSpec) -> Path:
        return self.dir / f"{self.key(spec)}.json"

    def save(self, spec: RunSpec, output: RunOutput) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self._path(spec)
        blob = {"spec": dataclasses.asdict(spec), **dataclasses.asdict(output)}
        partial = path.with_suffix(f".part{os.getpid()}")
        partial.write_text(json.dumps(blob))
        partial.replace(path)

    def load(self, spec: RunSpec) -> RunOutput | None:
        """The stored output of `spec`, or None if it has none (or one of another spec)."""
        try:
            blob: dict[str, Any] = json.loads(self._path(spec).read_text())
        except (OSError, ValueError):
            return None
        if blob.get("spec") != json.loads(json.dumps(dataclasses.asdict(spec))):
            return None
        return RunOutput(blob["rows"], blob["curves"])
