"""The Parquet file of one sweep run: its samples in long format, its record as metadata.

One row per sample and channel: ``run`` (int32), ``group`` and ``channel`` (strings),
``t`` [s] and ``value`` (the group's unit), zstd-compressed with statistics on run, group,
channel and t. The run's JSON record sits in the schema's key-value metadata under
:data:`META_KEY`.
"""

from __future__ import annotations

import io
import json
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from numpy.typing import NDArray

from vbi_ros.sweep.samples import GroupSamples

FloatArray = NDArray[np.float64]

META_KEY = b"vbi_ros.sweep"
"""Parquet key-value metadata key holding a run's JSON record."""


def samples_table(index: int, samples: tuple[GroupSamples, ...]) -> pa.Table:
    """Long-format table: run, group, channel, t, value (one row per sample and channel)."""
    groups: list[str] = []
    channels: list[str] = []
    g_idx: list[FloatArray] = []
    c_idx: list[FloatArray] = []
    ts: list[FloatArray] = []
    vs: list[FloatArray] = []
    for s in samples:
        m, n = s.values.shape
        gi = len(groups)
        groups.append(s.group.value)
        c0 = len(channels)
        channels.extend(s.channels)
        g_idx.append(np.full(m * n, gi, dtype=np.int32))
        c_idx.append(np.repeat(np.arange(c0, c0 + n, dtype=np.int32), m))
        ts.append(np.tile(s.t, n))
        vs.append(np.ascontiguousarray(s.values.T).ravel())
    n_rows = sum(a.size for a in ts)

    def strings(idx: list[FloatArray], names: list[str]) -> pa.Array:
        ind = pa.array(np.concatenate(idx) if idx else np.zeros(0, np.int32), pa.int32())
        return pc.cast(pa.DictionaryArray.from_arrays(ind, pa.array(names, pa.string())),
                       pa.string())

    return pa.table({
        "run": pa.array(np.full(n_rows, index, dtype=np.int32)),
        "group": strings(g_idx, groups),
        "channel": strings(c_idx, channels),
        "t": pa.array(np.concatenate(ts) if ts else np.zeros(0)),
        "value": pa.array(np.concatenate(vs) if vs else np.zeros(0)),
    })


def to_parquet(table: pa.Table, record: dict[str, Any]) -> bytes:
    """The Parquet bytes of ``table`` with ``record`` (JSON, sorted keys) under :data:`META_KEY`."""
    meta = {META_KEY: json.dumps(record, sort_keys=True).encode()}
    table = table.replace_schema_metadata(meta)
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd", write_statistics=["run", "group", "channel", "t"])
    return buf.getvalue()


__all__ = ["META_KEY", "samples_table", "to_parquet"]
