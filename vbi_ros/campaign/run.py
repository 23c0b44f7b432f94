"""Run a campaign into a folder: every segment not already there, in this process, on a local
process pool or on a Dask cluster (the executors of :mod:`vbi_ros.sweep` reused in form: spawn
pool with one BLAS thread per worker, bounded in-flight window, only the driver writes).

Folder layout: ``DIR/campaign.json`` (the campaign text, its fingerprint, the segment count),
``DIR/segments/seg_NNNNN.{npz,parquet}`` (records + ground truth, :mod:`.segment`).

Resume: a segment is complete when its file exists and its ground truth carries the campaign's
fingerprint; files are written atomically (temporary file + rename), so an interrupted run
leaves only complete segments, and since every segment's random streams derive from
(seed, index) alone, resuming gives the same files as an uninterrupted run.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vbi_ros.campaign.segment import encode, read_truth, segment_stem, simulate_segment, write_segment
from vbi_ros.campaign.spec import Campaign, CampaignError
from vbi_ros.errors import VbiError
from vbi_ros.io.atomic import write_json_atomic
from vbi_ros.sweep.executors import ExecutorKind, default_workers
from vbi_ros.sweep.pools import run_on_dask, run_on_local_pool
from vbi_ros.sweep.run import pin_blas

MANIFEST = "campaign.json"


@dataclass(frozen=True)
class SegmentOutcome:
    index: int
    files: dict[str, bytes]
    error: str | None
    wall_s: float


@dataclass(frozen=True)
class CampaignReport:
    folder: Path
    total: int
    computed: int
    skipped: int
    failed: int
    errors: tuple[tuple[int, str], ...]
    wall_time_s: float
    executor: ExecutorKind
    workers: int
    simulated_hours: float

    @property
    def sim_hours_per_wall_hour(self) -> float:
        return self.simulated_hours / (self.wall_time_s / 3600.0) if self.wall_time_s > 0 else 0.0


def execute_segment(camp: Campaign, index: int) -> SegmentOutcome:
    """Worker entry point: the encoded files of segment ``index`` or its one-line error."""
    pin_blas()
    start = time.perf_counter()
    try:
        data = simulate_segment(camp, index)
        files = encode(data, list(camp.model.output.formats))
    except VbiError as exc:
        return SegmentOutcome(index, {}, str(exc), time.perf_counter() - start)
    return SegmentOutcome(index, files, None, time.perf_counter() - start)


def complete_segments(camp: Campaign, folder: Path) -> set[int]:
    """Indices whose files (every requested format) exist with the campaign's fingerprint."""
    seg_dir = folder / "segments"
    if not seg_dir.is_dir():
        return set()
    fp = camp.fingerprint()
    done: set[int] = set()
    suffixes = [f".{f}" for f in camp.model.output.formats]
    for path in seg_dir.glob("seg_*" + suffixes[0]):
        try:
            index = int(path.stem.removeprefix("seg_"))
        except ValueError:
            continue
        if index >= camp.n_segments:
            continue
        ok = all((truth := read_truth(seg_dir / (segment_stem(index) + s))) is not None
                 and truth.get("fingerprint") == fp for s in suffixes)
        if ok:
            done.add(index)
    return done


def _run_local(camp: Campaign, todo: list[int], workers: int, sink: Callable[[SegmentOutcome], None]) -> None:
    run_on_local_pool(camp, execute_segment, todo, workers, sink)


def _run_dask(camp: Campaign, todo: list[int], address: str, sink: Callable[[SegmentOutcome], None]) -> int:
    return run_on_dask(camp, execute_segment, todo, address, sink,
                       key_prefix=f"vbi-campaign-{camp.fingerprint()[:12]}", error=CampaignError)


def prepare_folder(camp: Campaign, folder: Path) -> None:
    """Create ``folder`` and its manifest; refuse a folder of another campaign."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "segments").mkdir(exist_ok=True)
    manifest = folder / MANIFEST
    fp = camp.fingerprint()
    if manifest.is_file():
        try:
            old = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        if old.get("fingerprint") not in (None, fp):
            raise CampaignError(f"-o {folder}: holds segments of another campaign (or other settings) "
                                f"'{old.get('name')}'; use another folder or --overwrite")
    write_json_atomic(manifest, {"name": camp.name, "fingerprint": fp, "source": camp.source,
                                 "bridge": str(camp.bridge_path), "base_dir": str(camp.base_dir),
                                 "segments": camp.n_segments, "text": camp.text})


def run_campaign(camp: Campaign, folder: Path, *, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = False, limit: int | None = None, overwrite: bool = False) -> CampaignReport:
    """Compute every missing segment (the first ``limit`` only, if given)."""
    start = time.perf_counter()
    if overwrite and (folder / "segments").is_dir():
        for p in (folder / "segments").glob("seg_*"):
            p.unlink()
        (folder / MANIFEST).unlink(missing_ok=True)
    prepare_folder(camp, folder)
    n = camp.n_segments if limit is None else min(camp.n_segments, limit)
    done = complete_segments(camp, folder)
    todo = [i for i in range(n) if i not in done]
    kind = ExecutorKind.DASK if scheduler else (
        ExecutorKind.SERIAL if (workers or default_workers()) <= 1 or len(todo) <= 1 else ExecutorKind.LOCAL)
    n_workers = 1 if kind is ExecutorKind.SERIAL else (workers or default_workers())
    errors: list[tuple[int, str]] = []
    computed = 0
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="seg", desc=camp.name, file=sys.stderr, smoothing=0.1)

    def sink(o: SegmentOutcome) -> None:
        nonlocal computed
        if o.error is None:
            write_segment(folder, o.index, o.files)
            computed += 1
        else:
            errors.append((o.index, o.error))
        if bar is not None:
            bar.update(1)

    try:
        if not todo:
            pass
        elif kind is ExecutorKind.DASK:
            assert scheduler is not None
            n_workers = _run_dask(camp, todo, scheduler, sink)
        elif kind is ExecutorKind.LOCAL:
            _run_local(camp, todo, n_workers, sink)
        else:
            for i in todo:
                sink(execute_segment(camp, i))
    finally:
        if bar is not None:
            bar.close()
    return CampaignReport(folder, n, computed, len(done & set(range(n))), len(errors), tuple(sorted(errors)),
                          time.perf_counter() - start, kind, n_workers,
                          computed * camp.model.segment.length / 3600.0)
