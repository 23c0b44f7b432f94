"""The recorder's writer thread, without ROS: from the hand-off buffer into the bag.

The ROS callbacks put three kinds of item into a :class:`~vbi_ros.bag.buffer.BoundedBuffer`,
in order: a :class:`~vbi_ros.bag.writer.TopicSpec` when a topic is first subscribed (its bag
topic id is its rank among the specs: 0, 1, ...), a :class:`~vbi_ros.bag.writer.Provenance`
when the time source is decided, and ``(topic id, log time [ns], bytes)`` per message.
:meth:`WriterLoop.run` takes them in batches and writes them, closes the open chunk
(:meth:`BagWriter.flush <vbi_ros.bag.writer.BagWriter.flush>`) at most every
``flush_period_s`` s of ``clock`` time while something new was written, and returns once the
buffer is closed and empty.

A writer failure stops the recording rather than hanging it: the error is kept in
:attr:`WriterLoop.error` (any exception becomes a :class:`BagError`), the buffer is closed (the
callbacks' further puts are dropped and counted) and :attr:`WriterLoop.failed` is set.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol

from vbi_ros.bag.buffer import BoundedBuffer
from vbi_ros.bag.errors import BagError
from vbi_ros.bag.writer import Provenance, TopicSpec

Item = tuple[int, int, bytes] | TopicSpec | Provenance
"""What the recorder hands to the writer thread (see the module docstring)."""

TAKE_TIMEOUT_S = 0.1
"""Longest wait for the buffer's next batch [s]: how often the flush period is checked."""


class BagSink(Protocol):
    """What the loop needs of :class:`~vbi_ros.bag.writer.BagWriter`."""

    def write(self, topic_id: int, log_time_ns: int, data: bytes) -> None: ...

    def add_topic(self, spec: TopicSpec) -> int: ...

    def set_provenance(self, provenance: Provenance) -> None: ...

    def flush(self) -> None: ...


class WriterLoop:
    """See the module docstring; ``clock`` is monotonic s (replaced by a fake one in tests)."""

    def __init__(self, buffer: BoundedBuffer[Item], writer: BagSink, flush_period_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.buffer = buffer
        self.writer = writer
        self.flush_period_s = flush_period_s
        self.clock = clock
        self.written = 0
        """Messages written so far (read by other threads for diagnostics)."""
        self.error: BagError | None = None
        self.failed = threading.Event()

    def run(self) -> None:
        """Write until the buffer is closed and drained, or the writer fails."""
        try:
            self._loop()
        except BagError as exc:
            self._fail(exc)
        except Exception as exc:  # noqa: BLE001 - report any writer failure, never hang
            self._fail(BagError(f"bag writer failed: {type(exc).__name__}: {exc}"))

    def _fail(self, error: BagError) -> None:
        self.error = error
        self.buffer.close()
        self.failed.set()

    def _loop(self) -> None:
        writer = self.writer
        ids: dict[int, int] = {}  # the recorder's topic id -> the writer's
        last_flush = self.clock()
        dirty = False
        while True:
            items = self.buffer.take_all(timeout=TAKE_TIMEOUT_S)
            for item in items:
                if isinstance(item, tuple):
                    tid, stamp, data = item
                    writer.write(ids[tid], stamp, data)
                    self.written += 1
                    dirty = True
                elif isinstance(item, TopicSpec):
                    ids[len(ids)] = writer.add_topic(item)
                else:
                    writer.set_provenance(item)
            now = self.clock()
            if dirty and now - last_flush >= self.flush_period_s:
                writer.flush()
                last_flush, dirty = now, False
            if not items and self.buffer.closed:
                break
