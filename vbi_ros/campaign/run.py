"""Run a campaign into a folder: every segment not already there, in this process, on a local
process pool or on a Dask cluster (the executors of :mod:`vbi_ros.sweep` reused in form: spawn
pool with one BLAS thread per worker, bounded in-flight window, only the driver writes).

Folder layout: ``DIR/campaign.json`` (the campaign text, its fingerprint, the segment count,
the formats), ``DIR/segments/seg_NNNNN.{npz,parquet}`` (records + ground truth, :mod:`.segment`)
and/or the bag folders ``DIR/segments/seg_NNNNN/`` (:mod:`.segment_bag`, with
``DIR/sensors.yaml``, their sensor catalogue).

Resume: a segment is complete when its file of every format exists and its ground truth carries
the campaign's fingerprint (a bag: also the bag layout). Files are written atomically (temporary
file + rename; a bag: a temporary folder renamed when complete), so an interrupted run leaves
only complete segments, and since every segment's random streams derive from (seed, index)
alone, resuming gives the same files as an uninterrupted run.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from vbi_ros.campaign.segment import (
    check_damage,
    encode,
    read_truth,
    segment_index,
    segment_path,
    simulate_segment,
    write_segment,
)
from vbi_ros.campaign.spec import Campaign, CampaignError
from vbi_ros.errors import VbiError
from vbi_ros.io.atomic import write_json_atomic
from vbi_ros.sweep.executors import ExecutorKind, default_workers
from vbi_ros.sweep.pools import run_on_dask, run_on_local_pool
from vbi_ros.sweep.run import pin_blas

MANIFEST = "campaign.json"
SENSORS = "sensors.yaml"
"""The sensor catalogue of the folder's segment bags (``vbi-ros run-algorithm --sensors``)."""


@dataclass(frozen=True)
class SegmentOutcome:
    index: int
    files: dict[str, bytes]
    error: str | None
    wall_s: float
    bag: dict[str, bytes] | None = None
    """The files of the segment's bag folder (format ``bag``), {name: bytes}."""
    converted: bool = False
    """The bag was made from the stored records (:func:`convert_segment`), not simulated."""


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
    converted: int
    """Segments whose bag was made from their stored .npz/.parquet records (no simulation)."""
    simulated_hours: float

    @property
    def sim_hours_per_wall_hour(self) -> float:
        return self.simulated_hours / (self.wall_time_s / 3600.0) if self.wall_time_s > 0 else 0.0


def execute_segment(camp: Campaign, index: int) -> SegmentOutcome:
    """Worker entry point: the encoded files of segment ``index`` or its one-line error."""
    pin_blas()
    start = time.perf_counter()
    formats: list[str] = list(camp.model.output.formats)
    try:
        data = simulate_segment(camp, index)
        files = encode(data, formats)
        bag = None
        if "bag" in formats:
            from vbi_ros.campaign.segment_bag import encode_bag

            bag = encode_bag(camp, data)
    except VbiError as exc:
        return SegmentOutcome(index, {}, str(exc), time.perf_counter() - start)
    return SegmentOutcome(index, files, None, time.perf_counter() - start, bag)


def segment_status(camp: Campaign, folder: Path) -> dict[int, set[str]]:
    """{index: the formats in which segment ``index`` is complete}: files with the campaign's
    fingerprint (a bag: also the current bag layout), for every format the campaign names
    and the .npz/.parquet files it does not name (sources for a bag, :func:`convert_segment`)."""
    seg_dir = folder / "segments"
    if not seg_dir.is_dir():
        return {}
    accepted = camp.accepted_fingerprints()
    formats = set(camp.model.output.formats) | {"npz", "parquet"}
    layout = ""
    if "bag" in formats:
        from vbi_ros.campaign.segment_bag import bag_is_current, bag_layout

        layout = bag_layout(camp)
    status: dict[int, set[str]] = {}
    for path in seg_dir.glob("seg_*"):
        index = segment_index(path)
        if index is None or index >= camp.n_segments:
            continue
        for f in formats:
            if path != segment_path(folder, index, f):
                continue
            if f == "bag":
                ok = path.is_dir() and bag_is_current(path, accepted, layout)
            else:
                ok = path.is_file() and (truth := read_truth(path)) is not None and truth.get("fingerprint") in accepted
            if ok:
                status.setdefault(index, set()).add(f)
    return status


def complete_segments(camp: Campaign, folder: Path) -> set[int]:
    """Indices whose files (every requested format) exist with the campaign's fingerprint
    (bags: and the current bag layout)."""
    wanted = set(camp.model.output.formats)
    return {i for i, have in segment_status(camp, folder).items() if wanted <= have}


def convertible_segments(camp: Campaign, status: dict[int, set[str]]) -> set[int]:
    """Indices that lack only their bag and have a .npz or .parquet file to make it from."""
    wanted = set(camp.model.output.formats)
    if "bag" not in wanted:
        return set()
    return {i for i, have in status.items()
            if "bag" not in have and wanted - {"bag"} <= have and have & {"npz", "parquet"}}


@dataclass(frozen=True)
class ConvertJob:
    """What :func:`convert_segment` needs (a local worker reads the campaign folder)."""

    camp: Campaign
    folder: Path
    source: dict[int, str]  # index -> the format to read


def convert_segment(job: ConvertJob, index: int) -> SegmentOutcome:
    """Worker entry point: the bag of segment ``index`` made from its stored records (the same
    bag as from the simulation: the records are stored losslessly and the bag leaves out the
    only truth field that differs, ``wall_time_s``)."""
    from vbi_ros.campaign.segment import read_segment
    from vbi_ros.campaign.segment_bag import encode_bag

    start = time.perf_counter()
    try:
        data = read_segment(segment_path(job.folder, index, job.source[index]))
        bag = encode_bag(job.camp, data)
    except (VbiError, OSError, KeyError, ValueError) as exc:
        return SegmentOutcome(index, {}, f"making the bag from the stored segment: {exc}", time.perf_counter() - start)
    return SegmentOutcome(index, {}, None, time.perf_counter() - start, bag, converted=True)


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
        if old.get("fingerprint") is not None and old.get("fingerprint") not in camp.accepted_fingerprints():
            raise CampaignError(f"-o {folder}: holds segments of another campaign (or other settings) "
                                f"'{old.get('name')}'; use another folder or --overwrite")
    write_json_atomic(manifest, {"name": camp.name, "fingerprint": fp, "source": camp.source,
                                 "bridge": str(camp.bridge_path), "base_dir": str(camp.base_dir),
                                 "segments": camp.n_segments, "text": camp.text,
                                 "formats": list(camp.model.output.formats)})
    if "bag" in camp.model.output.formats:
        from vbi_ros.campaign.segment_bag import campaign_catalogue, catalogue_yaml
        from vbi_ros.io.atomic import write_atomic

        text = catalogue_yaml(campaign_catalogue(camp))

        def write(path: Path) -> None:
            path.write_text(text, encoding="utf-8")

        write_atomic(folder / SENSORS, write)


def run_campaign(camp: Campaign, folder: Path, *, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = False, limit: int | None = None, overwrite: bool = False) -> CampaignReport:
    """Compute every missing segment (the first ``limit`` only, if given)."""
    start = time.perf_counter()
    check_damage(camp)
    if overwrite and (folder / "segments").is_dir():
        import shutil

        for p in (folder / "segments").glob("seg_*"):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        (folder / MANIFEST).unlink(missing_ok=True)
    prepare_folder(camp, folder)
    n = camp.n_segments if limit is None else min(camp.n_segments, limit)
    status = segment_status(camp, folder)
    wanted = set(camp.model.output.formats)
    done = {i for i, have in status.items() if wanted <= have}
    convert = sorted(i for i in convertible_segments(camp, status) if i < n)
    todo = [i for i in range(n) if i not in done and i not in set(convert)]
    kind = ExecutorKind.DASK if scheduler else (
        ExecutorKind.SERIAL if (workers or default_workers()) <= 1 or len(todo) <= 1 else ExecutorKind.LOCAL)
    n_workers = 1 if kind is ExecutorKind.SERIAL else (workers or default_workers())
    errors: list[tuple[int, str]] = []
    computed = converted = 0
    bar = None
    if progress and (todo or convert):
        from tqdm import tqdm

        bar = tqdm(total=len(todo) + len(convert), unit="seg", desc=camp.name, file=sys.stderr, smoothing=0.1)

    def sink(o: SegmentOutcome) -> None:
        nonlocal computed, converted
        if o.error is None:
            write_segment(folder, o.index, o.files, o.bag)
            if o.converted:
                converted += 1
            else:
                computed += 1
        else:
            errors.append((o.index, o.error))
        if bar is not None:
            bar.update(1)

    try:
        if convert:  # bags from the stored records: on this machine (the workers read DIR)
            job = ConvertJob(camp, folder, {i: "npz" if "npz" in status[i] else "parquet" for i in convert})
            local = min(workers or default_workers(), len(convert))
            if local > 1:
                run_on_local_pool(job, convert_segment, convert, local, sink)
            else:
                for i in convert:
                    sink(convert_segment(job, i))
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
                          time.perf_counter() - start, kind, n_workers, converted,
                          computed * camp.model.segment.length / 3600.0)
