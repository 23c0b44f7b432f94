#!/usr/bin/env bash
# Install everything vbi_ros needs into ./.venv: the pinned Python dependencies
# (ROS 2 Jazzy rclpy and common_interfaces from their PyPI wheels included) and the
# package itself in editable mode, which also compiles the fast path's C kernel
# (vbi_ros/core/_kernel.c -> vbi_ros/core/_kernel_c.so; needs a C compiler such as gcc).
# Safe to run again (the kernel is rebuilt when its source has changed).
set -euo pipefail
cd "$(dirname "$0")"
PYTHON=${PYTHON:-python3}
"$PYTHON" - <<'PY'
import sys
if sys.version_info < (3, 11):
    sys.exit(f"vbi_ros needs Python >= 3.11, found {sys.version.split()[0]}")
PY
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -r requirements.lock
.venv/bin/python -m pip install --quiet --no-deps -e .
# With the C kernel nothing is compiled at use time. Without it (no C compiler), the numba
# fallback would compile on the first run (~30 s): do it now, so that its cache is warm.
if ! .venv/bin/python -c "import sys; from vbi_ros.core import kernel; sys.exit(kernel.backend() != 'c')"; then
    echo "warning: the C kernel of the fast path was not built (is a C compiler installed?);" >&2
    echo "         compiling the numba fallback kernel instead (about 30 s)" >&2
    warm_out=$(mktemp -d)
    .venv/bin/vbi-ros simulate scenarios/e01_example.yaml -o "$warm_out/warm.npz" >/dev/null
    rm -rf "$warm_out"
fi
# Byte-compile the package: where PYTHONDONTWRITEBYTECODE is set, every run would otherwise
# compile its ~150 modules again (about 0.4 s). A .pyc older than its source is ignored.
.venv/bin/python -m compileall -q -j 0 vbi_ros >/dev/null
# Rerun's CLI sends usage analytics unless told not to.
CI=1 .venv/bin/rerun analytics disable >/dev/null 2>&1 || true
echo "vbi_ros installed in $(pwd)/.venv (run: .venv/bin/vbi-ros --help)"
