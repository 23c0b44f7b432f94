"""The simulation result file (``.npz``, ``docs/npz_format.md``): writer and the one loader.

:func:`save_result` writes a :class:`~vbi_ros.core.simulate.SimulationResult`;
:func:`load_result` (or :func:`read_result`, which also returns the file's metadata) reads
it back, exactly, for every consumer (``vbi-ros plot``, ``vbi-ros rerun``, ...).

The loader checks the ``format`` key, the presence, dtype kind and shape of every
documented key against ``n_t``, ``n_nodes``, ``n_modes``, ``n_dof`` and ``n_wheels``, and
returns read-only float64 / bool arrays. Anything that is not a readable vbi_ros result
raises :class:`~vbi_ros.errors.OutputError` with a one-line message naming the file and
the offending key, e.g. ``OUT.npz: not a vbi_ros simulation result (missing key 'format')``.
``vbi_ros_version`` and ``scenario_yaml`` may be absent (read as ``""``); keys the format
does not define are ignored. The derived ``extremes_*`` scalars
(:mod:`vbi_ros.core.extremes`) are written for other tools; the loader only checks that
any present is a numeric scalar (they are recomputed from the arrays when needed).
"""

from __future__ import annotations

import tokenize
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vbi_ros import __version__
from vbi_ros.core.extremes import compute_extremes, extremes_arrays, extremes_keys
from vbi_ros.core.simulate import SimulationResult, VehicleResult
from vbi_ros.errors import OutputError
from vbi_ros.io.atomic import write_atomic

FORMAT = "vbi_ros.simulation/1"
"""Value of the ``format`` key; bump the number on incompatible changes."""


def result_arrays(result: SimulationResult, scenario_yaml: str = "") -> dict[str, np.ndarray]:
    """The arrays of the result file, by key."""
    out: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "vbi_ros_version": np.array(__version__),
        "scenario_yaml": np.array(scenario_yaml),
        "t": result.t,
        "dt": np.array(result.dt),
        "beam_length": np.array(result.beam_length),
        "beam_x": result.beam_x,
        "beam_supports_x": result.beam_supports_x,
        "beam_frequencies_hz": result.beam_frequencies_hz,
        "beam_mode_shapes": result.beam_mode_shapes,
        "beam_disp": result.beam_disp,
        "beam_rot": result.beam_rot,
        "beam_vel": result.beam_vel,
        "beam_acc": result.beam_acc,
        "beam_bm": result.beam_bm,
        "beam_shear": result.beam_shear,
        "beam_disp_static": result.beam_disp_static,
        "beam_bm_static": result.beam_bm_static,
        "n_vehicles": np.array(len(result.vehicles)),
    }
    for i, v in enumerate(result.vehicles):
        p = f"veh{i}_"
        out |= {
            p + "name": np.array(v.name),
            p + "model": np.array(v.preset),
            p + "dof_names": np.array(v.dof_names),
            p + "u": v.u, p + "v": v.v, p + "a": v.a,
            p + "frequencies_hz": v.frequencies_hz,
            p + "static_wheel_loads": v.static_wheel_loads,
            p + "axle_spacing": v.axle_spacing,
            p + "wheel_body": np.array(v.wheel_bodies, dtype=np.int64),
            p + "x": v.x, p + "speed": v.speed, p + "direction": np.array(v.direction),
            p + "wheel_x": v.wheel_x,
            p + "wheel_profile": v.wheel_profile,
            p + "wheel_on_beam": v.wheel_on_beam,
            p + "contact_force": v.contact_force,
            p + "wheel_airborne": (v.wheel_airborne if v.wheel_airborne is not None
                                   else np.zeros(v.contact_force.shape, dtype=bool)),
        }
    out |= extremes_arrays(compute_extremes(result))
    return out


def save_result(result: SimulationResult, path: Path, scenario_yaml: str = "") -> None:
    """Write ``result`` to ``path`` (.npz) atomically. Stored, not deflated: float64 response
    histories shrink by about 12 % under zlib, at the price of 0.3 s for E01 (four times
    its physics); reading is faster too."""
    arrays = result_arrays(result, scenario_yaml)

    def write(tmp: Path) -> None:
        with tmp.open("wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]

    write_atomic(path, write, suffix=".npz")


# -------------------------------------------------------------------------------- reading

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGIC = b"PK"
# A damaged .npy header fails in ast.literal_eval (SyntaxError, tokenize.TokenError).
_READ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error, SyntaxError,
                tokenize.TokenError)


@dataclass(frozen=True, eq=False)
class ResultFile:
    """A loaded, validated result file: the result and the metadata stored beside it."""

    path: Path
    result: SimulationResult
    scenario_yaml: str  #: the scenario text the run was made from ("" if absent)
    vbi_ros_version: str  #: package version that wrote the file ("" if absent)


def load_result(path: str | Path) -> SimulationResult:
    """Read and validate the result file ``path``; see :func:`read_result`."""
    return read_result(path).result


def read_result(path: str | Path) -> ResultFile:
    """Read and validate the result file ``path`` with its metadata.

    Raises :class:`OutputError` (one line, naming ``path``) when the file is missing, is
    not an ``.npz`` archive, has another ``format``, lacks a key, or a key has the wrong
    dtype or shape.
    """
    p = Path(path)
    if not p.exists():
        raise OutputError(f"{p}: no such file")
    if not p.is_file():
        raise OutputError(f"{p}: not a regular file")
    try:
        with p.open("rb") as fh:
            head = fh.read(len(_NPY_MAGIC))
    except OSError as exc:
        raise OutputError(f"{p}: cannot read ({exc.strerror or _one_line(exc)})") from None
    if head.startswith(_NPY_MAGIC):
        raise OutputError(
            f"{p}: not a vbi_ros simulation result (a single .npy array, not an .npz archive)")
    if not head.startswith(_ZIP_MAGIC):
        raise OutputError(
            f"{p}: not a NumPy .npz archive ({'empty file' if not head else 'no zip signature'})")
    try:
        npz = np.load(p, allow_pickle=False)
    except _READ_ERRORS as exc:
        raise OutputError(f"{p}: not a NumPy .npz archive ({_one_line(exc)})") from None
    if not isinstance(npz, np.lib.npyio.NpzFile):  # pragma: no cover - ruled out by the magic
        raise OutputError(f"{p}: not a NumPy .npz archive")
    with npz:
        return _Reader(p, npz).read()


class _Reader:
    """Typed, validated access to the keys of one open archive; one-line OutputErrors."""

    def __init__(self, path: Path, data: Mapping[str, Any]) -> None:
        self.path = path
        self.data = data
        self.keys = set(data.keys())

    def fail(self, why: str) -> OutputError:
        return OutputError(f"{self.path}: {why}")

    def read(self) -> ResultFile:
        fmt = self.text("format")
        if fmt != FORMAT:
            raise self.fail(f"unsupported format {fmt!r} (expected {FORMAT!r})")
        t = self.floats("t", (None,), "(n_t,)")
        n_t = t.shape[0]
        if n_t < 2:
            raise self.fail(f"key 't' has {n_t} sample(s), at least 2 are needed")
        if not np.all(np.diff(t) > 0):
            raise self.fail("key 't' must be strictly increasing")
        beam_x = self.floats("beam_x", (None,), "(n_nodes,)")
        n_nodes = beam_x.shape[0]
        if n_nodes < 2 or not np.all(np.diff(beam_x) > 0):
            raise self.fail("key 'beam_x' must hold at least 2 strictly increasing node positions")
        freqs = self.floats("beam_frequencies_hz", (None,), "(n_modes,)")
        n_modes = freqs.shape[0]

        def nodal(key: str) -> FloatArray:
            return self.floats(key, (n_t, n_nodes), "(n_t, n_nodes)")

        for key in extremes_keys():
            if key in self.keys:
                self.number(key)
        n_vehicles = self.integer("n_vehicles")
        if n_vehicles < 0:
            raise self.fail(f"key 'n_vehicles' = {n_vehicles}: must be a non-negative integer")
        result = SimulationResult(
            t=t,
            dt=self.number("dt"),
            beam_length=self.number("beam_length"),
            beam_x=beam_x,
            beam_supports_x=self.floats("beam_supports_x", (None,), "(n_supports,)"),
            beam_frequencies_hz=freqs,
            beam_mode_shapes=self.floats("beam_mode_shapes", (n_modes, n_nodes), "(n_modes, n_nodes)"),
            beam_disp=nodal("beam_disp"),
            beam_rot=nodal("beam_rot"),
            beam_vel=nodal("beam_vel"),
            beam_acc=nodal("beam_acc"),
            beam_bm=nodal("beam_bm"),
            beam_shear=nodal("beam_shear"),
            beam_disp_static=nodal("beam_disp_static"),
            beam_bm_static=nodal("beam_bm_static"),
            vehicles=tuple(self.vehicle(i, n_t) for i in range(n_vehicles)),
        )
        return ResultFile(
            path=self.path,
            result=result,
            scenario_yaml=self.text("scenario_yaml", default=""),
            vbi_ros_version=self.text("vbi_ros_version", default=""),
        )

    def vehicle(self, i: int, n_t: int) -> VehicleResult:
        pre = f"veh{i}_"
        dof_names = self.strings(pre + "dof_names")
        n_dof = len(dof_names)
        spacing = self.floats(pre + "axle_spacing", (None,), "(n_wheels,)")
        n_w = spacing.shape[0]
        if n_w == 0:
            raise self.fail(f"key {pre + 'axle_spacing'!r} is empty (a vehicle needs a wheel)")
        dofs, wheels = (n_t, n_dof), (n_t, n_w)
        direction = self.integer(pre + "direction")
        if direction not in (1, -1):
            raise self.fail(f"key {pre + 'direction'!r} = {direction}: must be +1 or -1")
        return VehicleResult(
            name=self.text(pre + "name"),
            preset=self.text(pre + "model"),
            dof_names=dof_names,
            u=self.floats(pre + "u", dofs, "(n_t, n_dof)"),
            v=self.floats(pre + "v", dofs, "(n_t, n_dof)"),
            a=self.floats(pre + "a", dofs, "(n_t, n_dof)"),
            frequencies_hz=self.floats(pre + "frequencies_hz", (n_dof,), "(n_dof,)"),
            static_wheel_loads=self.floats(pre + "static_wheel_loads", (n_w,), "(n_wheels,)"),
            axle_spacing=spacing,
            wheel_bodies=self.wheel_bodies(pre + "wheel_body", n_w),
            x=self.floats(pre + "x", (n_t,), "(n_t,)"),
            speed=self.floats(pre + "speed", (n_t,), "(n_t,)"),
            direction=direction,
            wheel_x=self.floats(pre + "wheel_x", wheels, "(n_t, n_wheels)"),
            wheel_profile=self.floats(pre + "wheel_profile", wheels, "(n_t, n_wheels)"),
            wheel_on_beam=self.bools(pre + "wheel_on_beam", wheels, "(n_t, n_wheels)"),
            contact_force=self.floats(pre + "contact_force", wheels, "(n_t, n_wheels)"),
            wheel_airborne=(self.bools(pre + "wheel_airborne", wheels, "(n_t, n_wheels)")
                            if pre + "wheel_airborne" in self.keys else None),  # absent before issue 15
        )

    # -- typed accessors ------------------------------------------------------------------

    def raw(self, key: str) -> npt.NDArray[Any]:
        if key not in self.keys:
            raise self.fail(f"not a vbi_ros simulation result (missing key {key!r})")
        try:
            return np.asarray(self.data[key])
        except _READ_ERRORS as exc:
            raise self.fail(f"cannot read key {key!r} ({_one_line(exc)})") from None

    def text(self, key: str, default: str | None = None) -> str:
        if default is not None and key not in self.keys:
            return default
        value = self.raw(key)
        if value.shape != () or value.dtype.kind not in "US":
            raise self.fail(f"key {key!r} must be a string scalar, got {_describe(value)}")
        item = value.item()
        return item.decode() if isinstance(item, bytes) else str(item)

    def strings(self, key: str) -> tuple[str, ...]:
        value = self.raw(key)
        # an empty tuple is written as an empty float array, so any empty 1-D array is fine
        if value.ndim != 1 or (value.size and value.dtype.kind not in "US"):
            raise self.fail(f"key {key!r} must be a 1-D string array, got {_describe(value)}")
        return tuple(v.decode() if isinstance(v, bytes) else str(v) for v in value.tolist())

    def number(self, key: str) -> float:
        value = self.raw(key)
        if value.shape != () or value.dtype.kind not in "iuf":
            raise self.fail(f"key {key!r} must be a numeric scalar, got {_describe(value)}")
        return float(value)

    def integer(self, key: str) -> int:
        value = self.raw(key)
        if value.shape != () or value.dtype.kind not in "iu":
            raise self.fail(f"key {key!r} must be an integer scalar, got {_describe(value)}")
        return int(value)

    def floats(self, key: str, shape: tuple[int | None, ...], names: str) -> FloatArray:
        value = self.raw(key)
        if value.dtype.kind not in "iuf":
            raise self.fail(f"key {key!r} must be numeric, got {_describe(value)}")
        self.check_shape(key, value, shape, names)
        return _frozen(np.asarray(value, dtype=np.float64))

    def bools(self, key: str, shape: tuple[int | None, ...], names: str) -> BoolArray:
        value = self.raw(key)
        if value.dtype.kind not in "biu":
            raise self.fail(f"key {key!r} must be boolean, got {_describe(value)}")
        self.check_shape(key, value, shape, names)
        return _frozen(np.asarray(value != 0 if value.dtype.kind != "b" else value, dtype=np.bool_))

    def wheel_bodies(self, key: str, n_w: int) -> tuple[int, ...]:
        value = self.raw(key)
        if value.dtype.kind not in "iu" or value.shape != (n_w,) or (n_w and value.min() < -1):
            raise self.fail(f"key {key!r} must be (n_wheels,) = ({n_w},) integers >= -1, "
                            f"got {_describe(value)}")
        return tuple(int(b) for b in value.tolist())

    def check_shape(
        self, key: str, value: npt.NDArray[Any], shape: tuple[int | None, ...], names: str
    ) -> None:
        ok = value.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(value.shape, shape)
        )
        if not ok:
            expected = ", ".join("?" if s is None else str(s) for s in shape)
            if len(shape) == 1:
                expected += ","
            raise self.fail(f"key {key!r} has shape {value.shape}, expected {names} = ({expected})")


def _frozen(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.setflags(write=False)
    return a


def _describe(value: npt.NDArray[Any]) -> str:
    return f"{value.dtype} array of shape {value.shape}"


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
