"""The clock epoch of a bag: the wall-clock date of sim time t = 0 (no ROS).

vbi_ros stamps are epoch + sim time (:mod:`vbi_ros.simtime`). A bag says which epoch it used,
looked up in this order:

1. ``metadata.yaml`` ``custom_data['vbi_ros.clock_epoch_ns']`` (the recorder, with the
   launcher's ``clock_epoch``; the offline bag writer);
2. the ``vbi_ros`` MCAP metadata record's ``clock_epoch_ns``;
3. the first ``/ground_truth/run_info`` message (JSON with ``clock_epoch_ns``), which the
   bridge solver publishes at start-up;
4. otherwise 0: stamps are taken as they are (a bag from another tool).
"""

from __future__ import annotations

import json
import struct

from vbi_ros.bag.reader import BagReader

RUN_INFO_TOPIC = "/ground_truth/run_info"
EPOCH_KEY = "clock_epoch_ns"


def _parse(value: object) -> int | None:
    try:
        number = int(str(value).strip())
    except ValueError:
        return None
    return number if 0 <= number < 2**63 else None


def decode_string(data: bytes) -> str:
    """The text of a CDR-serialised ``std_msgs/String`` (either byte order)."""
    if len(data) < 8:
        raise ValueError(f"String message of {len(data)} bytes (need 8)")
    little = data[1] & 1 == 1
    (length,) = struct.unpack_from("<I" if little else ">I", data, 4)
    if length == 0 or 8 + length > len(data):
        raise ValueError("String message with a bad length")
    return data[8:8 + length - 1].decode("utf-8", errors="replace")


def bag_epoch_ns(reader: BagReader) -> int:
    """The bag's clock epoch [ns since 1970] (see the module docstring); 0 if it has none."""
    custom = reader.metadata.custom_data if reader.metadata is not None else {}
    found = _parse(custom.get(f"vbi_ros.{EPOCH_KEY}"))
    if found is not None:
        return found
    record = reader.metadata_records().get("vbi_ros", {})
    found = _parse(record.get(EPOCH_KEY)) if record else None
    if found is not None:
        return found
    try:
        for message in reader.messages([RUN_INFO_TOPIC]):
            info = json.loads(decode_string(bytes(message.data)))
            found = _parse(info.get(EPOCH_KEY)) if isinstance(info, dict) else None
            if found is not None:
                return found
            break
    except (ValueError, TypeError, AttributeError):
        pass
    return 0
