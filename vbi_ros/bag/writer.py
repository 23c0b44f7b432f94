"""rosbag2-compatible MCAP bag writer (no rclpy).

A bag is a folder ``<name>/`` holding ``<name>_0.mcap`` (then ``_1``, ``_2``... when split) and,
once closed, ``metadata.yaml``. Each file has profile ``ros2``, one ``ros2msg`` schema per type
(concatenated definitions), one ``cdr`` channel per topic with metadata ``offered_qos_profiles``
and ``topic_type_hash``, compressed chunks with message indexes, a summary with statistics, a
``rosbag2`` metadata record (``serialized_metadata``, ``ROS_DISTRO``) and a ``vbi_ros``
provenance record plus the scenario as an attachment.

Crash safety: the writer writes straight to the file descriptor (no user-space buffer), so every
finished chunk is in the kernel as soon as it is written; :meth:`BagWriter.flush` closes the
open chunk and optionally fsyncs. A file cut anywhere loses at most the open chunk, and
``vbi-ros bag recover`` rebuilds the summary and ``metadata.yaml``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from vbi_ros import __version__
from vbi_ros.bag.chunk_index import pack_chunk_indexes
from vbi_ros.bag.errors import BagError, BagExistsError
from vbi_ros.bag.metadata import (
    ROS_DISTRO,
    BagMetadata,
    FileInformation,
    TopicInformation,
    TopicMetadata,
    serialize_metadata,
    write_metadata,
)
from vbi_ros.bag.msgdef import MessageDefinition
from vbi_ros.bag.qos import QosProfile, dump_profiles

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = f"vbi_ros {__version__} (mcap-python)"
PROVENANCE_RECORD = "vbi_ros"
ROSBAG2_RECORD = "rosbag2"
MiB = 1024 * 1024


class Compression(Enum):
    """Chunk compression."""

    ZSTD = "zstd"
    LZ4 = "lz4"
    NONE = "none"

    def to_mcap(self) -> CompressionType:
        """The mcap library's enum."""
        return {
            Compression.ZSTD: CompressionType.ZSTD,
            Compression.LZ4: CompressionType.LZ4,
            Compression.NONE: CompressionType.NONE,
        }[self]


@dataclass(frozen=True)
class WriterOptions:
    """How a bag is written."""

    compression: Compression = Compression.ZSTD
    chunk_size: int = 1 * MiB
    """Uncompressed bytes after which a chunk is closed."""
    max_file_size: int = 0
    """Split when the current file reaches this many bytes (0: never)."""
    max_file_duration_ns: int = 0
    """Split when a file spans this much log time (0: never)."""
    min_free_bytes: int = 64 * MiB
    """Refuse to start, and stop writing, when the disk has less free space."""
    fsync: bool = True
    """fsync on :meth:`BagWriter.flush` (protects finished chunks against power loss)."""

    def validate(self) -> None:
        """Raise :class:`BagError` on an out-of-range option."""
        if self.chunk_size < 1024:
            raise BagError(f"chunk_size = {self.chunk_size}: must be >= 1024 bytes")
        if self.max_file_size < 0 or 0 < self.max_file_size < 4 * 1024:
            raise BagError(f"max_file_size = {self.max_file_size}: must be 0 (off) or >= 4096 bytes")
        if self.max_file_duration_ns < 0:
            raise BagError(f"max_file_duration = {self.max_file_duration_ns} ns: must be >= 0")
        if self.min_free_bytes < 0:
            raise BagError(f"min_free_space = {self.min_free_bytes}: must be >= 0")


@dataclass(frozen=True)
class TopicSpec:
    """A topic to be recorded."""

    name: str
    type: str
    definition: MessageDefinition | None
    offered_qos: tuple[QosProfile, ...] = ()
    type_hash: str = ""
    serialization_format: str = MESSAGE_ENCODING

    @property
    def effective_hash(self) -> str:
        """The type hash, from the definition if none was given."""
        if self.type_hash:
            return self.type_hash
        return self.definition.type_hash if self.definition else ""


@dataclass(frozen=True)
class Provenance:
    """How a bag was made; stored as the ``vbi_ros`` metadata record and in ``custom_data``."""

    time_source: str
    scenario_name: str = ""
    scenario_text: str = ""
    extra: Mapping[str, str] = field(default_factory=dict)

    def record(self) -> dict[str, str]:
        """The key/value pairs of the metadata record."""
        data = {
            "vbi_ros_version": __version__,
            "time_source": self.time_source,
            "scenario_name": self.scenario_name,
            "scenario_sha256": hashlib.sha256(self.scenario_text.encode("utf-8")).hexdigest()
            if self.scenario_text
            else "",
        }
        data.update({str(k): str(v) for k, v in self.extra.items()})
        return data


class _RawFile:
    """Unbuffered binary output with ``tell``: each write goes to the kernel at once."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        total = len(view)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._pos += total
        return total

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered in user space."""

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def existing_ancestor(path: Path) -> Path:
    """The nearest existing directory at or above ``path``."""
    current = path.absolute()
    while not current.exists():
        current = current.parent
    return current


def check_output(folder: Path, options: WriterOptions) -> None:
    """Everything that can be checked before recording; raises :class:`BagError`."""
    options.validate()
    if folder.exists() or folder.is_symlink():
        raise BagExistsError(
            f"output bag {folder} already exists: choose another name (-o) or remove it"
        )
    anchor = existing_ancestor(folder.parent)
    if not anchor.is_dir():
        raise BagError(f"output bag {folder}: {anchor} is not a directory")
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise BagError(f"output bag {folder}: directory {anchor} is not writable")
    free = shutil.disk_usage(anchor).free
    if free < options.min_free_bytes:
        raise BagError(
            f"output bag {folder}: only {free / MiB:.1f} MiB free on {anchor}, "
            f"need at least {options.min_free_bytes / MiB:.1f} MiB (min_free_space)"
        )


@dataclass
class _FileState:
    path: Path
    raw: _RawFile
    mcap: Writer
    channels: dict[int, int]
    schemas: dict[str, int]
    start_ns: int = -1
    end_ns: int = -1
    count: int = 0
    packed: int = 0  # chunk indexes kept encoded so far (vbi_ros.bag.chunk_index)


class BagWriter:
    """Write a rosbag2 MCAP bag. Not thread-safe: use it from one (writer) thread."""

    def __init__(self, folder: Path | str, options: WriterOptions | None = None) -> None:
        self.folder = Path(folder)
        self.options = options or WriterOptions()
        check_output(self.folder, self.options)
        try:
            self.folder.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"output bag {self.folder}: cannot create: {exc.strerror or exc}") from exc
        self._topics: list[TopicSpec] = []
        # One object for each distinct QoS set and channel metadata: a long random-traffic
        # recording has thousands of topics (four per vehicle) sharing a handful of them.
        self._shared: dict[object, Any] = {}
        self._topic_counts: list[int] = []
        self._files: list[FileInformation] = []
        self._provenance: Provenance | None = None
        self._sequence: list[int] = []
        self._closed = False
        self._bytes_closed_files = 0
        self._file = self._open_file(0)

    # -- properties -------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The bag's name (its folder's name)."""
        return self.folder.name

    @property
    def current_path(self) -> Path:
        """The file being written."""
        return self._file.path

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the kernel so far, over all files."""
        if self._closed:
            return self._bytes_closed_files
        return self._bytes_closed_files + self._file.raw.tell()

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._topic_counts)

    @property
    def topics(self) -> tuple[TopicSpec, ...]:
        """The registered topics, by id."""
        return tuple(self._topics)

    # -- files ------------------------------------------------------------------------------
    def _file_path(self, index: int) -> Path:
        return self.folder / f"{self.name}_{index}.mcap"

    def _open_file(self, index: int) -> _FileState:
        path = self._file_path(index)
        try:
            raw = _RawFile(path)
        except OSError as exc:
            raise BagError(f"{path}: cannot create: {exc.strerror or exc}") from exc
        writer = Writer(
            raw,  # type: ignore[arg-type]
            chunk_size=self.options.chunk_size,
            compression=self.options.compression.to_mcap(),
            enable_data_crcs=True,  # DataEnd CRC: damage outside the chunks is detectable too
        )
        state = _FileState(path, raw, writer, {}, {})
        try:
            writer.start(profile=PROFILE, library=LIBRARY)
            if self._provenance is not None:
                self._write_provenance(state, self._provenance)
            for topic_id, spec in enumerate(self._topics):
                self._register(state, topic_id, spec)
        except OSError as exc:
            raise BagError(f"{path}: write failed: {exc.strerror or exc}") from exc
        return state

    def _write_provenance(self, state: _FileState, provenance: Provenance) -> None:
        state.mcap.add_metadata(PROVENANCE_RECORD, provenance.record())
        if provenance.scenario_text:
            state.mcap.add_attachment(
                create_time=0,
                log_time=0,
                name=provenance.scenario_name or "scenario.yaml",
                media_type="application/yaml",
                data=provenance.scenario_text.encode("utf-8"),
            )

    def _register(self, state: _FileState, topic_id: int, spec: TopicSpec) -> None:
        schema_id = state.schemas.get(spec.type)
        if schema_id is None:
            text = spec.definition.text if spec.definition else ""
            schema_id = state.mcap.register_schema(
                name=spec.type, encoding=SCHEMA_ENCODING, data=text.encode("utf-8")
            )
            state.schemas[spec.type] = schema_id
        qos_text, type_hash = dump_profiles(spec.offered_qos), spec.effective_hash
        metadata = self._shared.setdefault(("metadata", qos_text, type_hash), {
            "offered_qos_profiles": qos_text,
            "topic_type_hash": type_hash,
        })  # never changed after this: channels may share it
        state.channels[topic_id] = state.mcap.register_channel(
            topic=spec.name,
            message_encoding=spec.serialization_format,
            schema_id=schema_id,
            metadata=metadata,
        )

    def _file_info(self, state: _FileState) -> FileInformation:
        start = max(state.start_ns, 0)
        duration = max(state.end_ns - state.start_ns, 0) if state.count else 0
        return FileInformation(state.path.name, start, duration, state.count)

    def _close_file(self, state: _FileState, custom_data: Mapping[str, str]) -> None:
        info = self._file_info(state)
        metadata = self._metadata([*self._files, info], custom_data)
        state.mcap.add_metadata(
            ROSBAG2_RECORD,
            {"serialized_metadata": serialize_metadata(metadata), "ROS_DISTRO": ROS_DISTRO},
        )
        state.mcap.finish()  # type: ignore[no-untyped-call]
        if self.options.fsync:
            state.raw.fsync()
        self._bytes_closed_files += state.raw.tell()
        state.raw.close()
        self._files.append(info)

    def _split(self) -> None:
        old = self._file
        try:
            self._close_file(old, self._custom_data({}))
        except OSError as exc:
            raise BagError(f"{old.path}: write failed: {exc.strerror or exc}") from exc
        self._file = self._open_file(len(self._files))

    # -- public API -------------------------------------------------------------------------
    def set_provenance(self, provenance: Provenance) -> None:
        """Store how the bag was made (written now and at the start of each later file)."""
        self._provenance = provenance
        try:
            self._write_provenance(self._file, provenance)
        except OSError as exc:
            raise BagError(f"{self._file.path}: write failed: {exc.strerror or exc}") from exc

    def add_topic(self, spec: TopicSpec) -> int:
        """Register a topic; returns its id for :meth:`write`."""
        topic_id = len(self._topics)
        offered = self._shared.setdefault(("qos", spec.offered_qos), spec.offered_qos)
        if offered is not spec.offered_qos:
            spec = replace(spec, offered_qos=offered)
        self._topics.append(spec)
        self._topic_counts.append(0)
        self._sequence.append(0)
        self._register(self._file, topic_id, spec)
        return topic_id

    def _needs_split(self, log_time_ns: int) -> bool:
        state = self._file
        if state.count == 0:
            return False
        if self.options.max_file_size and state.raw.tell() >= self.options.max_file_size:
            return True
        if (
            self.options.max_file_duration_ns
            and log_time_ns - state.start_ns >= self.options.max_file_duration_ns
        ):
            return True
        return False

    def write(self, topic_id: int, log_time_ns: int, data: bytes) -> None:
        """Append one serialised message. ``publish_time`` is set to the log time."""
        if self._closed:
            raise BagError(f"bag {self.folder} is closed")
        if self._needs_split(log_time_ns):
            self._split()
        state = self._file
        self._sequence[topic_id] += 1
        try:
            state.mcap.add_message(
                channel_id=state.channels[topic_id],
                log_time=log_time_ns,
                data=data,
                publish_time=log_time_ns,
                sequence=self._sequence[topic_id] & 0xFFFFFFFF,
            )
        except OSError as exc:
            raise BagError(f"{state.path}: write failed: {exc.strerror or exc}") from exc
        if state.count == 0 or log_time_ns < state.start_ns:
            state.start_ns = log_time_ns
        if log_time_ns > state.end_ns:
            state.end_ns = log_time_ns
        state.count += 1
        self._topic_counts[topic_id] += 1

    def flush(self) -> None:
        """Close the open chunk, hand it to the kernel and (option ``fsync``) to the disk.

        Raises :class:`BagError` if free space has dropped under ``min_free_bytes``.
        """
        state = self._file
        try:
            state.mcap.flush()  # type: ignore[no-untyped-call]
            if self.options.fsync:
                state.raw.fsync()
            state.packed = pack_chunk_indexes(state.mcap, state.packed)
        except OSError as exc:
            raise BagError(f"{state.path}: write failed: {exc.strerror or exc}") from exc
        if self.options.min_free_bytes:
            free = shutil.disk_usage(self.folder).free
            if free < self.options.min_free_bytes // 2:
                raise BagError(
                    f"{state.path}: disk almost full ({free / MiB:.1f} MiB free), stopping"
                )

    def _custom_data(self, extra: Mapping[str, str]) -> dict[str, str]:
        data: dict[str, str] = {"vbi_ros.version": __version__}
        if self._provenance is not None:
            data["vbi_ros.time_source"] = self._provenance.time_source
            if self._provenance.scenario_name:
                data["vbi_ros.scenario"] = self._provenance.scenario_name
            data.update({f"vbi_ros.{k}": str(v) for k, v in self._provenance.extra.items()})
        data.update({str(k): str(v) for k, v in extra.items()})
        return data

    def _metadata(
        self, files: list[FileInformation], custom_data: Mapping[str, str]
    ) -> BagMetadata:
        with_msgs = [f for f in files if f.message_count]
        if with_msgs:
            start = min(f.starting_time_ns for f in with_msgs)
            end = max(f.starting_time_ns + f.duration_ns for f in with_msgs)
        else:
            start = end = 0
        topics = tuple(
            TopicInformation(
                TopicMetadata(
                    name=spec.name,
                    type=spec.type,
                    serialization_format=spec.serialization_format,
                    offered_qos_profiles=spec.offered_qos,
                    type_description_hash=spec.effective_hash,
                ),
                count,
            )
            for spec, count in zip(self._topics, self._topic_counts)
        )
        return BagMetadata(
            starting_time_ns=start,
            duration_ns=end - start,
            message_count=sum(f.message_count for f in files),
            topics=topics,
            files=tuple(files),
            custom_data=dict(custom_data),
        )

    def close(self, custom_data: Mapping[str, Any] | None = None) -> BagMetadata:
        """Finish the current file and write ``metadata.yaml``; returns the metadata."""
        if self._closed:
            raise BagError(f"bag {self.folder} is already closed")
        extra = self._custom_data({str(k): str(v) for k, v in (custom_data or {}).items()})
        try:
            self._close_file(self._file, extra)
        except OSError as exc:
            raise BagError(f"{self._file.path}: write failed: {exc.strerror or exc}") from exc
        finally:
            self._closed = True
        metadata = self._metadata(list(self._files), extra)
        write_metadata(self.folder, metadata)
        return metadata

    def abort(self) -> None:
        """Close the file descriptor without finishing (leaves a recoverable file)."""
        if not self._closed:
            self._closed = True
            self._file.raw.close()
