"""Import contracts: ROS is the outer ring (issue 17).

Each package is imported with every one of its modules in a fresh interpreter, and the
modules it pulled in are checked: the engine (core) loads neither rclpy nor the bag and
viewer libraries; the format, physics and study packages load no rclpy; node modules do not
import the launcher's single-process runner (the import cycle nodes -> launch -> nodes).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SNIPPET = """
import importlib, json, pkgutil, sys
import {package} as pkg
skip = set({skip!r})
for info in pkgutil.walk_packages(pkg.__path__, "{package}."):
    if info.name not in skip:
        importlib.import_module(info.name)
print(json.dumps(sorted(sys.modules)))
"""

# The fast path's optional parts: the compiled library (absent when no C compiler) and the
# numba fallback kernel, imported only when the library is missing.
CORE_OPTIONAL = ["vbi_ros.core._kernel_c", "vbi_ros.core._kernel_numba"]


def loaded(package: str, skip: list[str] | None = None) -> set[str]:
    code = SNIPPET.format(package=package, skip=skip or [])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def roots(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_core_loads_no_ros_bag_or_viewer_library() -> None:
    found = roots(loaded("vbi_ros.core", CORE_OPTIONAL)) & {"rclpy", "rerun", "mcap", "numba", "vbi_ros.nodes"}
    assert found == set()


@pytest.mark.slow
@pytest.mark.parametrize("package", ["vbi_ros.scenario", "vbi_ros.sensors", "vbi_ros.live", "vbi_ros.traffic",
                                     "vbi_ros.sweep", "vbi_ros.bag", "vbi_ros.scoring", "vbi_ros.io",
                                     "vbi_ros.algorithms", "vbi_ros.campaign"])
def test_package_loads_no_rclpy(package: str) -> None:
    modules = loaded(package)
    assert "rclpy" not in roots(modules)
    assert not {m for m in modules if m.startswith("vbi_ros.nodes")}


@pytest.mark.slow
@pytest.mark.parametrize("node", ["bridge_solver", "traffic", "algorithm_runner", "rerun_bridge"])
def test_node_modules_do_not_import_the_single_process_runner(node: str) -> None:
    code = (f"import sys, json; import vbi_ros.nodes.{node}\n"
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('vbi_ros.launch'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    launch_modules = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert "vbi_ros.launch.single_process" not in launch_modules and "vbi_ros.launch.supervisor" not in launch_modules


@pytest.mark.slow
def test_plot_data_reduction_loads_no_matplotlib() -> None:
    # vbi_ros.plots.reduce is the figures' arithmetic: usable and testable without matplotlib
    code = "import sys, json; import vbi_ros.plots.reduce\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    modules = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert "matplotlib" not in roots(modules)
    assert not {m for m in modules if m.startswith("vbi_ros.plots.") and m != "vbi_ros.plots.reduce"}
