"""rosbag2 ``metadata.yaml`` (version 9, Jazzy): model, writer and tolerant reader.

The file is ``{rosbag2_bagfile_information: {...}}`` with, in rosbag2's order: ``version``,
``storage_identifier``, ``duration.nanoseconds``, ``starting_time.nanoseconds_since_epoch``,
``message_count``, ``topics_with_message_count`` (``topic_metadata`` = name, type,
serialization_format, offered_qos_profiles as a YAML string, type_description_hash),
``compression_format``, ``compression_mode``, ``relative_file_paths``, ``files``,
``custom_data`` and ``ros_distro``.

MCAP chunk compression is internal to the storage plugin, so ``compression_format`` and
``compression_mode`` stay empty (rosbag2 would otherwise try to decompress whole files).
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from vbi_ros.bag.errors import BagError, BagMetadataError, one_line, show
from vbi_ros.bag.qos import QosProfile, dump_profiles, parse_profiles
from vbi_ros.bag.yamltext import dump_block

METADATA_FILENAME = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_ID = "mcap"
ROS_DISTRO = "jazzy"
TOP_KEY = "rosbag2_bagfile_information"


@dataclass(frozen=True)
class TopicMetadata:
    """One recorded topic."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""


@dataclass(frozen=True)
class TopicInformation:
    """A topic and how many messages it has in the bag."""

    topic_metadata: TopicMetadata
    message_count: int


@dataclass(frozen=True)
class FileInformation:
    """One storage file of the bag."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """The content of ``metadata.yaml``."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInformation, ...]
    files: tuple[FileInformation, ...]
    custom_data: Mapping[str, str] = field(default_factory=dict)
    version: int = METADATA_VERSION
    storage_identifier: str = STORAGE_ID
    compression_format: str = ""
    compression_mode: str = ""
    ros_distro: str = ROS_DISTRO

    @property
    def relative_file_paths(self) -> list[str]:
        """File names relative to the bag folder."""
        return [f.path for f in self.files]

    def to_dict(self) -> dict[str, Any]:
        """The inner mapping (what rosbag2 also stores as MCAP ``serialized_metadata``)."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.topic_metadata.name,
                        "type": t.topic_metadata.type,
                        "serialization_format": t.topic_metadata.serialization_format,
                        "offered_qos_profiles": dump_profiles(t.topic_metadata.offered_qos_profiles),
                        "type_description_hash": t.topic_metadata.type_description_hash,
                    },
                    "message_count": int(t.message_count),
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                    "duration": {"nanoseconds": int(f.duration_ns)},
                    "message_count": int(f.message_count),
                }
                for f in self.files
            ],
            "custom_data": {str(k): str(v) for k, v in self.custom_data.items()},
            "ros_distro": self.ros_distro,
        }


def dump_yaml(data: Any) -> str:
    """YAML text in block style, keys in insertion order, never with ``&id`` aliases."""
    return dump_block(data)


def serialize_metadata(metadata: BagMetadata) -> str:
    """The text stored in the MCAP ``rosbag2`` metadata record (``serialized_metadata``)."""
    return dump_yaml(metadata.to_dict())


def write_metadata(folder: Path, metadata: BagMetadata) -> Path:
    """Write ``folder/metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = folder / METADATA_FILENAME
    tmp = folder / f".{METADATA_FILENAME}.tmp"
    text = dump_yaml({TOP_KEY: metadata.to_dict()})
    try:
        if os.path.lexists(tmp):
            os.unlink(tmp)  # never write through a stale file or a planted symlink
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        with open(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        raise BagError(f"{path}: cannot write metadata: {exc.strerror or exc}") from exc
    return path


#: Largest accepted ``metadata.yaml`` (a bag with thousands of topics has well under 1 MiB).
MAX_METADATA_BYTES = 16 * 2**20
_INT_MAX = 2**63 - 1


class _Fields:
    """Typed access to the parsed YAML, with one-line errors naming the field."""

    def __init__(self, path: Path | str) -> None:
        self.path = path

    def fail(self, where: str, value: Any, allowed: str) -> BagMetadataError:
        return BagMetadataError(
            f"{self.path}: {where} = {show(value)}: {allowed}{_rebuild_hint(self.path)}"
        )

    def mapping(self, node: Any, where: str, default_empty: bool = True) -> Mapping[str, Any]:
        if node is None and default_empty:
            return {}
        if not isinstance(node, Mapping):
            raise self.fail(where, node, "must be a mapping")
        return node

    def sequence(self, node: Any, where: str) -> list[Any]:
        if node is None:
            return []
        if not isinstance(node, list):
            raise self.fail(where, node, "must be a list")
        return node

    def integer(self, node: Any, where: str, default: int = 0) -> int:
        if node is None or node == "":
            return default
        if isinstance(node, bool) or not isinstance(node, (int, str)):
            raise self.fail(where, node, f"must be an integer from 0 to {_INT_MAX}")
        try:
            value = int(node)
        except ValueError:
            raise self.fail(where, node, f"must be an integer from 0 to {_INT_MAX}") from None
        if not 0 <= value <= _INT_MAX:
            raise self.fail(where, node, f"must be an integer from 0 to {_INT_MAX}")
        return value

    def nanoseconds(self, node: Any, key: str, where: str) -> int:
        if isinstance(node, Mapping):
            return self.integer(node.get(key), f"{where}.{key}")
        return self.integer(node, where)

    def text(self, node: Any, where: str, default: str = "", limit: int = 1 << 20) -> str:
        if node is None:
            return default
        if isinstance(node, (list, dict, bytes)) or not isinstance(node, (str, int, float, bool)):
            raise self.fail(where, node, "must be a string")
        value = node if isinstance(node, str) else str(node)
        if len(value) > limit:
            raise self.fail(where, value, f"must be at most {limit} characters")
        return value


def _rebuild_hint(path: Path | str) -> str:
    folder = Path(path).parent
    return f" - `vbi-ros bag recover {folder}` rebuilds metadata.yaml from the .mcap files"


def metadata_from_dict(info: Mapping[str, Any], path: Path | str = METADATA_FILENAME) -> BagMetadata:
    """Parse the inner mapping of any rosbag2 version (>= 1); missing fields get defaults.

    Fields of the wrong type or out of range raise :class:`BagMetadataError` (one line, naming
    the field); ``path`` is the file named in the message.
    """
    f = _Fields(path)
    info = f.mapping(info, TOP_KEY, default_empty=False)
    topics = []
    for k, item in enumerate(f.sequence(info.get("topics_with_message_count"),
                                        "topics_with_message_count")):
        where = f"topics_with_message_count[{k}]"
        item = f.mapping(item, where, default_empty=False)
        tm = f.mapping(item.get("topic_metadata"), f"{where}.topic_metadata")
        qos = tm.get("offered_qos_profiles")
        if qos is not None and not isinstance(qos, (str, list)):
            raise f.fail(f"{where}.topic_metadata.offered_qos_profiles", qos,
                         "must be a YAML string or a list")
        topics.append(
            TopicInformation(
                TopicMetadata(
                    name=f.text(tm.get("name"), f"{where}.topic_metadata.name"),
                    type=f.text(tm.get("type"), f"{where}.topic_metadata.type"),
                    serialization_format=f.text(tm.get("serialization_format"),
                                                f"{where}.topic_metadata.serialization_format",
                                                "cdr"),
                    offered_qos_profiles=tuple(parse_profiles(qos)),
                    type_description_hash=f.text(tm.get("type_description_hash"),
                                                 f"{where}.topic_metadata.type_description_hash"),
                ),
                f.integer(item.get("message_count"), f"{where}.message_count"),
            )
        )
    files = []
    for k, node in enumerate(f.sequence(info.get("files"), "files")):
        where = f"files[{k}]"
        node = f.mapping(node, where, default_empty=False)
        if node.get("path") in (None, ""):
            raise f.fail(f"{where}.path", node.get("path"), "must be a file name")
        files.append(
            FileInformation(
                path=f.text(node.get("path"), f"{where}.path", limit=4096),
                starting_time_ns=f.nanoseconds(node.get("starting_time"),
                                               "nanoseconds_since_epoch", f"{where}.starting_time"),
                duration_ns=f.nanoseconds(node.get("duration"), "nanoseconds", f"{where}.duration"),
                message_count=f.integer(node.get("message_count"), f"{where}.message_count"),
            )
        )
    relative = [
        f.text(p, f"relative_file_paths[{k}]", limit=4096)
        for k, p in enumerate(f.sequence(info.get("relative_file_paths"), "relative_file_paths"))
    ]
    if not files:
        files = [FileInformation(p, 0, 0, 0) for p in relative]
    elif relative and relative != [x.path for x in files]:
        raise f.fail("relative_file_paths", relative,
                     f"does not match files[].path {show([x.path for x in files])}")
    custom: dict[str, str] = {}
    for key, value in f.mapping(info.get("custom_data"), "custom_data").items():
        name = f.text(key, "custom_data key", limit=4096)
        custom[name] = f.text(value, f"custom_data[{name!r}]")
    return BagMetadata(
        starting_time_ns=f.nanoseconds(info.get("starting_time"), "nanoseconds_since_epoch",
                                       "starting_time"),
        duration_ns=f.nanoseconds(info.get("duration"), "nanoseconds", "duration"),
        message_count=f.integer(info.get("message_count"), "message_count"),
        topics=tuple(topics),
        files=tuple(files),
        custom_data=custom,
        version=f.integer(info.get("version"), "version", METADATA_VERSION),
        storage_identifier=f.text(info.get("storage_identifier"), "storage_identifier"),
        compression_format=f.text(info.get("compression_format"), "compression_format"),
        compression_mode=f.text(info.get("compression_mode"), "compression_mode"),
        ros_distro=f.text(info.get("ros_distro"), "ros_distro"),
    )


_MAX_DEPTH = 100
_DEEP_INDENT = re.compile(rf"^[ \t]{{{2 * _MAX_DEPTH},}}\S", re.MULTILINE)
_BRACKETS = str.maketrans("", "", "".join(chr(c) for c in range(128) if chr(c) not in "[]{}"))


def _too_deep(text: str) -> bool:
    """Whether YAML text nests deeper than any metadata.yaml (PyYAML's parse time grows with
    the square of the depth before it runs out of stack)."""
    if _DEEP_INDENT.search(text):
        return True
    depth = 0
    for char in text.translate(_BRACKETS):
        if char in "[{":
            depth += 1
            if depth > _MAX_DEPTH:
                return True
        elif char in "]}":
            depth = max(depth - 1, 0)
    return False


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or type(exc).__name__
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return one_line(f"{problem}{where}", 200)


def read_metadata(folder: Path) -> BagMetadata:
    """Read ``folder/metadata.yaml``; raises :class:`BagMetadataError` if missing or malformed."""
    path = folder / METADATA_FILENAME
    hint = _rebuild_hint(path)
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise BagMetadataError(f"{path}: not a regular file{hint}")
        with open(path, "rb") as stream:
            raw = stream.read(MAX_METADATA_BYTES + 1)
    except FileNotFoundError as exc:
        raise BagMetadataError(f"{path}: no such file") from exc
    except OSError as exc:
        raise BagMetadataError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if len(raw) > MAX_METADATA_BYTES:
        raise BagMetadataError(
            f"{path}: larger than {MAX_METADATA_BYTES // 2**20} MiB, not a rosbag2 metadata file{hint}"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BagMetadataError(
            f"{path}: not a text file (invalid UTF-8 at byte {exc.start}){hint}"
        ) from None
    if _too_deep(text):
        raise BagMetadataError(
            f"{path}: nested more than {_MAX_DEPTH} levels deep, not a rosbag2 metadata file{hint}"
        )
    if "\x00" in text:
        raise BagMetadataError(f"{path}: not a text file (NUL byte at {text.index(chr(0))}){hint}")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagMetadataError(f"{path}: cannot parse metadata: {_yaml_problem(exc)}{hint}") from None
    except (RecursionError, MemoryError, ValueError, TypeError, OverflowError) as exc:
        raise BagMetadataError(
            f"{path}: cannot parse metadata ({type(exc).__name__}){hint}"
        ) from None
    if not isinstance(data, Mapping) or not isinstance(data.get(TOP_KEY), Mapping):
        raise BagMetadataError(
            f"{path}: not a rosbag2 metadata file (no '{TOP_KEY}' mapping){hint}"
        )
    return metadata_from_dict(data[TOP_KEY], path)
