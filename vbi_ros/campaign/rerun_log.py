"""``vbi-ros rerun DIR`` on a campaign folder: the SHM pipeline's series as a Rerun recording.

Timeline ``date`` (the segments' start dates, UTC). Entities (Scalars):

    campaign/frequency/f<k>/identified   SSI-COV estimate [Hz]
    campaign/frequency/f<k>/true         true FE frequency of the segment [Hz]
    campaign/temperature/measured        [°C]
    campaign/novelty/t2, campaign/novelty/ucl   Hotelling T² and its control limit [-]
    campaign/novelty/alarm               1 at an alarm, 0 otherwise
    campaign/damage/level<j>             ground-truth damage level of entry j [-]
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from vbi_ros.campaign.shm import identify_folder, load_folder, novelty


def log_campaign(rec: Any, folder: Path) -> int:
    """Log the series of ``folder`` into ``rec``; returns the number of segments."""
    import rerun as rr

    camp = load_folder(folder)
    rows = identify_folder(camp, folder)
    nov = novelty(camp, rows)
    stamps = np.array([np.datetime64(datetime.fromisoformat(r["start"]).replace(tzinfo=None), "ns")
                       for r in rows])
    idx = [rr.TimeColumn("date", timestamp=stamps)]

    def series(path: str, values: Any) -> None:
        rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))

    f = np.array([r["frequencies_hz"] for r in rows], dtype=float)
    ft = np.array([r["true_frequencies_hz"] for r in rows], dtype=float)
    for k in range(f.shape[1]):
        series(f"campaign/frequency/f{k + 1}/identified", f[:, k])
        series(f"campaign/frequency/f{k + 1}/true", ft[:, k])
    series("campaign/temperature/measured", [r["temperature_measured"] for r in rows])
    series("campaign/novelty/t2", nov["t2"])
    series("campaign/novelty/ucl", np.full(len(rows), nov["ucl"]))
    series("campaign/novelty/alarm", nov["alarm"].astype(float))
    levels = np.array([r["damage_levels"] for r in rows], dtype=float).reshape(len(rows), -1)
    for j in range(levels.shape[1]):
        series(f"campaign/damage/level{j}", levels[:, j])
    return len(rows)


def convert_campaign(folder: Path, output: Path) -> int:
    """Write ``output`` (.rrd, atomically); returns the number of segments."""
    from vbi_ros.cli.cmd_rerun import _write_recording

    return int(_write_recording(output, folder, None, None, lambda rec: log_campaign(rec, folder)))
