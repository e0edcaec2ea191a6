"""Message <-> plain numbers, as objects or CDR bytes: the only place that knows layouts."""

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry

from . import cdr
from ..core.geometry import quaternion_of_yaw, yaw_of_quaternion
from ..core.laws.supervisor import Stage

NS = 1_000_000_000


def to_time(t_ns: int) -> Time:
    """Return a Time message for an integer time [ns]."""
    return Time(sec=int(t_ns // NS), nanosec=int(t_ns % NS))


def set_stamp(header, t_ns: int):
    """Set header.stamp in place to t_ns [ns] (no new Time object)."""
    header.stamp.sec = int(t_ns // NS)
    header.stamp.nanosec = int(t_ns % NS)


def ns_of(stamp: Time) -> int:
    """Return a Time message as integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def sec_of(stamp: Time) -> float:
    """Return a Time message as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def point_msg(p, t_ns: int, frame: str, out=None) -> PointStamped:
    """Return a PointStamped of a planar (or 3-D) point [m] (filled into out if given)."""
    msg = out if out is not None else PointStamped()
    set_stamp(msg.header, t_ns)
    msg.header.frame_id = frame
    msg.point.x, msg.point.y = float(p[0]), float(p[1])
    msg.point.z = float(p[2]) if len(p) > 2 else 0.0
    return msg


def twist_msg(u: float, v: float, w: float, t_ns: int, frame: str = 'base_link', out=None):
    """Return a TwistStamped with linear.x = u, linear.y = v, angular.z = w."""
    msg = out if out is not None else TwistStamped()
    set_stamp(msg.header, t_ns)
    msg.header.frame_id = frame
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = float(u), float(v), float(w)
    return msg


def wrench_msg(tau, t_ns: int, frame: str = 'base_link', out=None) -> WrenchStamped:
    """Return a WrenchStamped: force.x = tau_u, force.y = tau_v, torque.z = tau_w."""
    msg = out if out is not None else WrenchStamped()
    set_stamp(msg.header, t_ns)
    msg.header.frame_id = frame
    msg.wrench.force.x, msg.wrench.force.y = float(tau[0]), float(tau[1])
    msg.wrench.torque.z = float(tau[2])
    return msg


def wrench_of(msg: WrenchStamped):
    """Return (tau_u, tau_v, tau_w) of a WrenchStamped."""
    return (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z)


def odom_msg(x, t_ns: int, vel=None, out=None) -> Odometry:
    """Return the ground-truth Odometry (odom -> base_link) of plant state x."""
    msg = out if out is not None else Odometry()
    set_stamp(msg.header, t_ns)
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x[0]), float(x[1])
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = quaternion_of_yaw(x[2])
    u, v, w = vel if vel is not None else (x[3], x[4], x[5])
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(u), float(v)
    msg.twist.twist.angular.z = float(w)
    return msg


def odom_of(msg: Odometry):
    """Return [x, y, psi, u, v, w] of an Odometry (planar yaw from the quaternion)."""
    q = msg.pose.pose.orientation
    psi = yaw_of_quaternion(q.x, q.y, q.z, q.w)
    tw = msg.twist.twist
    return [msg.pose.pose.position.x, msg.pose.pose.position.y, psi,
            tw.linear.x, tw.linear.y, tw.angular.z]


LEVEL = {Stage.IDLE: DiagnosticStatus.OK, Stage.STAGE1: DiagnosticStatus.OK,
         Stage.STAGE2: DiagnosticStatus.OK, Stage.DOCKED: DiagnosticStatus.OK,
         Stage.ABORTED: DiagnosticStatus.WARN, Stage.FAULT: DiagnosticStatus.ERROR}


def state_msg(stage, reason: str, values: dict) -> DiagnosticStatus:
    """
    Return the docking/state message: message = stage, values = reason and times.

    stage: a Stage, or the text of a lifecycle state the node is in instead of a stage
    ('inactive', 'unconfigured', 'finalized'; shown WARN).
    """
    text = getattr(stage, 'value', stage)
    level = LEVEL.get(stage, DiagnosticStatus.OK) if isinstance(stage, Stage) else \
        DiagnosticStatus.WARN
    msg = DiagnosticStatus(level=level, name='docking', message=text,
                           hardware_id='auv_docking')
    kv = {'stage': text, 'reason': reason, **values}
    msg.values = [KeyValue(key=k, value='' if v is None else str(v)) for k, v in kv.items()]
    return msg


def state_of(msg: DiagnosticStatus) -> dict:
    """Return the key/values of a docking/state message as a dict."""
    return {kv.key: kv.value for kv in msg.values}


def rpy_of_quaternion(q):
    """
    Return (roll, pitch, yaw) [rad] of a geometry_msgs/Quaternion, z-y'-x'' order.

    R = Rz(yaw) Ry(pitch) Rx(roll), as drivers.frames.rpy_matrix; with an ENU parent
    frame (REP-103/REP-145) yaw is counter-clockwise from east. Returns NaNs for a
    quaternion far from unit norm (e.g. the all-zero default of an unset field).
    """
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or abs(n - 1.0) > 1e-3:
        return (math.nan, math.nan, math.nan)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return (roll, pitch, yaw_of_quaternion(x, y, z, w))


def attitude_of(msg):
    """
    Return (t [s], roll, pitch, yaw [rad]) of an Imu or Odometry orientation, or None.

    None for an Imu that says it has no orientation (orientation_covariance[0] = -1).
    """
    if isinstance(msg, Odometry):
        q = msg.pose.pose.orientation
    elif msg.orientation_covariance[0] == -1.0:
        return None
    else:
        q = msg.orientation
    return (sec_of(msg.header.stamp), *rpy_of_quaternion(q))


# The same conversions as CDR bytes (ros/cdr), for raw publishers and raw=True
# subscriptions on the lockstep path (docs/design.md, "Messages as bytes").

def clock_cdr(t_ns: int) -> bytes:
    """Return rosgraph_msgs/Clock bytes at t_ns [ns]."""
    return cdr.pack_clock(t_ns)


def clock_of_cdr(raw) -> int:
    """Return the time [ns] of rosgraph_msgs/Clock bytes."""
    return cdr.unpack_clock(raw)


def header_cdr(t_ns: int, frame: str) -> bytes:
    """Return std_msgs/Header bytes stamped t_ns [ns]."""
    return cdr.HEADER.template(frame).pack(t_ns)


def header_of_cdr(raw) -> int:
    """Return the stamp [ns] of std_msgs/Header bytes (or of any Header-first message)."""
    return cdr.HEADER.unpack(raw)[0]


def point_cdr(p, t_ns: int, frame: str) -> bytes:
    """Return PointStamped bytes of a planar (or 3-D) point [m], as point_msg."""
    return cdr.POINT_STAMPED.template(frame).pack(t_ns, p[0], p[1],
                                                  p[2] if len(p) > 2 else 0.0)


def point_of_cdr(raw):
    """Return (t_ns, (x, y) [m], frame_id) of PointStamped bytes (ValueError if malformed)."""
    t_ns, (x, y, _), frame = cdr.POINT_STAMPED.unpack_framed(raw)
    return t_ns, (x, y), frame


def vector3_cdr(vec, t_ns: int, frame: str) -> bytes:
    """Return Vector3Stamped bytes of a planar vector (z = 0)."""
    return cdr.VECTOR3_STAMPED.template(frame).pack(t_ns, vec[0], vec[1], 0.0)


def twist_cdr(u: float, v: float, w: float, t_ns: int, frame: str = 'base_link') -> bytes:
    """Return TwistStamped bytes with linear.x = u, linear.y = v, angular.z = w."""
    return cdr.TWIST_STAMPED.template(frame).pack(t_ns, u, v, 0.0, 0.0, 0.0, w)


def twist_of_cdr(raw):
    """Return (t_ns, (u, v, w), frame_id) of TwistStamped bytes (ValueError if malformed)."""
    t_ns, tw, frame = cdr.TWIST_STAMPED.unpack_framed(raw)
    return t_ns, (tw[0], tw[1], tw[5]), frame


def wrench_cdr(tau, t_ns: int, frame: str = 'base_link') -> bytes:
    """Return WrenchStamped bytes: force.x = tau_u, force.y = tau_v, torque.z = tau_w."""
    return cdr.WRENCH_STAMPED.template(frame).pack(t_ns, tau[0], tau[1], 0.0, 0.0, 0.0,
                                                   tau[2])


def wrench_of_cdr(raw):
    """Return (t_ns, (tau_u, tau_v, tau_w)) of WrenchStamped bytes."""
    t_ns, wr = cdr.WRENCH_STAMPED.unpack(raw)
    return t_ns, (wr[0], wr[1], wr[5])


def odom_cdr(x, t_ns: int, body: str = 'base_link') -> bytes:
    """Return the ground-truth Odometry bytes (odom -> body frame) of x, as odom_msg."""
    qz, qw = quaternion_of_yaw(x[2])
    return cdr.ODOMETRY.template('odom', body).pack(
        t_ns, x[0], x[1], 0.0, 0.0, 0.0, qz, qw,
        x[3], x[4], 0.0, 0.0, 0.0, x[5])


def odom_of_cdr(raw):
    """Return (t_ns, [x, y, psi, u, v, w]) of Odometry bytes, as odom_of."""
    t_ns, (px, py, _, qx, qy, qz, qw, u, v, _, _, _, w) = cdr.ODOMETRY.unpack(raw)
    psi = yaw_of_quaternion(qx, qy, qz, qw)
    return t_ns, [px, py, psi, u, v, w]
