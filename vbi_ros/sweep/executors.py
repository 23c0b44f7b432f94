"""Where the runs execute: in-process, on a local process pool, or on a Dask cluster.

Every executor calls the same worker function (:func:`vbi_ros.sweep.run.execute_run`) and
gets back serialised Parquet bytes; only this (driver) process writes files, so the output
folder needs to exist only where the driver runs, and the local and Dask datasets are the same
(the results do not depend on the worker: one BLAS thread, no shared state but caches).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from vbi_ros.sweep import dataset
from vbi_ros.sweep.pools import run_on_dask, run_on_local_pool
from vbi_ros.sweep.resolve import resolve_run, run_count, validate_run
from vbi_ros.sweep.run import (
    RunOutcome,
    RunStatus,
    build_run_config,
    check_run_budget,
    execute_run,
    output_plan,
)
from vbi_ros.sweep.spec import Sweep, SweepError


class ExecutorKind(str, Enum):
    SERIAL = "serial"
    LOCAL = "local"
    DASK = "dask"


@dataclass(frozen=True)
class SweepReport:
    """Summary of a sweep invocation."""

    folder: Path
    total: int
    computed: int
    skipped: int
    failed: int
    errors: tuple[tuple[int, str], ...]
    wall_time_s: float
    executor: ExecutorKind
    workers: int

    @property
    def runs_per_s(self) -> float:
        return self.computed / self.wall_time_s if self.wall_time_s > 0 else 0.0


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# ---------------------------------------------------------------------------- local pool
def _run_serial(sweep: Sweep, todo: list[int], sink: Callable[[RunOutcome], None]) -> None:
    for i in todo:
        sink(execute_run(sweep, i))


def _run_local(sweep: Sweep, todo: list[int], workers: int,
               sink: Callable[[RunOutcome], None]) -> None:
    run_on_local_pool(sweep, execute_run, todo, workers, sink)


# ---------------------------------------------------------------------------- dask
def _run_dask(sweep: Sweep, todo: list[int], address: str,
              sink: Callable[[RunOutcome], None]) -> int:
    """Run on an existing Dask scheduler; returns its worker thread count."""
    return run_on_dask(sweep, execute_run, todo, address, sink,
                       key_prefix=f"vbi-sweep-{sweep.fingerprint()[:12]}", error=SweepError)


# ---------------------------------------------------------------------------- driver
def check_sweep(sweep: Sweep) -> None:
    """Fail early, with one line, on a sweep whose first run cannot be built."""
    output_plan(sweep)
    run = resolve_run(sweep, 0)
    loaded, iso = validate_run(run, sweep)
    check_run_budget(build_run_config(loaded, iso), f"{sweep.source} run 0")


def run_sweep(sweep: Sweep, folder: Path, *, workers: int | None = None,
              scheduler: str | None = None, progress: bool = False,
              overwrite: bool = False) -> SweepReport:
    """Run every run of ``sweep`` not already in ``folder``; write the dataset.

    ``workers``: local processes (default: all cores; 1 = in this process); ``scheduler``:
    address of a Dask distributed scheduler (then ``workers`` is ignored)."""
    start = time.perf_counter()
    plan = output_plan(sweep)
    check_sweep(sweep)
    n = run_count(sweep)
    dataset.prepare(folder, sweep, n, overwrite)
    records = dataset.existing_runs(folder, sweep, n, plan.digest())
    todo = [i for i in range(n) if i not in records]
    skipped = len(records)
    errors: list[tuple[int, str]] = []
    computed = 0
    kind = ExecutorKind.DASK if scheduler else (
        ExecutorKind.SERIAL if (workers or default_workers()) <= 1 or len(todo) <= 1
        else ExecutorKind.LOCAL)
    n_workers = 1 if kind is ExecutorKind.SERIAL else (workers or default_workers())
    bar = _progress(len(todo), sweep.model.name, progress)

    def sink(outcome: RunOutcome) -> None:
        nonlocal computed
        dataset.write_run(folder, outcome)
        records[outcome.index] = outcome.record
        computed += 1
        if outcome.status is RunStatus.FAILED:
            errors.append((outcome.index, outcome.error or "failed"))
        if bar is not None:
            bar.update(1)
            if errors:
                bar.set_postfix(failed=len(errors), refresh=False)

    try:
        if not todo:
            pass
        elif kind is ExecutorKind.DASK:
            assert scheduler is not None
            n_workers = _run_dask(sweep, todo, scheduler, sink)
        elif kind is ExecutorKind.LOCAL:
            _run_local(sweep, todo, n_workers, sink)
        else:
            _run_serial(sweep, todo, sink)
    finally:
        if bar is not None:
            bar.close()
        dataset.write_index(folder, records.values(), sweep.keys)
    return SweepReport(folder, n, computed, skipped, len(errors), tuple(sorted(errors)),
                       time.perf_counter() - start, kind, n_workers)


def _progress(total: int, name: str, enabled: bool) -> Any:
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc=name, file=sys.stderr, smoothing=0.1)
