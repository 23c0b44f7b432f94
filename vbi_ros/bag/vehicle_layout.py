"""Where a recorded bag's vehicle messages are: the vehicle topic templates of its run (no ROS).

A live run's bridge solver lists its catalogue's vehicle topic templates in its latched run
info (``/ground_truth/run_info``, key ``vehicle_topics``: per vehicle with ``{name}``, or shared
by every vehicle, :mod:`vbi_ros.sensors.vehicle_streams`). A reader takes them over its own
catalogue, so a bag recorded with ``msgs_config/sensors_traffic.yaml`` reads without being told.
A bag without them (an older or offline bag, another tool's) keeps the catalogue's.
"""

from __future__ import annotations

import json
from typing import Any

from vbi_ros.bag.epoch import RUN_INFO_TOPIC, decode_string
from vbi_ros.bag.reader import BagReader
from vbi_ros.sensors.catalogue import Catalogue
from vbi_ros.sensors.vehicle_streams import VEHICLE_FIELDS, check_template, vehicle_templates


def recorded_vehicle_templates(reader: BagReader) -> dict[str, str] | None:
    """The vehicle topic templates of the bag's run info, by kind; None if it has none (or
    malformed ones: then the catalogue's are the best guess)."""
    try:
        for message in reader.messages([RUN_INFO_TOPIC]):
            info = json.loads(decode_string(bytes(message.data)))
            found = info.get("vehicle_topics") if isinstance(info, dict) else None
            if not isinstance(found, dict) or set(found) != set(VEHICLE_FIELDS):
                return None
            return {kind: check_template(str(found[kind])) for kind in VEHICLE_FIELDS}
    except (ValueError, TypeError, AttributeError):
        pass
    return None


def catalogue_for_bag(reader: BagReader, catalogue: Catalogue) -> Catalogue:
    """``catalogue`` with the bag's vehicle topic templates, when the bag records them."""
    found = recorded_vehicle_templates(reader)
    if found is None or found == vehicle_templates(catalogue):
        return catalogue
    sections: dict[str, Any] = {}  # section name -> its copy with the recorded topics
    for kind, field in VEHICLE_FIELDS.items():
        name, group = field.split(".")
        section = sections.get(name, getattr(catalogue, name))
        spec = getattr(section, group).model_copy(update={"topic": found[kind]})
        sections[name] = section.model_copy(update={group: spec})
    return catalogue.model_copy(update=sections)
