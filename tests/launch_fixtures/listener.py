"""Prints every ``chatter`` message; runs until stopped (or done after ``expect`` > 0)."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String

from vbi_ros.nodes.standalone import run_standalone


class Listener(Node):
    def __init__(self, args: list[str] | None, context: Context | None) -> None:
        super().__init__("listener", cli_args=args, context=context)
        self.expect = int(self.declare_parameter("expect", 0).value)
        self.heard = 0
        self.create_subscription(String, "chatter", self._on_message, 10)
        print(f"{self.get_name()} pid={os.getpid()}", flush=True)

    def _on_message(self, msg: String) -> None:
        self.heard += 1
        print(f"heard {msg.data}", flush=True)

    def exit_status(self) -> int | None:
        return 0 if 0 < self.expect <= self.heard else None

    def finish(self) -> int:
        print(f"listener finished after {self.heard} messages", flush=True)
        return 0


def make_node(args: list[str] | None = None, context: Context | None = None) -> Node:
    return Listener(args, context)


def main(args: Sequence[str] | None = None) -> int:
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
