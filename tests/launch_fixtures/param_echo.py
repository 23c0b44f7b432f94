"""Declares parameters of every type, prints ``PARAM name=repr(value)`` and is done (exit 0)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from rclpy.context import Context
from rclpy.node import Node

from vbi_ros.nodes.standalone import run_standalone

DEFAULTS: dict[str, object] = {
    "text": "default",
    "number": 0.5,
    "count": 1,
    "flag": False,
    "names": ["a"],
    "values": [0.0],
    "numeric_text": "x",
    "nested.rate": 1.0,
    "exponent_text": "x",
    "digit_text": "x",
    "text_list": ["x"],
}


class ParamEcho(Node):
    def __init__(self, args: list[str] | None, context: Context | None) -> None:
        super().__init__("param_echo", cli_args=args, context=context)
        for name, default in DEFAULTS.items():
            value = self.declare_parameter(name, default).value
            print(f"PARAM {name}={value!r}", flush=True)
        print(f"NAME {self.get_fully_qualified_name()}", flush=True)

    def exit_status(self) -> int | None:
        return 0


def make_node(args: list[str] | None = None, context: Context | None = None) -> Node:
    return ParamEcho(args, context)


def main(args: Sequence[str] | None = None) -> int:
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
