"""Build ROS 2 messages from sensor samples (standard common_interfaces types only).

* Accelerometers and vehicle IMUs: ``sensor_msgs/Imu`` per sample (REP-145): only
  ``linear_acceleration.z`` (m/s², gravity included) and, for vehicles, ``angular_velocity.y``
  (pitch rate, rad/s) carry data; orientation is not provided (covariance[0] = -1), an
  unmeasured angular velocity likewise; measured axes have σ² on the covariance diagonal.
* Named channels (strain, displacement, axle accelerations, ground truth, deflected shape):
  ``trajectory_msgs/JointTrajectory``: ``header.stamp`` = time of the first sample,
  ``joint_names`` = channel ids, one ``points[k]`` per sample with ``positions`` = the channel
  values and ``time_from_start`` = sample time − header stamp. Several samples per message keep
  high-rate streams within what a Python subscriber can take.
* Vehicle odometry: ``nav_msgs/Odometry`` per sample (published pre-encoded,
  :func:`vbi_ros.bag.cdr.odometry_encoder`).
Time stamps are sim time, converted exactly from integer nanoseconds.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import ColorRGBA, Header, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from vbi_ros.simtime import split_ns, to_ns

FloatArray = NDArray[np.float64]


def stamp(t: float, epoch_ns: int = 0) -> Time:
    """``builtin_interfaces/Time`` of sim time ``t`` [s] after the clock epoch [ns]."""
    ns = to_ns(t) + int(epoch_ns)
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def imu(frame_id: str, t: float, accel_z: float, accel_var: float,
        pitch_rate: float | None = None, gyro_var: float = 0.0) -> Imu:
    msg = Imu(header=Header(stamp=stamp(t), frame_id=frame_id))
    msg.orientation_covariance[0] = -1.0
    msg.linear_acceleration.z = float(accel_z)
    msg.linear_acceleration_covariance[8] = accel_var
    if pitch_rate is None:
        msg.angular_velocity_covariance[0] = -1.0
    else:
        msg.angular_velocity.y = float(pitch_rate)
        msg.angular_velocity_covariance[4] = gyro_var
    return msg


def channels(frame_id: str, names: Sequence[str], t: FloatArray, values: FloatArray) -> JointTrajectory:
    """Samples ``values`` (m, channels) at times ``t`` (m,) as one JointTrajectory."""
    t0 = to_ns(float(t[0]))
    msg = JointTrajectory(header=Header(stamp=stamp(float(t[0])), frame_id=frame_id),
                          joint_names=list(names))
    points = []
    for tk, row in zip(t, values):
        sec, nanosec = split_ns(to_ns(float(tk)) - t0)
        points.append(JointTrajectoryPoint(
            positions=row.tolist(),
            time_from_start=DurationMsg(sec=sec, nanosec=nanosec)))
    msg.points = points
    return msg


def json_string(payload: dict[str, object]) -> String:
    return String(data=json.dumps(payload, sort_keys=True))


def diagnostics(t: float, name: str, level: int, message: str,
                values: dict[str, object], epoch_ns: int = 0) -> DiagnosticArray:
    """A one-status ``DiagnosticArray`` stamped at sim time ``t`` [s] (after the epoch)."""
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id="vbi_ros",
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    return DiagnosticArray(header=Header(stamp=stamp(t, epoch_ns)), status=[status])


def markers(t: float, x: FloatArray, w: FloatArray, scale: float,
            vehicles: Sequence[tuple[str, FloatArray, FloatArray]], epoch_ns: int = 0) -> MarkerArray:
    """The deflected bridge (line strip, z = scale·w) and each vehicle's wheels (spheres at
    x, z = scale·surface) with a box over them, for Foxglove's 3D panel (frame ``bridge``)."""
    header = Header(stamp=stamp(t, epoch_ns), frame_id="bridge")
    out = [Marker(header=header, ns="bridge", id=0, type=Marker.LINE_STRIP, action=Marker.ADD,
                  points=[Point(x=float(a), y=0.0, z=float(scale * b)) for a, b in zip(x, w)],
                  color=ColorRGBA(r=0.2, g=0.4, b=0.9, a=1.0))]
    out[0].scale.x = 0.1
    out[0].pose.orientation.w = 1.0
    for i, (name, wx, wz) in enumerate(vehicles):
        wheels = Marker(header=header, ns=f"vehicle/{name}", id=2 * i + 1, type=Marker.SPHERE_LIST,
                        action=Marker.ADD, color=ColorRGBA(r=0.1, g=0.1, b=0.1, a=1.0),
                        points=[Point(x=float(a), y=0.0, z=float(scale * b) + 0.45) for a, b in zip(wx, wz)])
        wheels.scale.x = wheels.scale.y = wheels.scale.z = 0.9
        wheels.pose.orientation.w = 1.0
        body = Marker(header=header, ns=f"vehicle/{name}", id=2 * i + 2, type=Marker.CUBE,
                      action=Marker.ADD, color=ColorRGBA(r=0.9, g=0.5, b=0.1, a=0.8))
        body.pose.position.x = float(np.mean(wx))
        body.pose.position.z = float(scale * np.mean(wz)) + 1.8
        body.pose.orientation.w = 1.0
        body.scale.x = float(np.ptp(wx)) + 2.0
        body.scale.y = 2.5
        body.scale.z = 1.8
        out += [wheels, body]
    return MarkerArray(markers=out)


__all__ = [
    "Clock", "DiagnosticArray", "Imu", "JointTrajectory", "MarkerArray", "Odometry", "String",
    "channels", "diagnostics", "imu", "json_string", "markers", "stamp", "to_ns",
]
