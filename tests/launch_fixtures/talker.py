"""Publishes ``hello N`` on ``chatter`` every ``period`` s; done (exit 0) after ``count``."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String

from vbi_ros.nodes.standalone import run_standalone


class Talker(Node):
    def __init__(self, args: list[str] | None, context: Context | None) -> None:
        super().__init__("talker", cli_args=args, context=context)
        self.count = int(self.declare_parameter("count", 5).value)
        period = float(self.declare_parameter("period", 0.1).value)
        self.sent = 0
        self.pub = self.create_publisher(String, "chatter", 10)
        self.create_timer(period, self._tick)
        print(f"{self.get_name()} pid={os.getpid()}", flush=True)

    def _tick(self) -> None:
        if self.sent >= self.count:
            return
        self.sent += 1
        self.pub.publish(String(data=f"hello {self.sent}"))
        print(f"sent {self.sent}", flush=True)

    def exit_status(self) -> int | None:
        return 0 if self.sent >= self.count else None


def make_node(args: list[str] | None = None, context: Context | None = None) -> Node:
    return Talker(args, context)


def main(args: Sequence[str] | None = None) -> int:
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
