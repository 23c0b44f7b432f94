"""rerun_bridge node: streams the vbi_ros topics into Rerun while the simulation runs.

Subscribes to the catalogue's topics (bridge accelerometers, strain, displacement, the
ground-truth deflected shape and markers, the vehicle list) and, for every vehicle announced on
``/ground_truth/vehicle_list``, to its ground-truth state, IMU and axle accelerometers. Each
received message is logged as one column batch on the ``sim_time`` timeline (message stamps),
with the entity paths and blueprint of ``vbi-ros rerun`` (``docs/rerun.md``): the elevation view
(deflected beam, sensor markers, vehicle boxes/wheels/contact-force arrows) on top, the sensor
plots below. Callbacks only decode and forward small arrays; nothing heavy runs in them.

Parameters:
  mode (string: spawn | serve | file, default spawn) ·
  output (string, .rrd path; file mode, and the fallback file of spawn) ·
  scale (double >= 0, vertical exaggeration; 0 = the catalogue's markers ``deflection_scale``) ·
  sensors (string, catalogue YAML; '' = msgs_config) ·
  bind (string, default 127.0.0.1: address the spawned viewer / the serve-mode servers listen on) ·
  grpc_port (int, default 9876) · web_port (int, default 9090; serve mode) ·
  server_memory_limit (string, default 1GiB; serve mode).

Modes:

* ``spawn``: start a native viewer (``rerun --bind 127.0.0.1 --port grpc_port``) and stream to
  it. Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``), or when the viewer cannot be
  started or exits at once, the node writes ``output`` (default
  ``./rerun_bridge_<time>.rrd``) instead and logs a warning saying so. The viewer outlives the
  node.
* ``serve``: start ``rerun --serve-web --bind 127.0.0.1`` (gRPC proxy on ``grpc_port``, web
  viewer on ``web_port``) and stream to it; the URL is logged. rerun-sdk 0.41's
  ``rr.serve_grpc`` has no bind/address argument (it listens on 0.0.0.0), so the node uses the
  CLI, which has ``--bind``. The server is stopped when the node finishes.
* ``file``: write ``output`` (.rrd), flushed and closed in ``finish``.

Viewer processes started here get ``CI=1`` unless ``CI`` is set, which keeps Rerun's analytics
off.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import vbi_ros.nodes  # noqa: F401  (loopback DDS discovery by default)

# isort: split
import numpy as np
import rerun as rr
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from vbi_ros.errors import ParameterError, VbiError
from vbi_ros.nodes.polling import take_all
from vbi_ros.nodes.qos import profile
from vbi_ros.nodes.ros_support import declare_clock_epoch, declare_float, declare_int, declare_str, wall_timer
from vbi_ros.nodes.simclock import poll_sim_time
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.sensors.catalogue import load_catalogue
from vbi_ros.sensors.vehicle_streams import is_shared, message_vehicle, shared_topics, template_regex
from vbi_ros.simtime import stamp_to_t
from vbi_ros.viz import rerun_log, ros_decode, scene
from vbi_ros.viz.blueprint import build_blueprint, vehicles_in_view
from vbi_ros.viz.ros_decode import IMU_TYPE, TopicLayout, VehicleInfo
from vbi_ros.viz.scene import BeamResponse, SensorPoint, VehicleResponse

NODE_NAME = "rerun_bridge"
APPLICATION_ID = "vbi_ros"
MODES = ("spawn", "serve", "file")
MAX_UNLISTED = 500
"""Messages held for a vehicle not yet in the vehicle list, at most (2.5 s of its 200 Hz IMU)."""
MAX_UNLISTED_VEHICLES = 16
"""Vehicles not yet listed whose messages are held, at most."""
GRAPH_PERIOD_S = 0.25
"""Wall seconds between looks at the ROS graph for new vehicles' topics."""
#: A vehicle whose state has not been updated for this long [s of sim time] is cleared.
STALE_AFTER_S = 1.0
#: Per-vehicle plots (the live stream has no DOF responses).
VEHICLE_VIEWS: tuple[tuple[str, str], ...] = (
    ("axle_acceleration", "axle acc. [m/s², incl. g]"),
    ("imu", "IMU [m/s², rad/s]"),
    ("kinematics", "x [m], speed [m/s]"),
)
_UNITS = {"acceleration": "m/s², incl. g", "strain": "m/m", "displacement": "m"}


def _rerun_executable() -> list[str]:
    """The Rerun CLI binary (the ``rerun_cli`` package's), else ``rerun`` next to Python."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).resolve().parent / "rerun"
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    except ImportError:
        pass
    return [str(Path(sys.executable).with_name("rerun"))]


def _viewer_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("CI", "1")  # Rerun analytics off
    return env


class _Vehicle:
    """A vehicle being streamed."""

    def __init__(self, info: VehicleInfo, key: str, color: tuple[int, int, int]) -> None:
        self.info = info
        self.key = key
        self.color = color
        self.styled: set[str] = set()
        self.geometry_logged = False
        self.last_t = -np.inf
        self.cleared = False


class RerunBridge(Node):
    """The rerun_bridge ROS 2 node (see the module docstring)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        poll_sim_time(self)
        self._log: Any = self.get_logger()  # type: ignore[no-untyped-call]
        self.mode = declare_str(self, "mode", "spawn", "spawn | serve | file")
        output = declare_str(self, "output", "", ".rrd file (file mode; fallback of spawn)")
        scale = declare_float(self, "scale", 0.0, "vertical exaggeration (0 = catalogue deflection_scale)")
        sensors = declare_str(self, "sensors", "", "topic/sensor catalogue YAML ('' = msgs_config)")
        self.bind = declare_str(self, "bind", "127.0.0.1", "address the viewer / servers listen on")
        self.grpc_port = declare_int(self, "grpc_port", 9876, "gRPC port of the viewer / proxy", minimum=1)
        self.web_port = declare_int(self, "web_port", 9090, "web viewer port (serve mode)", minimum=0)
        self.memory_limit = declare_str(self, "server_memory_limit", "1GiB", "gRPC server memory limit")
        self.epoch_ns = declare_clock_epoch(self)
        if self.mode not in MODES:
            raise ParameterError(f"parameter mode = {self.mode!r}: one of {', '.join(MODES)}")
        if output and not output.lower().endswith(".rrd"):
            raise ParameterError(f"parameter output = {output!r}: must end in .rrd")
        if self.grpc_port > 65535 or self.web_port > 65535:
            raise ParameterError("parameters grpc_port/web_port: must be <= 65535")
        catalogue = load_catalogue(sensors or None)
        self.layout = TopicLayout(catalogue)
        self._shared_topics = shared_topics(catalogue)
        self._vehicle_subs: set[str] = set()  # vehicle topics subscribed to
        self._unlisted: dict[str, list[tuple[Callable[[_Vehicle, Any], None], Any]]] = {}
        self._vehicle_patterns = [template_regex(t) for t in (catalogue.ground_truth.vehicle_state.topic,
                                                              catalogue.vehicles.axle_accelerometers.topic,
                                                              catalogue.vehicles.imu.topic) if not is_shared(t)]
        self.scale = scale if scale > 0 else float(catalogue.ground_truth.markers.deflection_scale)
        self.output = Path(output).expanduser() if output else None
        self.rec = rr.RecordingStream(APPLICATION_ID)
        self._viewer: subprocess.Popen[bytes] | None = None
        self.sink = ""  #: where the stream goes (for logs and tests)

        self._vehicles: dict[str, _Vehicle] = {}
        self._styled: set[str] = set()
        self._group_count: dict[str, int] = {}
        self._node_x: np.ndarray | None = None
        self._beam: BeamResponse | None = None  #: geometry with the latest shape as its one row
        self._sensors: tuple[SensorPoint, ...] = ()
        self._pending: deque[JointTrajectory] = deque(maxlen=200)
        self._shape_styled = False
        self._force_scale: float | None = None
        self._messages = 0

        self._open_sink(self._blueprint())
        qos = profile("sensor_stream")
        for topic, type_name, group, sid in self.layout.bridge_topics():
            if type_name == IMU_TYPE:
                self.create_subscription(Imu, topic, self._imu_callback(group, sid or "imu"), qos)
            else:
                self.create_subscription(JointTrajectory, topic, self._channels_callback(group), qos)
        gt = catalogue.ground_truth
        self.create_subscription(JointTrajectory, gt.bridge_shape.topic, self._on_shape, profile(gt.bridge_shape.qos))
        self._markers_sub = self.create_subscription(MarkerArray, gt.markers.topic, self._on_markers,
                                                     profile(gt.markers.qos))
        self.create_subscription(String, gt.vehicles_list.topic, self._on_vehicle, profile(gt.vehicles_list.qos))
        self._follow("")  # the shared vehicle topics: matched before t = 0, like the bridge's
        # A vehicle's own topics appear when it is queued, before it joins: followed from the
        # graph, so that its first samples (held until its followers subscribe) are not missed.
        if self._vehicle_patterns:
            wall_timer(self, GRAPH_PERIOD_S, self._discover)
        # Logged from the executor (a one-shot wall timer), so the line also says the node spins.
        self._announce = wall_timer(self, 0.001, self._announce_streaming)

    def _announce_streaming(self) -> None:
        self._announce.cancel()
        self._log.info(f"streaming to Rerun: {self.sink} (vertical scale ×{self.scale:g})")

    # ------------------------------------------------------------------ sinks
    def _open_sink(self, blueprint: Any) -> None:
        if self.mode == "file":
            path = self.output or Path.cwd() / f"rerun_bridge_{time.strftime('%Y%m%d-%H%M%S')}.rrd"
            self._save(path, blueprint)
        elif self.mode == "serve":
            self._start_viewer(["--serve-web", "--bind", self.bind, "--port", str(self.grpc_port),
                                "--web-viewer-port", str(self.web_port),
                                "--server-memory-limit", self.memory_limit], wait_s=0.5)
            if self._viewer is None or self._viewer.poll() is not None:
                raise VbiError(f"mode serve: the Rerun server did not start (port {self.grpc_port} or "
                               f"{self.web_port} in use?)")
            self.rec.connect_grpc(self._proxy_url(), default_blueprint=blueprint)
            self.sink = (f"web viewer http://{self.bind}:{self.web_port}/?url=rerun%2Bhttp://"
                         f"{self.bind}:{self.grpc_port}/proxy (gRPC {self._proxy_url()})")
        else:
            reason = self._spawn()
            if reason:
                path = self.output or Path.cwd() / f"rerun_bridge_{time.strftime('%Y%m%d-%H%M%S')}.rrd"
                self._save(path, blueprint)
                self._log.warning(f"cannot spawn a Rerun viewer ({reason}); writing {path} instead "
                                          f"- open it later with: rerun {path}")
            else:
                self.rec.connect_grpc(self._proxy_url(), default_blueprint=blueprint)
                self.sink = f"spawned viewer ({self._proxy_url()})"

    def _save(self, path: Path, blueprint: Any) -> None:
        path = path.resolve()
        if path.is_dir():
            raise ParameterError(f"parameter output = {str(path)!r}: is a directory")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(path), default_blueprint=blueprint)
        except (OSError, RuntimeError) as exc:
            raise ParameterError(f"parameter output = {str(path)!r}: cannot write ({exc})") from None
        self.output = path
        self.sink = f"file {path}"

    def _proxy_url(self) -> str:
        host = "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind
        return f"rerun+http://{host}:{self.grpc_port}/proxy"

    def _start_viewer(self, args: list[str], wait_s: float) -> str:
        """Start the Rerun CLI in its own session; '' or why it failed."""
        try:
            self._viewer = subprocess.Popen(
                [*_rerun_executable(), *args], env=_viewer_env(), stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        except OSError as exc:
            self._viewer = None
            return f"cannot run the rerun viewer: {exc.strerror or exc}"
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            if self._viewer.poll() is not None:
                return f"the viewer exited with status {self._viewer.returncode}"
            time.sleep(0.05)
        return ""

    def _spawn(self) -> str:
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            return "no display: DISPLAY and WAYLAND_DISPLAY are unset"
        reason = self._start_viewer(["--bind", self.bind, "--port", str(self.grpc_port), "--expect-data-soon"],
                                    wait_s=1.5)
        if reason:
            self._viewer = None
        return reason

    def _blueprint(self) -> Any:
        groups = [g for g in ros_decode.BRIDGE_GROUPS.values()
                  if any(r[2] == g for r in self.layout.bridge_topics())]
        vehicles = self._in_view()
        return build_blueprint(groups=groups, vehicle_keys=[v.key for v in vehicles],
                               vehicle_names=[v.info.name for v in vehicles], scale=self.scale,
                               vehicle_views=VEHICLE_VIEWS)

    # ------------------------------------------------------------------ helpers
    def _style(self, path: str, name: str, group: str) -> None:
        if path not in self._styled:
            i = self._group_count.get(group, 0)
            self._group_count[group] = i + 1
            rerun_log.log_series_style(self.rec, path, name, rerun_log.sensor_color(i))
            self._styled.add(path)

    def _series(self, path: str, name: str, group: str, t: np.ndarray, y: np.ndarray) -> None:
        self._style(path, name, group)
        rerun_log.send_series(self.rec, path, t, y)

    def _imu_callback(self, group: str, sid: str) -> Any:
        path = f"sensors/{group}/{sid}"
        name = f"{sid} [{_UNITS.get(group, '')}]"

        def callback(msg: Imu) -> None:
            t_ns, az, _ = ros_decode.imu_sample(msg)
            self._messages += 1
            self._style(path, name, group)
            rerun_log.log_sample(self.rec, path, stamp_to_t(t_ns, self.epoch_ns), az)

        return callback

    def _channels_callback(self, group: str) -> Any:
        unit = _UNITS.get(group, "")

        def callback(msg: JointTrajectory) -> None:
            names, t_ns, values = ros_decode.trajectory_arrays(msg)
            if t_ns.size == 0:
                return
            self._messages += 1
            t = ros_decode.ns_to_s(t_ns, self.epoch_ns)
            for j, cid in enumerate(names):
                self._series(f"sensors/{group}/{cid}", f"{cid} [{unit}]", group, t, values[:, j])

        return callback

    # ------------------------------------------------------------------ bridge
    def _on_markers(self, msg: MarkerArray) -> None:
        if self._node_x is not None:
            return
        x = ros_decode.marker_node_x(msg)
        if x is None:
            return
        self._node_x = x
        length = float(x[-1] - x[0])
        self._sensors = ros_decode.sensor_markers(self.layout.sensor_x(length, float(x[0])))
        self._beam = BeamResponse(t=np.zeros(1), x=x, length=length, supports_x=np.array([x[0], x[-1]]),
                                  disp=np.zeros((1, x.size)))
        scales = rerun_log.Scales(deflection=self.scale, force=self._forces())
        info = "\n".join([
            "# vbi_ros live stream",
            "",
            f"* **Vertical scale:** ×{self.scale:.6g} on beam deflection (span {length:.4g} m); "
            "x is not scaled; positive up.",
            f"* **Force arrows:** {scales.force * 1e3:.4g} m per kN (contact force, pressing positive).",
            "* **Road profile:** not streamed; wheels are drawn on the deflected beam.",
            f"* **Sink:** {self.sink}",
        ]) + "\n"
        rerun_log.log_static_scene(self.rec, self._beam, [], self._sensors, scales, info_markdown=info)
        self.destroy_subscription(self._markers_sub)
        while self._pending:
            self._on_shape(self._pending.popleft())

    def _on_shape(self, msg: JointTrajectory) -> None:
        if self._node_x is None:
            self._pending.append(msg)
            return
        names, t_ns, disp = ros_decode.trajectory_arrays(msg)
        if t_ns.size == 0 or disp.shape[1] != self._node_x.size:
            return
        self._messages += 1
        assert self._beam is not None
        beam = BeamResponse(t=ros_decode.ns_to_s(t_ns, self.epoch_ns), x=self._beam.x, length=self._beam.length,
                            supports_x=self._beam.supports_x, disp=disp)
        rerun_log.log_beam_frames(self.rec, beam, self._sensors, self.scale, np.arange(t_ns.size),
                                  with_static=not self._shape_styled)
        self._shape_styled = True
        self._beam = BeamResponse(t=beam.t[-1:], x=beam.x, length=beam.length, supports_x=beam.supports_x,
                                  disp=disp[-1:])
        now = float(beam.t[-1])
        shown: list[_Vehicle] | None = None  # the blueprint's vehicles before the first clear
        for v in self._vehicles.values():
            if v.geometry_logged and not v.cleared and now - v.last_t > STALE_AFTER_S:
                if shown is None:
                    shown = self._in_view()
                self.rec.set_time(rerun_log.TIMELINE, duration=now)
                self.rec.log(f"{rerun_log.ELEVATION}/vehicles/{v.key}", rr.Clear(recursive=True))
                self.rec.reset_time()
                v.cleared = True
        if shown is not None and self._in_view() != shown:
            self._send_blueprint()

    def _send_blueprint(self) -> None:
        self.rec.send_blueprint(self._blueprint(), make_active=True, make_default=True)

    def _in_view(self) -> list[_Vehicle]:
        """The vehicles the blueprint shows now (:func:`vehicles_in_view`)."""
        return vehicles_in_view([(v, v.cleared) for v in self._vehicles.values()])

    def _forces(self) -> float:
        if self._force_scale is None:
            if self._beam is None or not self._vehicles:
                return 1.0e-4
            loads = [1.5 * v.info.static_axle_loads for v in self._vehicles.values()]
            self._force_scale = scene.default_force_scale(loads, self._beam.length)
        return self._force_scale

    # ------------------------------------------------------------------ vehicles
    def _on_vehicle(self, msg: String) -> None:
        try:
            info = ros_decode.vehicle_info(msg.data)
        except VbiError as exc:
            self._log.warning(str(exc))
            return
        if info.name in self._vehicles:
            return
        taken = [v.key for v in self._vehicles.values()]
        key = scene.unique_keys([*taken, info.name], "vehicle")[-1]
        vehicle = _Vehicle(info, key, rerun_log.vehicle_color(len(taken)))
        self._vehicles[info.name] = vehicle
        self._follow(info.name)
        for handler, held in self._unlisted.pop(info.name, []):
            handler(vehicle, held)
        self._send_blueprint()
        self._log.info(f"vehicle {info.name} ({info.model}, {info.n_wheels} axles): streaming")

    def _vehicle_streams(self, name: str) -> list[tuple[type, str, Callable[[_Vehicle, Any], None]]]:
        """(message type, topic, handler) of vehicle ``name``'s streams; a shared topic is the
        same for every name (:mod:`vbi_ros.sensors.vehicle_streams`)."""
        streams: list[tuple[type, str, Callable[[_Vehicle, Any], None]]] = [
            (JointTrajectory, self.layout.vehicle_state(name), self._on_state),
            (JointTrajectory, self.layout.vehicle_axles(name), self._on_axles)]
        if self.layout.catalogue.vehicles.imu.type == IMU_TYPE:
            streams.append((Imu, self.layout.vehicle_imu(name), self._on_vehicle_imu))
        return streams

    def _follow(self, name: str) -> None:
        """Subscribe to vehicle ``name``'s topics (name "": the shared ones) not subscribed yet."""
        qos = profile("sensor_stream")
        for msg_type, topic, handler in self._vehicle_streams(name):
            shared = topic in self._shared_topics
            if topic in self._vehicle_subs or (not name and not shared):
                continue
            self._vehicle_subs.add(topic)
            self.create_subscription(msg_type, topic, partial(self._route, "" if shared else name, handler), qos)

    def _discover(self) -> None:
        """Follow the vehicles whose own topics have appeared in the graph."""
        for topic, _types in self.get_topic_names_and_types():
            if topic in self._vehicle_subs:
                continue
            for pattern in self._vehicle_patterns:
                found = pattern.match(topic)
                if found:
                    self._follow(found.group("name"))
                    break

    def _route(self, name: str, handler: Callable[[_Vehicle, Any], None], msg: Any) -> None:
        """A vehicle message to ``handler`` with its vehicle: ``name``, or on a shared topic the
        one its frame id names."""
        name = name or message_vehicle(msg)
        if not name:
            return  # a frame id that names no vehicle
        vehicle = self._vehicles.get(name)
        if vehicle is not None:
            handler(vehicle, msg)
            return
        # Its first samples may be taken before its vehicle_list entry (another topic): held
        # until it is listed; bounded per vehicle and in vehicles (the oldest dropped), so
        # stray names cost nothing for good and crowd out no real vehicle's first samples.
        held = self._unlisted.get(name)
        if held is None:
            if len(self._unlisted) >= MAX_UNLISTED_VEHICLES:
                del self._unlisted[next(iter(self._unlisted))]
            held = self._unlisted[name] = []
        if len(held) < MAX_UNLISTED:
            held.append((handler, msg))

    def _vstyle(self, v: _Vehicle, sub: str, name: str) -> str:
        path = f"vehicles/{v.key}/{sub}"
        if path not in v.styled:
            rerun_log.log_series_style(self.rec, path, name)
            v.styled.add(path)
        return path

    def _vseries(self, v: _Vehicle, sub: str, name: str, t: np.ndarray, y: np.ndarray) -> None:
        rerun_log.send_series(self.rec, self._vstyle(v, sub, name), t, y)

    def _on_state(self, v: _Vehicle, msg: JointTrajectory) -> None:
        names, t_ns, values = ros_decode.trajectory_arrays(msg)
        if t_ns.size == 0:
            return
        self._messages += 1
        col = {n: i for i, n in enumerate(names)}
        t = ros_decode.ns_to_s(t_ns, self.epoch_ns)
        n_w = v.info.n_wheels
        forces = [f"contact_force_{k + 1}" for k in range(n_w)]
        for k, c in enumerate(forces):
            if c in col:
                self._vseries(v, f"contact_force/wheel{k + 1}", f"{v.info.name} wheel {k + 1} [N]", t,
                              values[:, col[c]])
        for c, unit in (("x", "m"), ("speed", "m/s")):
            if c in col:
                self._vseries(v, f"kinematics/{c}", f"{v.info.name} {c} [{unit}]", t, values[:, col[c]])
        if "x" not in col or any(c not in col for c in forces) or self._beam is None:
            return
        v.last_t = float(t[-1])
        if v.cleared:  # back after a gap: in the blueprint again
            shown = self._in_view()
            v.cleared = False
            if self._in_view() != shown:
                self._send_blueprint()
        beam = self._beam
        wheel_x = ros_decode.wheel_positions(values[:, col["x"]], v.info)
        m = t.size
        vehicle = VehicleResponse(
            name=v.info.name, model=v.info.model, dof_names=(), u=np.zeros((m, 0)),
            axle_spacing=v.info.axle_spacing, wheel_x=wheel_x, wheel_profile=np.zeros_like(wheel_x),
            wheel_on_beam=(wheel_x >= beam.x[0]) & (wheel_x <= beam.x[-1]),
            contact_force=values[:, [col[c] for c in forces]], direction=v.info.direction,
            wheel_body=v.info.wheel_body(),
        )
        rows = BeamResponse(t=t, x=beam.x, length=beam.length, supports_x=beam.supports_x,
                            disp=np.repeat(beam.disp, m, axis=0))
        scales = rerun_log.Scales(deflection=self.scale, force=self._forces())
        rerun_log.log_vehicle_frames(self.rec, vehicle, v.key, rows, scales, np.arange(m), color=v.color,
                                     with_static=not v.geometry_logged)
        v.geometry_logged = True

    def _on_vehicle_imu(self, v: _Vehicle, msg: Imu) -> None:
        t_ns, az, q = ros_decode.imu_sample(msg)
        self._messages += 1
        t = stamp_to_t(t_ns, self.epoch_ns)
        rerun_log.log_sample(self.rec, self._vstyle(v, "imu/accel_z", f"{v.info.name} IMU a_z [m/s², incl. g]"),
                             t, az)
        rerun_log.log_sample(self.rec, self._vstyle(v, "imu/pitch_rate", f"{v.info.name} IMU pitch rate [rad/s]"),
                             t, q)

    def _on_axles(self, v: _Vehicle, msg: JointTrajectory) -> None:
        names, t_ns, values = ros_decode.trajectory_arrays(msg)
        if t_ns.size == 0:
            return
        self._messages += 1
        t = ros_decode.ns_to_s(t_ns, self.epoch_ns)
        for j, cid in enumerate(names):
            self._vseries(v, f"axle_acceleration/{cid}", f"{v.info.name} {cid} [m/s², incl. g]", t, values[:, j])

    # ------------------------------------------------------------------ end
    def _drain(self) -> None:
        """Log what DDS has delivered but the executor has not run yet (a run that just ended
        leaves its last messages queued): each subscription's queue, through its callback;
        twice, for the vehicles the first pass announced."""
        for _ in range(2):
            for sub in list(self.subscriptions):
                for msg, _info in take_all(sub):
                    sub.callback(msg)

    def finish(self) -> int:
        """Log what is still queued, flush and close the recording; stop a serve-mode server
        (a spawned viewer stays)."""
        try:
            self._drain()
            self.rec.flush()
            self.rec.disconnect()
        finally:
            if self._viewer is not None and self.mode == "serve" and self._viewer.poll() is None:
                os.killpg(self._viewer.pid, signal.SIGTERM)
                try:
                    self._viewer.wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    os.killpg(self._viewer.pid, signal.SIGKILL)
                    self._viewer.wait()
        self._log.info(f"{self._messages} messages streamed to {self.sink}")
        return 0


def make_node(args: Sequence[str] | None = None, context: Any = None) -> RerunBridge:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return RerunBridge(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM (or the launcher stops the graph)."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
