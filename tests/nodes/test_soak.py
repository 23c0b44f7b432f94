"""A 3-minute random-traffic soak with a recorder (benchmarks/bench_soak.py runs the 30-minute
one): nothing lost, and no node's memory runs away.

Truth: the solver's own count of what it published against the bag read with rosbags; the
resident set of each node process from /proc. The bound on memory here is loose (a short run
mostly shows warm-up); the benchmark fits the growth per 10 minutes over 30 minutes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from conftest import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "benchmarks"))
from bench_soak import run_soak  # noqa: E402

MAX_GROWTH_MB = 15.0  # per node, from 60 s after the start to the end of a 3-minute run


@pytest.mark.slow
def test_three_minutes_of_random_traffic_lose_nothing(ros_domain_id: int, tmp_path: Path) -> None:
    soak = run_soak(3.0, 1.0, 5.0, tmp_path / "bag")
    assert soak.status == 0, soak.log_tail
    assert soak.vehicles >= 30  # vehicles joined and left while it ran
    assert soak.published > 100_000 and soak.recorded == soak.published, (soak.published, soak.recorded)
    assert soak.dropped == 0
    assert soak.topics < 30  # the traffic catalogue's shared vehicle topics: bounded, whatever the traffic
    assert set(soak.samples) == {"bridge_solver", "traffic", "recorder"}
    for node, samples in soak.samples.items():
        after = [mb for t, mb in samples if t >= 60.0]
        assert len(after) >= 10, node
        assert after[-1] - after[0] < MAX_GROWTH_MB, (node, after[0], after[-1])
