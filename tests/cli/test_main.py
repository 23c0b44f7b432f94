"""The ``vbi-ros`` entry point: a run loads only its own command; help lists every command."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from vbi_ros.cli.main import build_parser, command_modules


def _commands(parser: argparse.ArgumentParser) -> list[str]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(sub.choices)


def test_each_command_module_registers_the_command_named_after_it() -> None:
    names = command_modules()
    assert "cmd_simulate" in names and len(names) >= 10
    for module in names:
        # the lazy path finds a command's module from its name: the two must agree
        assert _commands(build_parser(module)) == [module.removeprefix("cmd_").replace("_", "-")]
    assert _commands(build_parser()) == sorted(m.removeprefix("cmd_").replace("_", "-") for m in names)


def test_a_run_imports_no_other_command_and_help_lists_them_all(tmp_path) -> None:  # type: ignore[no-untyped-def]
    code = (
        "import sys\n"
        "from vbi_ros.cli.main import main\n"
        "try:\n    main(['verify', '--help'])\n"
        "except SystemExit:\n    pass\n"
        "print(sorted(m for m in sys.modules if m.startswith('vbi_ros.cli.cmd_')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip().splitlines()[-1] == "['vbi_ros.cli.cmd_verify']"
    top = subprocess.run([sys.executable, "-m", "vbi_ros.cli.main", "--help"], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    for module in command_modules():
        assert module.removeprefix("cmd_").replace("_", "-") in top


@pytest.mark.parametrize(("argv", "says"), [(["simulat"], "'simulate'"), (["cmd_simulate"], "'simulate'"),
                                            (["simulate", "e01.yaml", "--bogus"], "--bogus")])
def test_an_unknown_command_or_option_is_refused_in_one_line(argv: list[str], says: str) -> None:
    out = subprocess.run([sys.executable, "-m", "vbi_ros.cli.main", *argv], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    line = out.stderr.strip().splitlines()[-1]
    assert line.startswith("vbi-ros: error:") and says in line, line
