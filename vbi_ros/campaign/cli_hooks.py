"""What ``vbi-ros score DIR`` and ``vbi-ros plot DIR`` do on a campaign folder."""

from __future__ import annotations

import json
from pathlib import Path


def score_folder(folder: Path, output: str | None) -> int:
    """Run the reference SHM pipeline on ``folder``, print the scores, write DIR/shm/scores.json
    (and ``output`` if given)."""
    from vbi_ros.campaign.shm import load_folder, score_campaign, summary_lines

    camp = load_folder(folder)
    scores = score_campaign(camp, folder)
    for line in summary_lines(scores):
        print(line)
    if output:
        with open(output, "w", encoding="utf-8") as fh:
            json.dump(scores, fh, indent=1, sort_keys=True)
    return 0


def plot_folder(folder: Path, out: Path | None) -> int:
    """Write the campaign figures (DIR/plots/ by default) and print their paths."""
    from vbi_ros.campaign.plots import plot_campaign
    from vbi_ros.campaign.shm import load_folder

    for path in plot_campaign(load_folder(folder), folder, out):
        print(path, flush=True)
    return 0
