"""Where a recorded bag's vehicle messages are: the vehicle topic templates of its run (no ROS).

A live run's bridge solver lists its catalogue's vehicle topic templates in its latched run
info (``/ground_truth/run_info``, key ``vehicle_topics``: per vehicle with ``{name}``, or shared
by every vehicle, :mod:`vbi_ros.sensors.vehicle_streams`). A reader takes them over its own
catalogue, so a bag recorded with ``msgs_config/sensors_traffic.yaml`` reads without being told.
A bag without them (an older or offline bag, another tool's) keeps the catalogue's.
"""

from __future__ import annotations

import json

from vbi_ros.bag.epoch import RUN_INFO_TOPIC, decode_string
from vbi_ros.bag.reader import BagReader
from vbi_ros.sensors.catalogue import Catalogue
from vbi_ros.sensors.vehicle_streams import check_template, vehicle_templates

KINDS = ("imu", "axle_accelerometers", "vehicle_state", "odometry")


def recorded_vehicle_templates(reader: BagReader) -> dict[str, str] | None:
    """The vehicle topic templates of the bag's run info, by kind; None if it has none (or
    malformed ones: then the catalogue's are the best guess)."""
    try:
        for message in reader.messages([RUN_INFO_TOPIC]):
            info = json.loads(decode_string(bytes(message.data)))
            found = info.get("vehicle_topics") if isinstance(info, dict) else None
            if not isinstance(found, dict) or set(found) != set(KINDS):
                return None
            return {kind: check_template(str(found[kind])) for kind in KINDS}
    except (ValueError, TypeError, AttributeError):
        pass
    return None


def catalogue_for_bag(reader: BagReader, catalogue: Catalogue) -> Catalogue:
    """``catalogue`` with the bag's vehicle topic templates, when the bag records them."""
    found = recorded_vehicle_templates(reader)
    if found is None or found == vehicle_templates(catalogue):
        return catalogue
    v = catalogue.vehicles
    vehicles = v.model_copy(update={
        "imu": v.imu.model_copy(update={"topic": found["imu"]}),
        "axle_accelerometers": v.axle_accelerometers.model_copy(update={"topic": found["axle_accelerometers"]}),
        "odometry": v.odometry.model_copy(update={"topic": found["odometry"]})})
    gt = catalogue.ground_truth
    state = gt.vehicle_state.model_copy(update={"topic": found["vehicle_state"]})
    truth = gt.model_copy(update={"vehicle_state": state})
    return catalogue.model_copy(update={"vehicles": vehicles, "ground_truth": truth})
