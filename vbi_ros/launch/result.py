"""How a launch ended, and the launcher's exit status.

======  ==========================================================================================
status  meaning
======  ==========================================================================================
0       the primary node exited 0 (with no primary: every node exited 0), and every other node
        stopped cleanly when asked (exit 0, or terminated by the SIGINT the launcher sent)
1       a node failed: it exited non-zero (or was killed by a signal) on its own, or it did not
        stop cleanly during shutdown (non-zero exit, or needed SIGTERM/SIGKILL) after the primary
        succeeded; the one-line message names the node and its exit code
2       configuration error before anything started (``vbi-ros`` reports a VbiError)
124     the launcher's wall-time limit (``--timeout``) was reached
128+N   the launcher was stopped by signal N: 130 SIGINT (Ctrl-C), 143 SIGTERM, 129 SIGHUP
======  ==========================================================================================
"""

from __future__ import annotations

import signal
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum, IntEnum


class ExitStatus(IntEnum):
    """Fixed exit statuses (signals add 128 + signal number, see :func:`signal_status`)."""

    OK = 0
    NODE_FAILED = 1
    CONFIG_ERROR = 2
    TIMEOUT = 124


class StopReason(Enum):
    """Why the launch ended."""

    PRIMARY_DONE = "primary_done"    #: the primary node exited 0
    ALL_DONE = "all_done"            #: no primary, and every node exited
    NODE_FAILED = "node_failed"      #: a node exited non-zero / was killed / failed to start
    INTERRUPTED = "interrupted"      #: SIGINT/SIGTERM/SIGHUP to the launcher
    TIMEOUT = "timeout"              #: the wall-time limit was reached


def signal_status(signal_name: str) -> int:
    """128 + the signal's number (130 for SIGINT)."""
    try:
        return 128 + int(signal.Signals[signal_name])
    except KeyError:
        return 128 + int(signal.SIGINT)


def describe_exit(code: int) -> str:
    """``exit code 3``, ``killed by SIGSEGV`` or ``exit code 143 (stopped by SIGTERM)`` for a
    ``Popen.returncode`` (128 + N is how a node reports that signal N cut its run short)."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    if 128 < code < 128 + 65:
        try:
            return f"exit code {code} (stopped by {signal.Signals(code - 128).name})"
        except ValueError:
            pass
    return f"exit code {code}"


@dataclass(frozen=True)
class LaunchResult:
    """The outcome of a launch: exit status, reason, one-line message, each node's exit code.

    ``exit_codes`` maps node name to its final code (``Popen.returncode`` convention: negative
    for a signal; None if it never started).
    """

    status: int
    reason: StopReason
    message: str
    exit_codes: Mapping[str, int | None] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the launch succeeded (status 0)."""
        return self.status == ExitStatus.OK
