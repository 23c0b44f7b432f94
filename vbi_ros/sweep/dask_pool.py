"""Run independent tasks on an existing Dask distributed scheduler, a bounded number in flight.

Shared by ``vbi-ros sweep`` (one task per run) and ``vbi-ros campaign`` (one per segment): the
payload (the sweep or campaign) is scattered once to every worker, each task is
``task(payload, index)``, results reach ``sink`` as they complete (in completion order), and at
most ``IN_FLIGHT_PER_WORKER`` tasks per worker thread are queued, so a long study never holds
every future at once. Dask is imported only here, when ``--scheduler`` is given.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from vbi_ros.errors import VbiError

IN_FLIGHT_PER_WORKER = 4
"""Tasks queued per Dask worker thread."""

R = TypeVar("R")


def run_on_dask(payload: Any, task: Callable[[Any, int], R], todo: Iterable[int], address: str,
                sink: Callable[[R], None], *, key_prefix: str, error: type[VbiError]) -> int:
    """Run ``task(payload, i)`` for every ``i`` of ``todo`` on the scheduler at ``address``;
    returns its worker thread count. ``error`` is the exception class of the caller's one-line
    messages (no Dask installed, no scheduler there)."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise error("--scheduler needs Dask: pip install 'dask[distributed]'") from None
    try:
        client = Client(address, set_as_default=False, timeout="20s")  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise error(f"--scheduler {address}: cannot connect ({exc})") from None
    with client:
        nthreads = sum(client.nthreads().values()) or 1  # type: ignore[no-untyped-call]
        remote = client.scatter(payload, broadcast=True)  # type: ignore[no-untyped-call]
        it = iter(todo)
        window = max(8, nthreads * IN_FLIGHT_PER_WORKER)

        def submit(i: int) -> Any:
            return client.submit(task, remote, i, pure=False, key=f"{key_prefix}-{i}-{time.time_ns()}")

        first = []
        for i in it:
            first.append(submit(i))
            if len(first) >= window:
                break
        queue = as_completed(first, loop=client.loop)  # type: ignore[no-untyped-call]
        try:
            for fut in queue:
                outcome = fut.result()
                fut.release()
                sink(outcome)
                nxt = next(it, None)
                if nxt is not None:
                    queue.add(submit(nxt))  # type: ignore[no-untyped-call]
        except BaseException:
            client.cancel(list(queue.futures))  # type: ignore[no-untyped-call]
            raise
    return nthreads
