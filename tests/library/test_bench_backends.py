"""bench's backends: a grid on Ray gives the summary.csv of the local pool byte for byte; a
run that raises or loses its worker is retried once and reported, the rest of the grid
completes; `--resume DIR` runs only what DIR lacks, after a failure or an interruption.

The faults are real: the runs go to spawned pool workers and Ray workers, where a start-up
hook (sitecustomize on PYTHONPATH, never in the product) makes chosen seeds raise or kill
their own worker process."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from taspl_core.bench.cli import main

GRID = ["--algorithm", "piloting", "--env", "CartPole-v1", "--variant", "fn", "--quick"]

FAULTS = '''
"""Test hook: wrap taspl_core.bench.runner.run as it is imported, in every process."""
import importlib.abc, importlib.util, os, sys
from pathlib import Path

class _Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name != "taspl_core.bench.runner":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            real = module.run

            def run(spec_):
                marks = Path(os.environ["FAULT_MARKS"])
                if spec_.seed == int(os.environ["FAULT_RAISE_SEED"]):
                    raise RuntimeError(f"injected fault in seed {spec_.seed}")
                first = marks / f"lost-{spec_.seed}"
                if spec_.seed == int(os.environ["FAULT_LOSE_SEED"]) and not first.exists():
                    first.touch()
                    os._exit(9)  # the worker process dies mid-run
                return real(spec_)

            run.__module__, run.__qualname__ = module.__name__, "run"  # pickled by name
            module.run = run

        spec.loader.exec_module = exec_module
        return spec

sys.meta_path.insert(0, _Hook())
'''


def bench(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bench", *args], capture_output=True, text=True, env=env, timeout=300, **kw
    )


def faulty_env(tmp_path: Path, raise_seed: int, lose_seed: int) -> dict:
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(FAULTS)
    (tmp_path / "marks").mkdir()
    return {
        **os.environ,
        "PYTHONPATH": f"{hook}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "FAULT_MARKS": str(tmp_path / "marks"),
        "FAULT_RAISE_SEED": str(raise_seed),
        "FAULT_LOSE_SEED": str(lose_seed),
    }


def rows_by_seed(out: Path) -> dict[str, list[str]]:
    lines = (out / "summary.csv").read_text().splitlines()
    seed = lines[0].split(",").index("seed")
    seeds: dict[str, list[str]] = {}
    for line in lines[1:]:
        seeds.setdefault(line.split(",")[seed], []).append(line)
    return seeds


@pytest.mark.learning
def test_ray_and_the_local_pool_give_the_same_summary_byte_for_byte(tmp_path) -> None:
    grid = [*GRID, "--algorithm", "piloting", "tips", "--seeds", "2", "--jobs", "2"]
    local = bench(*grid, "--out", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    on_ray = bench(*grid, "--backend", "ray", "--out", str(tmp_path / "ray"))
    assert on_ray.returncode == 0, on_ray.stderr
    summary = (tmp_path / "local" / "summary.csv").read_bytes()
    assert summary == (tmp_path / "ray" / "summary.csv").read_bytes()
    assert summary.count(b"\n") == 1 + 2 * 2 * 2  # header, 2 algorithms x 2 seeds x 2 variants
    assert (tmp_path / "local" / "table.md").read_text() == (
        tmp_path / "ray" / "table.md"
    ).read_text()


@pytest.mark.learning
@pytest.mark.parametrize("backend", ["local", "ray"])
def test_a_failing_run_is_retried_and_reported_and_resume_runs_only_it(tmp_path, backend) -> None:
    out, ref = tmp_path / "out", tmp_path / "unbroken"
    grid = [*GRID, "--seeds", "3", "--jobs", "2", "--backend", backend]
    if backend == "local":  # an unbroken grid to compare with, and a stale result of seed 0
        assert bench(*grid, "--out", str(ref)).returncode == 0
        (out / "runs").mkdir(parents=True)
        for stale in (ref / "runs").glob("*_s0-*.json"):
            (out / "runs" / stale.name).write_bytes(stale.read_bytes())
    broken = bench(*grid, "--out", str(out), env=faulty_env(tmp_path, raise_seed=0, lose_seed=1))
    assert broken.returncode == 1, broken.stderr
    told = broken.stderr
    assert "run piloting CartPole-v1 --fdm offline seed 0 failed (RuntimeError: injected" in told
    assert "seed 0 failed 2 times (RuntimeError: injected fault in seed 0); left out" in told
    assert "seed 1 failed (" in told and "retrying it" in told  # its worker was lost once
    assert "1 of 3 runs failed" in told and "--resume" in told
    assert sorted(rows_by_seed(out)) == ["1", "2"]  # the rest; no earlier run's seed 0
    for stale in (out / "runs").glob("*_s0-*.json"):
        stale.unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert len(kept) == 2

    resumed = bench(*grid, "--resume", str(out))  # no faults now
    assert resumed.returncode == 0, resumed.stderr
    assert "2 of 3 runs already in" in resumed.stdout
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert len(after) == 3 and all(after[name] == t for name, t in kept.items())
    assert sorted(rows_by_seed(out)) == ["0", "1", "2"]
    if backend == "local":  # the resumed grid wrote what the unbroken one did
        for name in ("summary.csv", "table.md"):
            assert (out / name).read_bytes() == (ref / name).read_bytes(), name


@pytest.mark.learning
def test_an_interrupted_grid_keeps_its_finished_runs_and_resumes(tmp_path) -> None:
    out = tmp_path / "out"
    grid = [*GRID, "--seeds", "4", "--jobs", "1"]
    proc = subprocess.Popen(
        ["bench", *grid, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 240
    while not list((out / "runs").glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert f"--resume {out}" in err
    done = len(list((out / "runs").glob("*.json")))
    assert 1 <= done < 4 and not list((out / "runs").glob("*.part*"))

    resumed = bench(*grid, "--resume", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert f"{done} of 4 runs already in" in resumed.stdout
    assert sorted(rows_by_seed(out)) == ["0", "1", "2", "3"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--address", "auto"], "--address names a Ray cluster: use it with --backend ray"),
        (["--resume", "A", "--out", "B"], "--resume DIR writes to DIR"),
        ([], "give --out DIR (or --resume DIR)"),
        (["--backend", "slurm"], "invalid choice: 'slurm' (choose from 'local', 'ray')"),
    ],
)
def test_bad_backend_flags_say_what_to_give(args, message, capsys) -> None:
    out = [] if "--resume" in args or not args else ["--out", "X"]
    with pytest.raises(SystemExit) as stopped:
        main([*GRID, *args, *out])
    assert stopped.value.code == 2 and message in capsys.readouterr().err


def test_a_ray_cluster_that_cannot_be_reached_is_one_line(tmp_path, capsys) -> None:
    rc = main([*GRID, "--backend", "ray", "--address", "127.0.0.1:1", "--out", str(tmp_path)])
    told = capsys.readouterr().err
    assert rc == 2 and "bench: cannot reach the Ray cluster at 127.0.0.1:1" in told, told
    assert not list(tmp_path.glob("runs/*.json"))
