"""How a vehicle's messages are told apart: a topic of its own, or a shared topic and the frame id.

A vehicle topic template of the catalogue (``vehicles.imu.topic``,
``vehicles.axle_accelerometers.topic``, ``vehicles.odometry.topic`` and
``ground_truth.vehicle_state.topic``) takes one of two forms:

* **per vehicle**: it contains ``{name}`` once, and each vehicle gets its own topic
  (``/vehicles/{name}/imu`` → ``/vehicles/car/imu``): easy to plot, but an endless
  random-traffic run adds four topics per vehicle, and every DDS participant that sees them
  keeps a few kB of state per topic name for the rest of its life;
* **shared**: it has no placeholder (``/vehicles/imu``); every vehicle publishes on that one
  topic and each message names its vehicle in the first token of a frame id: ``<vehicle>/imu``
  (``sensor_msgs/Imu``), ``<vehicle>/axle_accelerometers`` and ``<vehicle>/vehicle_state``
  (``trajectory_msgs/JointTrajectory``), and the child frame ``<vehicle>/front_axle``
  (``nav_msgs/Odometry``, whose ``frame_id`` is ``road``). The topic set stays bounded however
  many vehicles come and go (``msgs_config/sensors_traffic.yaml``).

Vehicle names are ROS name tokens (``[A-Za-z][A-Za-z0-9_]*``), so they never contain ``/``.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the catalogue's schema checks templates with this module
    from vbi_ros.sensors.catalogue import Catalogue, Topic

NAME_FIELD = "{name}"
Stream = tuple[str, str]
"""One vehicle's (or the bridge's) messages on a topic: ``(topic, vehicle)``; vehicle "" for
the bridge's topics (the outbox keys a vehicle's streams by its name on either kind of topic)."""
VEHICLE_FIELDS = {"imu": "vehicles.imu", "axle_accelerometers": "vehicles.axle_accelerometers",
                  "vehicle_state": "ground_truth.vehicle_state", "odometry": "vehicles.odometry"}
"""A vehicle's stream kinds and the catalogue field (``section.group``) of each one's topic."""
FRAME_SUFFIXES = frozenset({"imu", "axle_accelerometers", "vehicle_state", "front_axle"})
"""The second token of a vehicle message's frame id (see the module docstring)."""


def is_shared(template: str) -> bool:
    """Whether every vehicle publishes on this one topic (no ``{name}`` in the template)."""
    return NAME_FIELD not in template


def check_template(template: str) -> str:
    """``template`` if it is a valid vehicle topic template; ValueError saying why otherwise."""
    if template.count(NAME_FIELD) > 1:
        raise ValueError(f"{template!r}: '{NAME_FIELD}' may appear once (a topic per vehicle) "
                         "or not at all (one topic shared by every vehicle)")
    rest = template.replace(NAME_FIELD, "")
    if "{" in rest or "}" in rest:
        raise ValueError(f"{template!r}: the only placeholder a vehicle topic takes is '{NAME_FIELD}'")
    return template


def template_regex(template: str) -> re.Pattern[str]:
    """Matches the topics of a vehicle topic template; group ``name`` is the vehicle's (empty
    on a shared topic)."""
    if is_shared(template):
        return re.compile("^" + re.escape(template) + "(?P<name>)$")
    head, _, tail = template.partition(NAME_FIELD)
    return re.compile("^" + re.escape(head) + r"(?P<name>[^/]+)" + re.escape(tail) + "$")


def message_vehicle(msg: Any) -> str:
    """The vehicle of a decoded vehicle message: ``child_frame_id`` of an Odometry, else the
    header's ``frame_id``; "" if that frame id is not ``<vehicle>/<suffix>`` of a vehicle
    stream (a message from another tool on the topic: no vehicle's)."""
    child = getattr(msg, "child_frame_id", None)
    frame = str(child) if child is not None else str(msg.header.frame_id)
    name, _, suffix = frame.partition("/")
    return name if name and suffix in FRAME_SUFFIXES else ""


def vehicle_specs(catalogue: Catalogue) -> dict[str, Topic]:
    """The catalogue's topic entry of each vehicle stream kind (:data:`VEHICLE_FIELDS`)."""
    out = {}
    for kind, field in VEHICLE_FIELDS.items():
        section, group = field.split(".")
        out[kind] = getattr(getattr(catalogue, section), group)
    return out


def vehicle_templates(catalogue: Catalogue) -> dict[str, str]:
    """The vehicle topic templates by kind: ``imu``, ``axle_accelerometers``,
    ``vehicle_state``, ``odometry``; each with ``{name}`` or shared (see the module docstring)."""
    return {kind: spec.topic for kind, spec in vehicle_specs(catalogue).items()}


def vehicle_topics(catalogue: Catalogue, name: str) -> dict[str, str]:
    """A vehicle's topics by kind (see :func:`vehicle_templates`)."""
    return {kind: template.format(name=name) for kind, template in vehicle_templates(catalogue).items()}


def shared_topics(catalogue: Catalogue) -> set[str]:
    """The vehicle topics every vehicle publishes on (templates without ``{name}``)."""
    return {t for t in vehicle_templates(catalogue).values() if is_shared(t)}
