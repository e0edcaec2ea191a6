"""
docking/markers: the docking scene as visualization_msgs/MarkerArray for RViz and Foxglove.

Geometry from core.scene, in the station frame (`markers_frame`, default 'station': the
scenario's world frame, in which station.t_l and station.t_r are given; z = 0). In
RViz set the fixed frame to it; nothing else is needed, the vehicle pose is recovered
from the fixes (core.scene.pose_from_fixes), so no TF is used. Namespace 'docking':

| id | type | what |
|---|---|---|
| 0 | SPHERE_LIST (red) | the transponders |
| 1 | LINE_STRIP (green) | the docking path: 1.5 switch_range out along I_d, to the dock |
| 2 | LINE_STRIP (grey) | the switch circle, radius supervisor.switch_range |
| 3 | LINE_STRIP (blue) | the vehicle trail, one point per 0.5 m (at most 2000) |
| 4 | ARROW (blue) | the vehicle now: position and heading (body x) |

MarkerFeed keeps this out of the control step: per step it compares one stamp, takes a
trail point 4 times per marker period and publishes once per period of the control
stamps (markers_rate_hz), latched (transient local), so a late viewer sees the scene;
the three fixed markers are built once.
"""

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from . import convert
from ..core import scene
from ..core.geometry import quaternion_of_yaw

NS = 'docking'
TRANSPONDERS, PATH, CIRCLE, TRAIL, VEHICLE = range(5)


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
    tp = _marker(TRANSPONDERS, Marker.SPHERE_LIST, frame, t_ns, (0.9, 0.1, 0.1, 1.0), 0.6)
    tp.points = _points(scene.transponders(station))
    path = _marker(PATH, Marker.LINE_STRIP, frame, t_ns, (0.1, 0.7, 0.2, 0.8), 0.15)
    path.points = _points(scene.docking_path(station, 1.5 * switch_range))
    circle = _marker(CIRCLE, Marker.LINE_STRIP, frame, t_ns, (0.5, 0.5, 0.5, 0.8), 0.1)
    circle.points = _points(scene.switch_circle(station, switch_range))
    return [tp, path, circle]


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
    trail = _marker(TRAIL, Marker.LINE_STRIP, frame, t_ns, (0.1, 0.4, 0.9, 1.0), 0.2)
    trail.points = trail_xy if isinstance(trail_xy, list) else _points(trail_xy)
    out.markers = [*fixed, trail]
    if pose is not None:
        arrow = _marker(VEHICLE, Marker.ARROW, frame, t_ns, (0.1, 0.4, 0.9, 1.0), 1.0)
        x, y, psi = pose
        arrow.pose.position.x, arrow.pose.position.y = float(x), float(y)
        arrow.pose.orientation.z, arrow.pose.orientation.w = quaternion_of_yaw(psi)
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 4.0, 0.8, 0.8  # [m] length, width
        out.markers.append(arrow)
    return out


class MarkerFeed:
    """Publish docking/markers at rate_hz of the control stamps; trail from the fixes."""

    def __init__(self, publisher, scenario, rate_hz: float, frame: str):
        """Publish with publisher (latched) every 1/rate_hz [s] of stamps (rate_hz > 0)."""
        self.pub, self.station, self.frame = publisher, scenario.station, frame
        self.switch_range = scenario.supervisor.switch_range
        self.period_ns = int(round(1e9 / rate_hz))
        self.trail_period_ns = max(1, self.period_ns // 4)  # 4 trail samples per array
        self.period_ns = 4 * self.trail_period_ns  # a multiple of it
        self.static = static_markers(self.station, self.switch_range, frame)  # built once
        self.next_trail_ns = self.next_pub_ns = -1
        self.trail = scene.Trail()
        self.trail_points = []  # the trail as Points, oldest first (what is published)
        self.pose = None

    def on_step(self, t_ns: int, m) -> None:
        """Take the step's measurement m (usbl.Measurement or None) at stamp t_ns [ns]."""
        if t_ns < self.next_trail_ns:  # all a step costs, nearly always
            return
        tp = self.trail_period_ns  # due at multiples of it, so each publication has a sample
        self.next_trail_ns = (t_ns // tp + 1) * tp
        if m is not None:
            x, y, psi = scene.pose_from_fixes(m.t_l, m.t_r, self.station)
            self.pose = (float(x), float(y), float(psi))
            if self.trail.add(self.pose[0], self.pose[1]):
                self.trail_points.append(Point(x=self.pose[0], y=self.pose[1], z=0.0))
                if len(self.trail_points) > len(self.trail.buf):  # as the ring dropped it
                    del self.trail_points[0]
        if t_ns >= self.next_pub_ns:
            self.next_pub_ns = (t_ns // self.period_ns + 1) * self.period_ns
            self.publish(t_ns)

    def publish(self, t_ns: int) -> None:
        """Publish the scene now, stamped t_ns."""
        self.pub.publish(scene_markers(self.station, self.switch_range, self.trail_points,
                                       self.pose, self.frame, t_ns, self.static))
