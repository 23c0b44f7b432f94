"""Entry point of the ``vbi-ros`` command.

Each sub-command lives in its own module ``vbi_ros/cli/cmd_<name>.py`` that defines
``register(subparsers)`` and registers the command ``<name>`` (``_`` read as ``-``); modules
are discovered at start-up, so adding a command never touches this file. A run imports only
the module of its command, and handlers import their heavy dependencies lazily, to keep
start-up and ``--help`` fast.

Every :class:`vbi_ros.errors.VbiError` becomes one line on stderr and exit status 2; no
traceback is shown unless ``VBI_ROS_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

# One BLAS thread unless the user says otherwise, before anything loads numpy: the engine's
# dense systems are small (threads only add contention; on a busy 2-core machine an 80-DOF
# eigensolve took ten times longer with two), and the launcher's nodes inherit it.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
# The scenario models are the package's own: no pydantic plugin has business with them, and
# looking for plugins is an entry-point scan of every installed distribution at the first
# model build (a few ms; a whole `simulate` of E01 is ~0.5 s). Nodes and workers inherit it.
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

from vbi_ros import __version__  # noqa: E402
from vbi_ros.errors import VbiError  # noqa: E402


def command_modules() -> list[str]:
    """Names of the sub-command modules (``cmd_<name>``), sorted."""
    package = importlib.import_module("vbi_ros.cli")
    return sorted(info.name for info in pkgutil.iter_modules(package.__path__)
                  if info.name.startswith("cmd_"))


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the argument parser with every discovered sub-command, or with just the module
    ``only`` (``cmd_<name>``): a run needs only its own command, and importing and building all
    of them is ~30 ms of a ~0.5 s ``simulate``."""
    parser = argparse.ArgumentParser(
        prog="vbi-ros",
        description="Vehicle-bridge interaction simulation and ROS 2 virtual sensors.",
    )
    parser.add_argument("--version", action="version", version=f"vbi-ros {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in [only] if only else command_modules():
        module = importlib.import_module(f"vbi_ros.cli.{name}")
        module.register(subparsers)
    return parser


def _command_module(argv: Sequence[str]) -> str | None:
    """The module of the command ``argv`` names first (``run-algorithm`` is
    ``cmd_run_algorithm``), if it names one before any option; None otherwise (``--help``, a
    typo): then the full parser lists or refuses every command."""
    if not argv or argv[0].startswith("-"):
        return None
    name = "cmd_" + argv[0].replace("-", "_")
    return name if name in command_modules() else None


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``vbi-ros`` and return its exit status."""
    words = list(sys.argv[1:] if argv is None else argv)
    only = _command_module(words)
    args = build_parser(only).parse_args(words)
    try:
        status = args.func(args)
    except VbiError as exc:
        if os.environ.get("VBI_ROS_DEBUG") == "1":
            raise
        print(f"vbi-ros {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vbi-ros {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`vbi-ros info BAG | head`): stop quietly, as a
        # shell tool does, and keep Python from a second error when it flushes stdout at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
