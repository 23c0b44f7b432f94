"""QoS profiles as rosbag2 stores them, without rclpy.

rosbag2 (metadata version 9, Jazzy) stores the offered QoS of each topic as a YAML *string*
holding a list of profiles whose policies are lower-case strings (``keep_last``, ``reliable``,
``best_effort``, ``volatile``, ``transient_local``, ``automatic``...); durations are
``{sec, nsec}`` and "infinite" is ``{sec: 9223372036, nsec: 854775807}``. Older bags
(version <= 8) use the integer values of the ``rmw_qos_*_policy_t`` enums; both are parsed.

The adaptation rules of rosbag2 are reproduced: the recorder requests ``reliable`` only if every
publisher offers it (``transient_local`` likewise), and the player re-offers the recorded profile
when all recorded publishers agree, with the default history (keep last 10).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import yaml

from vbi_ros.bag.yamltext import dump_block
from vbi_ros.simtime import NS_PER_S, split_ns

INFINITE_NS = 9_223_372_036_854_775_807
"""``RMW_DURATION_INFINITE`` in nanoseconds (``{sec: 9223372036, nsec: 854775807}``)."""

_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}

DEFAULT_DEPTH = 10


class History(Enum):
    """``rmw_qos_history_policy_t``; the value is rosbag2's v9 string."""

    SYSTEM_DEFAULT = "system_default"
    KEEP_LAST = "keep_last"
    KEEP_ALL = "keep_all"
    UNKNOWN = "unknown"


class Reliability(Enum):
    """``rmw_qos_reliability_policy_t``."""

    SYSTEM_DEFAULT = "system_default"
    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


class Durability(Enum):
    """``rmw_qos_durability_policy_t``."""

    SYSTEM_DEFAULT = "system_default"
    TRANSIENT_LOCAL = "transient_local"
    VOLATILE = "volatile"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


class Liveliness(Enum):
    """``rmw_qos_liveliness_policy_t`` (value 2, the deprecated manual-by-node, is omitted)."""

    SYSTEM_DEFAULT = "system_default"
    AUTOMATIC = "automatic"
    MANUAL_BY_TOPIC = "manual_by_topic"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


# Integer codes of the rmw enums, used by metadata versions <= 8.
_HISTORY_INT = {0: History.SYSTEM_DEFAULT, 1: History.KEEP_LAST, 2: History.KEEP_ALL, 3: History.UNKNOWN}
_RELIABILITY_INT = {
    0: Reliability.SYSTEM_DEFAULT,
    1: Reliability.RELIABLE,
    2: Reliability.BEST_EFFORT,
    3: Reliability.UNKNOWN,
    4: Reliability.BEST_AVAILABLE,
}
_DURABILITY_INT = {
    0: Durability.SYSTEM_DEFAULT,
    1: Durability.TRANSIENT_LOCAL,
    2: Durability.VOLATILE,
    3: Durability.UNKNOWN,
    4: Durability.BEST_AVAILABLE,
}
_LIVELINESS_INT = {
    0: Liveliness.SYSTEM_DEFAULT,
    1: Liveliness.AUTOMATIC,
    3: Liveliness.MANUAL_BY_TOPIC,
    4: Liveliness.UNKNOWN,
    5: Liveliness.BEST_AVAILABLE,
}


@dataclass(frozen=True, slots=True)
class QosProfile:
    """One QoS profile; durations in nanoseconds (0 = unspecified)."""

    history: History = History.KEEP_LAST
    depth: int = DEFAULT_DEPTH
    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: Liveliness = Liveliness.SYSTEM_DEFAULT
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def compatibility_key(self) -> tuple[object, ...]:
        """The policies that decide compatibility (rosbag2 ignores history and lifespan)."""
        return (
            self.reliability,
            self.durability,
            self.deadline_ns,
            self.liveliness,
            self.liveliness_lease_duration_ns,
        )


def _duration_to_yaml(ns: int) -> dict[str, int]:
    if ns >= INFINITE_NS:
        return {"sec": 9_223_372_036, "nsec": 854_775_807}
    sec, nsec = split_ns(ns)
    return {"sec": sec, "nsec": nsec}


def _duration_from_yaml(node: Any) -> int:
    if not isinstance(node, dict):
        return 0
    sec = int(node.get("sec", 0))
    nsec = int(node.get("nsec", 0))
    if (sec, nsec) in _FOXY_INFINITE:
        return INFINITE_NS
    total = sec * NS_PER_S + nsec
    return min(total, INFINITE_NS)


def profile_to_dict(profile: QosProfile) -> dict[str, Any]:
    """The v9 mapping of one profile (fresh objects every call: no YAML aliases)."""
    return {
        "history": profile.history.value,
        "depth": int(profile.depth),
        "reliability": profile.reliability.value,
        "durability": profile.durability.value,
        "deadline": _duration_to_yaml(profile.deadline_ns),
        "lifespan": _duration_to_yaml(profile.lifespan_ns),
        "liveliness": profile.liveliness.value,
        "liveliness_lease_duration": _duration_to_yaml(profile.liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def dump_profiles(profiles: Sequence[QosProfile]) -> str:
    """Serialise profiles as rosbag2 v9 does: a YAML block sequence, as one string.

    Memoised: the topics of a long recording share a handful of QoS sets, and every topic is
    serialised twice (channel record, metadata), so a bag of thousands of topics needs the
    emitter only a few times and holds one string per set.
    """
    return _dump_profiles(tuple(profiles))


@functools.lru_cache(maxsize=256)
def _dump_profiles(profiles: tuple[QosProfile, ...]) -> str:
    if not profiles:
        return "[]"
    text = dump_block([profile_to_dict(p) for p in profiles], allow_unicode=False, width=80)
    return text.rstrip("\n")


def _enum_from(node: Any, by_int: dict[int, Any], cls: type[Enum], fallback: Any) -> Any:
    if isinstance(node, bool):
        return fallback
    if isinstance(node, int):
        return by_int.get(node, fallback)
    if isinstance(node, str):
        text = node.strip().lower()
        if text.isdigit():
            return by_int.get(int(text), fallback)
        try:
            return cls(text)
        except ValueError:
            return fallback
    return fallback


def profile_from_dict(node: dict[str, Any]) -> QosProfile:
    """Parse one profile mapping (v9 strings or <= v8 integers); unknown values -> UNKNOWN."""
    return QosProfile(
        history=_enum_from(node.get("history"), _HISTORY_INT, History, History.UNKNOWN),
        depth=int(node.get("depth", 0) or 0),
        reliability=_enum_from(
            node.get("reliability"), _RELIABILITY_INT, Reliability, Reliability.UNKNOWN
        ),
        durability=_enum_from(
            node.get("durability"), _DURABILITY_INT, Durability, Durability.UNKNOWN
        ),
        deadline_ns=_duration_from_yaml(node.get("deadline")),
        lifespan_ns=_duration_from_yaml(node.get("lifespan")),
        liveliness=_enum_from(
            node.get("liveliness"), _LIVELINESS_INT, Liveliness, Liveliness.UNKNOWN
        ),
        liveliness_lease_duration_ns=_duration_from_yaml(node.get("liveliness_lease_duration")),
        avoid_ros_namespace_conventions=bool(node.get("avoid_ros_namespace_conventions", False)),
    )


def parse_profiles(serialized: str | Sequence[Any] | None) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` (a YAML string, or an already-parsed list).

    Malformed input yields an empty list: QoS is advisory for playback.
    """
    if serialized is None or serialized == "":
        return []
    try:
        items = yaml.safe_load(serialized) if isinstance(serialized, str) else serialized
    except yaml.YAMLError:
        return []
    except (RecursionError, ValueError, TypeError):
        return []
    if not isinstance(items, list):
        return []
    profiles = []
    for item in items:
        if not isinstance(item, dict):
            continue
        try:
            profiles.append(profile_from_dict(item))
        except (ValueError, TypeError, OverflowError, AttributeError):
            continue  # a malformed profile: QoS is advisory
    return profiles


def adapt_request_to_offers(offers: Sequence[QosProfile], depth: int = DEFAULT_DEPTH) -> QosProfile:
    """The subscription profile that connects to every offering publisher (rosbag2's rule)."""
    base = QosProfile(history=History.KEEP_LAST, depth=depth)
    if not offers:
        return base
    reliable = all(o.reliability == Reliability.RELIABLE for o in offers)
    transient = all(o.durability == Durability.TRANSIENT_LOCAL for o in offers)
    return replace(
        base,
        reliability=Reliability.RELIABLE if reliable else Reliability.BEST_EFFORT,
        durability=Durability.TRANSIENT_LOCAL if transient else Durability.VOLATILE,
    )


def adapt_offer_to_recorded(recorded: Sequence[QosProfile]) -> QosProfile:
    """The publisher profile for playback (rosbag2's rule, default history keep last 10)."""
    if not recorded:
        return QosProfile()
    first = recorded[0]
    if all(p.compatibility_key() == first.compatibility_key() for p in recorded[1:]):
        reliability = first.reliability
        if reliability in (Reliability.UNKNOWN, Reliability.BEST_AVAILABLE):
            reliability = Reliability.RELIABLE
        durability = first.durability
        if durability in (Durability.UNKNOWN, Durability.BEST_AVAILABLE):
            durability = Durability.VOLATILE
        liveliness = first.liveliness
        if liveliness in (Liveliness.UNKNOWN, Liveliness.BEST_AVAILABLE):
            liveliness = Liveliness.SYSTEM_DEFAULT
        return replace(
            first,
            history=History.KEEP_LAST,
            depth=DEFAULT_DEPTH,
            reliability=reliability,
            durability=durability,
            liveliness=liveliness,
        )
    return QosProfile()
