"""docking/markers: the scene for RViz/Foxglove, its feed off the control step, in the bags."""

import math
import random

from auv_docking.bags.reader import read_topics
from auv_docking.config import load_scenario
from auv_docking.core.models import scene
from auv_docking.core.models.usbl import Measurement, transponders_body
from auv_docking.core.params import Scenario
from auv_docking.harness import run_scenario
from auv_docking.nodes.docking_controller import DockingController
from auv_docking.ros import qos
from auv_docking.ros.markers import (CIRCLE, FixedCdr, MarkerFeed, PATH, scene_cdr,
                                     scene_markers, static_specs, TRAIL, TRANSPONDERS,
                                     VEHICLE)
from geometry_msgs.msg import Point
import pytest
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from ros_util import collector, next_domain_id, ros_graph, wait_until
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.ros


class _Pub:
    def __init__(self):
        self.sent = []

    def publish(self, raw):  # the feed publishes CDR bytes: decoded as a subscriber would
        self.sent.append(deserialize_message(raw, MarkerArray))


def _measure(s, x, y, psi):
    t_l, t_r = transponders_body((x, y), psi, s.station)
    return Measurement(t_l, t_r, 1.0, 0.0, 0.0)


def test_feed_publishes_at_its_rate_with_trail_and_vehicle():
    """
    Check MarkerFeed: one array per period of stamps; trail and arrow are the true poses.

    Broken on purpose once: a trail in body coordinates (fixes not turned into poses)
    failed the position check.
    """
    s = Scenario()
    pub = _Pub()
    feed = MarkerFeed(pub, s, 2.0, 'station')
    period = 10_000_000  # 100 Hz
    poses = [(-50.0 + 0.02 * k, 10.0 - 0.01 * k, 0.3) for k in range(300)]  # 3 s
    for k, p in enumerate(poses):
        feed.on_step(k * period, _measure(s, *p))
    # (the fixed markers are built once and restamped: the trail's stamp is this array's)
    assert [m.markers[TRAIL].header.stamp.sec + m.markers[TRAIL].header.stamp.nanosec * 1e-9
            for m in pub.sent] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    last = {m.id: m for m in pub.sent[-1].markers}
    assert {m.header.frame_id for m in last.values()} == {'station'}
    assert last[TRANSPONDERS].type == Marker.SPHERE_LIST
    assert [(p.x, p.y) for p in last[TRANSPONDERS].points] == [s.station.t_l, s.station.t_r]
    assert all(math.isclose(math.hypot(p.x, p.y), s.supervisor.switch_range)
               for p in last[CIRCLE].points)
    assert (last[PATH].points[-1].x, last[PATH].points[-1].y) == (0.0, 0.0)
    trail = [(p.x, p.y) for p in last[TRAIL].points]
    assert len(trail) >= 5  # one point per 0.5 m: 5 m travelled at 100 Hz sampled at 20 Hz
    for x, y in trail:
        assert any(math.hypot(x - px, y - py) < 1e-9 for px, py, _ in poses)
    v = last[VEHICLE]
    psi = 2.0 * math.atan2(v.pose.orientation.z, v.pose.orientation.w)
    k = round((pub.sent[-1].markers[TRAIL].header.stamp.sec * 1e9
               + pub.sent[-1].markers[TRAIL].header.stamp.nanosec) / period)
    assert (v.pose.position.x, v.pose.position.y, psi) == pytest.approx(poses[k], abs=1e-9)


def test_scene_bytes_are_the_scene_message():
    """
    Check scene_cdr's bytes decode to scene_markers' array (through rclpy's own CDR).

    Trails of 0, 1, 7 and 2000 points, with and without the vehicle, three frames. Broken on
    purpose once each: the empty texture_resource written as length 0 (rclpy's CDR writes
    length 1 and the NUL) and the arrow's scale (0.8, 0.8, 0.8) for (4.0, 0.8, 0.8) each
    failed it.
    """
    s = Scenario()
    specs = static_specs(s.station, s.supervisor.switch_range)
    rng = random.Random(3)
    fixed = {f: FixedCdr(specs, f) for f in ('station', 'dock', 'x')}
    for n, pose, frame in [(0, None, 'station'), (1, (1.0, 2.0, 0.3), 'station'),
                           (7, (-5.0, 30.0, -2.9), 'dock'), (2000, (3.0, -4.0, math.pi), 'x')]:
        xy = [(rng.uniform(-100, 100), rng.uniform(-100, 100)) for _ in range(n)]
        t_ns = rng.randrange(10 ** 13)
        msg = scene_markers(s.station, s.supervisor.switch_range,
                            [Point(x=x, y=y, z=0.0) for x, y in xy], pose, frame, t_ns)
        raw = scene_cdr(fixed[frame], [v for x, y in xy for v in (x, y, 0.0)], pose, t_ns)
        ref = serialize_message(msg)  # (its padding bytes are not initialised: not compared)
        assert len(raw) == len(ref)
        assert deserialize_message(raw, MarkerArray) == deserialize_message(ref, MarkerArray)
        again = scene_cdr(fixed[frame], [], None, 7)  # the fixed part restamped, not grown
        assert deserialize_message(again, MarkerArray) == deserialize_message(
            serialize_message(scene_markers(s.station, s.supervisor.switch_range, [], None,
                                            frame, 7)), MarkerArray)


def test_pose_of_pair_is_pose_from_fixes_bit_for_bit():
    """
    Check scene.pose_of_pair (the feed's scalar pose) equals pose_from_fixes to the bit.

    Broken on purpose once: with math.atan2/cos/sin instead of numpy's, about 7 % of random
    poses differed in the last bit.
    """
    s = Scenario()
    rng = random.Random(5)
    for _ in range(2000):
        x, y, psi = rng.uniform(-300, 300), rng.uniform(-300, 300), rng.uniform(-4, 4)
        t_l, t_r = transponders_body((x, y), psi, s.station)
        want = tuple(float(v) for v in scene.pose_from_fixes(t_l, t_r, s.station))
        assert scene.pose_of_pair(t_l, t_r, s.station) == want


def test_controller_latches_the_scene_for_a_late_viewer(tmp_path):
    """Check a viewer that joins after the controller started gets the scene (latched)."""
    with ros_graph() as (ctx, add):
        ctrl = add(DockingController(context=ctx, cli_args=[
            '--ros-args', '-p', 'markers_frame:=dock']))
        viewer = add(Node('viewer', context=ctx))
        got = collector(viewer, MarkerArray, 'docking/markers', qos.LATCHED)
        wait_until(lambda: got, 10.0, 'the latched scene')
        ids = [m.id for m in got[0].markers]
        assert ids == [TRANSPONDERS, PATH, CIRCLE, TRAIL]
        assert got[0].markers[0].header.frame_id == 'dock'
        ctrl.destroy_node()


def test_markers_off_publishes_nothing():
    """Check markers_rate_hz 0: no docking/markers publisher at all."""
    with ros_graph() as (ctx, add):
        ctrl = add(DockingController(context=ctx, cli_args=[
            '--ros-args', '-p', 'markers_rate_hz:=0.0']))
        assert ctrl.markers is None
        assert ctrl.count_publishers('docking/markers') == 0


def test_scenario_bag_holds_the_markers(tmp_path):
    """Check docking_scenario's bag records docking/markers, about one per second of sim time."""
    s = load_scenario('paper.yaml', ['sim.t_max=5.0'])
    run_scenario(s, bag=tmp_path / 'bag', domain_id=next_domain_id())
    msgs = read_topics(tmp_path / 'bag', names=['docking/markers'])['docking/markers'].messages
    assert 5 <= len(msgs) <= 7  # the static scene at start, then at t = 0, 1, ..., 5 s
    assert len(msgs[-1].markers) == 5 and len(msgs[-1].markers[TRAIL].points) >= 5
