"""Fails with exit status 3 after ``delay`` s (1 s by default)."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

from rclpy.context import Context
from rclpy.node import Node

from vbi_ros.nodes.standalone import run_standalone


class Crasher(Node):
    def __init__(self, args: list[str] | None, context: Context | None) -> None:
        super().__init__("crasher", cli_args=args, context=context)
        self.delay = float(self.declare_parameter("delay", 1.0).value)
        self.started = time.monotonic()
        print("crasher up", flush=True)

    def exit_status(self) -> int | None:
        if time.monotonic() - self.started >= self.delay:
            print("crasher failing with 3", file=sys.stderr, flush=True)
            return 3
        return None


def make_node(args: list[str] | None = None, context: Context | None = None) -> Node:
    return Crasher(args, context)


def main(args: Sequence[str] | None = None) -> int:
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
