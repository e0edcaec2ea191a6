"""
docking/markers: the docking scene as visualization_msgs/MarkerArray for RViz and Foxglove.

Geometry from core.models.scene, in the station frame (`markers_frame`, default 'station': the
scenario's world frame, in which station.t_l and station.t_r are given; z = 0). In
RViz set the fixed frame to it; nothing else is needed, the vehicle pose is recovered
from the fixes (core.models.scene.pose_from_fixes), so no TF is used. Namespace 'docking':

| id | type | what |
|---|---|---|
| 0 | SPHERE_LIST (red) | the transponders |
| 1 | LINE_STRIP (green) | the docking path: 1.5 switch_range out along I_d, to the dock |
| 2 | LINE_STRIP (grey) | the switch circle, radius supervisor.switch_range |
| 3 | LINE_STRIP (blue) | the vehicle trail, one point per 0.5 m (at most 2000) |
| 4 | ARROW (blue) | the vehicle now: position and heading (body x) |

MarkerFeed keeps this out of the control step: per step it compares one stamp, takes a
trail point 4 times per marker period (the pose from one fix pair in scalar math,
core.models.scene.pose_of_pair) and publishes once per period of the control stamps
(markers_rate_hz), latched (transient local), so a late viewer sees the scene. It
publishes CDR bytes (scene_cdr: the array scene_markers builds, written with struct
as ros/cdr's lockstep topics; docs/design.md, "Messages as bytes").
"""

import struct

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from . import cdr, convert
from ..core.geometry import quaternion_of_yaw
from ..core.models import scene

NS = 'docking'
TRANSPONDERS, PATH, CIRCLE, TRAIL, VEHICLE = range(5)
TRAIL_RGBA = (0.1, 0.4, 0.9, 1.0)  # the trail and the vehicle arrow
ARROW_SCALE = (4.0, 0.8, 0.8)  # [m] the arrow's length, width, height


def _marker(mid: int, kind: int, frame: str, t_ns: int, rgba, width: float):
    m = Marker()
    m.header.frame_id = frame
    m.header.stamp = convert.to_time(t_ns)
    m.ns, m.id, m.type, m.action = NS, mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = width
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    return m


def _points(xy):
    return [Point(x=float(x), y=float(y), z=0.0) for x, y in xy]


def static_markers(station, switch_range: float, frame: str, t_ns: int = 0):
    """Return the markers that never change: transponders, docking path, switch circle."""
    out = []
    for mid, kind, rgba, width, xyz in static_specs(station, switch_range):
        m = _marker(mid, kind, frame, t_ns, rgba, width)
        m.points = [Point(x=xyz[k], y=xyz[k + 1], z=xyz[k + 2]) for k in range(0, len(xyz), 3)]
        out.append(m)
    return out


def static_specs(station, switch_range: float):
    """Return (id, type, rgba, width, points flat) of the fixed markers (static_markers)."""
    def flat(xy):
        return tuple(v for x, y in xy for v in (float(x), float(y), 0.0))
    return [(TRANSPONDERS, Marker.SPHERE_LIST, (0.9, 0.1, 0.1, 1.0), 0.6,
             flat(scene.transponders(station))),
            (PATH, Marker.LINE_STRIP, (0.1, 0.7, 0.2, 0.8), 0.15,
             flat(scene.docking_path(station, 1.5 * switch_range))),
            (CIRCLE, Marker.LINE_STRIP, (0.5, 0.5, 0.5, 0.8), 0.1,
             flat(scene.switch_circle(station, switch_range)))]


def scene_markers(station, switch_range: float, trail_xy, pose, frame: str, t_ns: int,
                  static=None):
    """
    Return the MarkerArray of the scene; pose (x, y, psi) of the vehicle or None.

    trail_xy: (k x 2) [m], or a list of geometry_msgs/Point already made (the feed keeps
    one, so a point is made once, not at every publication).
    """
    out = MarkerArray()
    fixed = static if static is not None else static_markers(station, switch_range, frame)
    stamp = convert.to_time(t_ns)
    for m in fixed:
        m.header.stamp = stamp
    trail = _marker(TRAIL, Marker.LINE_STRIP, frame, t_ns, TRAIL_RGBA, 0.2)
    trail.points = trail_xy if isinstance(trail_xy, list) else _points(trail_xy)
    out.markers = [*fixed, trail]
    if pose is not None:
        arrow = _marker(VEHICLE, Marker.ARROW, frame, t_ns, TRAIL_RGBA, 1.0)
        x, y, psi = pose
        arrow.pose.position.x, arrow.pose.position.y = float(x), float(y)
        arrow.pose.orientation.z, arrow.pose.orientation.w = quaternion_of_yaw(psi)
        arrow.scale.x, arrow.scale.y, arrow.scale.z = ARROW_SCALE
        out.markers.append(arrow)
    return out


_I3 = struct.Struct('<3i')
_POSE, _D3, _F4 = struct.Struct('<7d'), struct.Struct('<3d'), struct.Struct('<4f')
_BOOL = struct.Struct('<?')


def _put_marker(w: cdr.Writer, mid: int, kind: int, frame: str, stamp, rgba, scale, pose,
                xyz=()):
    """
    Write one Marker as _marker builds it: ns 'docking', action ADD, pose and scale.

    stamp (sec, nanosec), pose (x, y, z, qx, qy, qz, qw), xyz the points flat
    (x0, y0, z0, x1, ...); every other field empty or zero.
    """
    w.stamp(*stamp)
    w.string(frame)
    w.string(NS)
    w.put(_I3, 4, mid, kind, Marker.ADD)
    w.put(_POSE, 8, *pose)
    w.put(_D3, 8, *scale)
    w.put(_F4, 4, *rgba)
    w.stamp(0, 0)  # lifetime
    w.put(_BOOL, 1, False)  # frame_locked
    w.doubles(xyz, len(xyz) // 3)  # points[]
    w.u32(0)  # colors[]
    w.string('')  # texture_resource
    w.stamp(0, 0)  # texture: header (stamp, frame_id), format, data[]
    w.string('')
    w.string('')
    w.u32(0)
    w.u32(0)  # uv_coordinates[]
    w.string('')  # text
    w.string('')  # mesh_resource
    w.string('')  # mesh_file: filename, data[]
    w.u32(0)
    w.put(_BOOL, 1, False)  # mesh_use_embedded_materials


class FixedCdr:
    """The CDR bytes of an array's fixed markers (static_specs), made once; stamps set later."""

    def __init__(self, specs, frame: str):
        """Write the fixed markers in frame, as the first of an array (after its count)."""
        w = cdr.Writer()
        w.u32(0)  # the array's count: scene_cdr's
        self.stamp_at = []  # offset of each marker's header stamp
        self.frame, self.n = frame, len(specs)
        for mid, kind, rgba, width, xyz in specs:
            w.align(4)
            self.stamp_at.append(len(w.b))
            _put_marker(w, mid, kind, frame, (0, 0), rgba, (width,) * 3, UNIT_POSE, xyz)
        self.head = bytes(w.b)


UNIT_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # position 0, orientation identity


def scene_cdr(fixed: FixedCdr, trail_xyz, pose, t_ns: int) -> bytes:
    """
    Return the CDR bytes of the MarkerArray scene_markers builds (the same message).

    fixed: the FixedCdr of the station; trail_xyz: the trail points flat (x0, y0, 0.0,
    x1, ...) [m]; pose (x, y, psi) of the vehicle or None; stamped t_ns [ns].
    """
    w = cdr.Writer(fixed.head)
    stamp = divmod(t_ns, cdr.NS)
    w.set_u32(4, fixed.n + 1 + (pose is not None))
    for off in fixed.stamp_at:
        w.set_stamp(off, stamp)
    frame = fixed.frame
    _put_marker(w, TRAIL, Marker.LINE_STRIP, frame, stamp, TRAIL_RGBA, (0.2,) * 3, UNIT_POSE,
                trail_xyz)
    if pose is not None:
        x, y, psi = pose
        _put_marker(w, VEHICLE, Marker.ARROW, frame, stamp, TRAIL_RGBA, ARROW_SCALE,
                    (float(x), float(y), 0.0, 0.0, 0.0, *quaternion_of_yaw(psi)))
    return bytes(w.b)


class MarkerFeed:
    """Publish docking/markers at rate_hz of the control stamps; trail from the fixes."""

    def __init__(self, publisher, scenario, rate_hz: float, frame: str):
        """Publish with publisher (latched) every 1/rate_hz [s] of stamps (rate_hz > 0)."""
        self.pub, self.station, self.frame = publisher, scenario.station, frame
        self.switch_range = scenario.supervisor.switch_range
        self.period_ns = int(round(1e9 / rate_hz))
        self.trail_period_ns = max(1, self.period_ns // 4)  # 4 trail samples per array
        self.period_ns = 4 * self.trail_period_ns  # a multiple of it
        self.fixed = FixedCdr(static_specs(self.station, self.switch_range), frame)  # once
        self.next_trail_ns = self.next_pub_ns = -1
        self.trail = scene.Trail()
        self.trail_xyz = []  # the trail flat (x, y, 0.0 per point), oldest first
        self.pose = None

    def on_step(self, t_ns: int, m) -> None:
        """Take the step's measurement m (usbl.Measurement or None) at stamp t_ns [ns]."""
        if t_ns < self.next_trail_ns:  # nearly every step ends here
            return
        tp = self.trail_period_ns  # due at multiples of it, so each publication has a sample
        self.next_trail_ns = (t_ns // tp + 1) * tp
        if m is not None:
            self.pose = scene.pose_of_pair(m.t_l, m.t_r, self.station)
            if self.trail.add(self.pose[0], self.pose[1]):
                self.trail_xyz += (self.pose[0], self.pose[1], 0.0)
                if len(self.trail_xyz) > 3 * len(self.trail.buf):  # as the ring dropped it
                    del self.trail_xyz[:3]
        if t_ns >= self.next_pub_ns:
            self.next_pub_ns = (t_ns // self.period_ns + 1) * self.period_ns
            self.publish(t_ns)

    def publish(self, t_ns: int) -> None:
        """Publish the scene now, stamped t_ns (CDR bytes: scene_cdr)."""
        self.pub.publish(scene_cdr(self.fixed, self.trail_xyz, self.pose, t_ns))
