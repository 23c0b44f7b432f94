"""PNG figures of a scored campaign folder (matplotlib, Agg), written atomically to DIR/plots/:

* ``frequencies_vs_time.png``: tracked f1..f_m (dots) and the true FE frequencies (lines) against
  the date, damage onset and end of training marked;
* ``frequencies_vs_temperature.png``: tracked frequencies against the measured temperature,
  healthy and damaged segments in different colours, the compensation model drawn (regression:
  the fitted curve; PCA: the environmental part of the training segments);
* ``control_chart.png``: Hotelling T² against the date with the UCL, alarms, training end and onset.
"""

from __future__ import annotations

import os
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from vbi_ros.campaign.shm import _design, identify_folder, novelty
from vbi_ros.campaign.spec import Campaign
from vbi_ros.io.atomic import write_atomic


def _save(fig: Any, path: Path) -> None:
    write_atomic(path, lambda p: fig.savefig(p, dpi=120, format="png"), suffix=".png")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)  # the temporary file's 0600 would otherwise stay


def plot_campaign(camp: Campaign, folder: Path, out: Path | None = None) -> list[Path]:
    """Write the figures into ``out`` (default DIR/plots); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = identify_folder(camp, folder)
    nov = novelty(camp, rows)
    p = camp.model.shm.modes
    out = out if out is not None else folder / "plots"
    out.mkdir(parents=True, exist_ok=True)
    dates = [datetime.fromisoformat(r["start"]) for r in rows]
    f = np.array([r["frequencies_hz"] for r in rows], dtype=float)
    ft = np.array([r["true_frequencies_hz"] for r in rows], dtype=float)
    temp = np.array([r["temperature_measured"] for r in rows], dtype=float)
    day = np.array([r["mid_day"] for r in rows], dtype=float)
    onset = camp.onset_day
    onset_date = camp.start + timedelta(days=onset) if onset is not None else None
    train_end = camp.start + timedelta(days=camp.model.shm.training_days)
    damaged = (day >= onset) if onset is not None else np.zeros(len(rows), dtype=bool)
    paths: list[Path] = []

    fig, axes = plt.subplots(p, 1, figsize=(10, 2.4 * p), sharex=True, squeeze=False)
    for k in range(p):
        ax = axes[k, 0]
        ax.plot(dates, ft[:, k], "-", color="0.3", lw=1, label="true (FE)")
        ax.plot(dates, f[:, k], ".", ms=3, color="C0", label="SSI-COV")
        ax.set_ylabel(f"f{k + 1} [Hz]")
        ax.axvline(train_end, color="C2", ls=":", label="end of training")
        if onset_date is not None:
            ax.axvline(onset_date, color="C3", ls="--", label="damage onset")
    axes[0, 0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("date (UTC)")
    fig.suptitle(f"{camp.name}: tracked frequencies")
    fig.autofmt_xdate()
    paths.append(out / "frequencies_vs_time.png")
    _save(fig, paths[-1])
    plt.close(fig)

    fig, axes = plt.subplots(1, p, figsize=(4 * p, 3.6), squeeze=False)
    grid = np.linspace(np.nanmin(temp), np.nanmax(temp), 100)
    model = _design(grid, nov["knee"]) @ nov["coef"] if nov["coef"] is not None else None
    train = nov["train"]
    for k in range(p):
        ax = axes[0, k]
        ax.plot(temp[~damaged], f[~damaged, k], ".", ms=3, color="C0", label="healthy")
        ax.plot(temp[damaged], f[damaged, k], ".", ms=3, color="C3", label="damaged")
        if model is not None:
            ax.plot(grid, model[:, k], "-", color="k", lw=1, label="compensation (training)")
        else:  # PCA: no temperature model; its environmental part of the training segments
            ax.plot(temp[train], nov["pred"][train, k], "x", ms=3, color="k", label="PCA environmental part (training)")
        ax.set_xlabel("measured temperature [°C]")
        ax.set_ylabel(f"f{k + 1} [Hz]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{camp.name}: frequencies against temperature")
    fig.tight_layout()
    paths.append(out / "frequencies_vs_temperature.png")
    _save(fig, paths[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 3.6))
    t2 = nov["t2"]
    ax.semilogy(dates, np.maximum(t2, 1e-3), ".", ms=3, color="C0", label="Hotelling T²")
    al = nov["alarm"]
    ax.semilogy([d for d, a in zip(dates, al) if a], np.maximum(t2[al], 1e-3), "o", mfc="none",
                color="C3", ms=6, label="alarm")
    ax.axhline(nov["ucl"], color="k", lw=1, label=f"UCL ({nov['ucl']:.1f})")
    ax.axvline(train_end, color="C2", ls=":", label="end of training")  # type: ignore[arg-type]
    if onset_date is not None:
        ax.axvline(onset_date, color="C3", ls="--", label="damage onset")  # type: ignore[arg-type]
    ax.set_ylabel("T² [-]")
    ax.set_xlabel("date (UTC)")
    ax.legend(fontsize=7, ncol=5, loc="upper left")
    ax.set_title(f"{camp.name}: control chart")
    fig.autofmt_xdate()
    paths.append(out / "control_chart.png")
    _save(fig, paths[-1])
    plt.close(fig)
    return paths
