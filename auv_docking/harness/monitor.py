"""The harness's own node: records the bag, watches the run, and makes its summary."""

import rclpy
import rclpy.clock
from rclpy.node import Node
import rclpy.task

from .topics import GRAPH_TOPICS, REQUIRED
from ..bags.recorder import BagRecorder, deep
from ..ros import qos
from ..ros.convert import header_of_cdr, state_of


class HarnessError(RuntimeError):
    """The graph did not come up, a node failed or the run timed out."""


class Monitor(Node):
    """The harness's node: records, watches docking/state and sim time, starts docking."""

    def __init__(self, context, bag, storage, t_max, tapped: bool = False):
        """
        Make the harness's node; record to bag (None: no bag).

        tapped: the nodes hand their publications to the bag themselves (ros/tap,
        --processes): no topic is recorded over DDS.
        """
        super().__init__('docking_harness', context=context)
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_srvs.srv import Trigger
        self.t_max = t_max
        self.state = None
        self.n_state = 0
        self.sim_t = 0.0
        self._sim_ns = 0
        self.ended = False
        self.recorder = None
        self.graph = None
        self.finished = rclpy.task.Future()
        self.tapped = tapped and bag is not None
        if bag is not None:
            self.recorder = BagRecorder(self, bag, storage, clock_ns=self.sim_ns,
                                        sequence_gaps=False)
        if bag is not None and not self.tapped:
            for topic, (type_name, q) in GRAPH_TOPICS.items():
                # a deep reader queue: a harness that falls behind loses no message
                self.recorder.add_topic(topic, type_name, deep(q), offered=[q])
            self.recorder.on_write = self._on_recorded
        self.create_subscription(DiagnosticStatus, 'docking/state', self.on_state, qos.LATCHED)
        self.start_client = self.create_client(Trigger, 'docking/start')
        from lifecycle_msgs.srv import ChangeState, GetState
        self.lifecycle = self.create_client(ChangeState, 'docking_controller/change_state')
        self.lifecycle_state = self.create_client(GetState, 'docking_controller/get_state')

    def on_state(self, msg):
        """Take a docking/state message; the run ends at docked or aborted."""
        self.state = state_of(msg)
        self.n_state += 1
        if msg.message in ('docked', 'aborted'):  # a fault is not the end: it may clear
            self.ended = True
        self._update()

    def sim_ns(self) -> int:
        """Return the latest sim time [ns] (bag timestamps follow sim time)."""
        return self._sim_ns

    def on_sim_time(self, t_ns: int):
        """Take the sim time [ns] of the plant's latest odometry."""
        self._sim_ns = t_ns
        self.sim_t = t_ns * 1e-9
        if self.sim_t >= self.t_max - 1e-9:
            self.ended = True
            self._update()

    def watch(self, graph):
        """Complete self.finished when the run is done or a node process dies."""
        self.graph = graph
        self.create_timer(1.0, self._check_graph,
                          clock=rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME))

    def time_out_after(self, seconds: float, message):
        """Fail self.finished with HarnessError(message()) after `seconds` wall seconds."""
        clock = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)

        def fire():
            if not self.finished.done():
                self.finished.set_exception(HarnessError(message()))
        self.create_timer(max(seconds, 1e-3), fire, clock=clock)

    def _check_graph(self):
        msg = self.graph.dead() if self.graph is not None else None
        if msg and not self.finished.done():
            self.finished.set_exception(HarnessError(msg))

    def _on_recorded(self, topic: str):
        if topic == 'docking/state':
            self._update()

    def _update(self):
        if self.done and not self.finished.done():
            self.finished.set_result(True)

    @property
    def done(self) -> bool:
        """Tell whether the run ended and the bag holds every state message seen."""
        if not self.ended:
            return False
        # tapped: every publication is in the bag once the node processes have exited
        return self.recorder is None or self.tapped or \
            self.recorder.counts.get('docking/state', 0) >= self.n_state

    def graph_ready(self) -> bool:
        """Tell whether every REQUIRED topic is matched and docking/start is served."""
        for topic, n_pub, n_sub in REQUIRED:
            extra = 1 if self.recorder is not None and not self.tapped else 0
            if (self.count_publishers(topic) < n_pub
                    or self.count_subscribers(topic) < n_sub + extra):
                return False
        return self.start_client.service_is_ready()


class Live:
    """What the summary needs, kept raw while the run goes and decoded at the end."""

    def __init__(self, node):
        """Subscribe node to sim/odom and docking/errors as raw bytes."""
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState
        self.node = node
        self.odom_raw = None
        self.errors_raw = []
        self.subs = (
            node.create_subscription(Odometry, 'sim/odom', self.on_odom, qos.MONITOR, raw=True),
            node.create_subscription(JointState, 'docking/errors', self.errors_raw.append,
                                     qos.MONITOR, raw=True))

    def matched(self) -> bool:
        """Tell whether both subscriptions have matched their publisher."""
        return all(sub.get_publisher_count() >= 1 for sub in self.subs)

    def on_odom(self, raw):
        """Keep the plant's latest odometry (CDR bytes) and hand its stamp to the monitor."""
        self.odom_raw = raw
        self.node.on_sim_time(header_of_cdr(raw))

    def odom(self):
        """Return the last odometry message, or None."""
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message
        return deserialize_message(self.odom_raw, Odometry) if self.odom_raw else None

    def peaks(self):
        """Return the peak |commanded| tau per axis over the run (before saturation)."""
        return error_peaks(self.errors_raw)


def error_peaks(errors_raw) -> dict:
    """
    Return the peak |tau_*_cmd| per axis of docking/errors messages (JointState CDR bytes).

    Bytes with the first message's layout (the controller's ros/cdr.NamedValues: same
    frame_id and names, zero padding) are read at the values' offsets; any other message
    is decoded by rclpy.
    """
    import struct
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from ..ros.cdr import NamedValues
    peak = {'tau_u': 0.0, 'tau_v': 0.0, 'tau_w': 0.0}
    if not errors_raw:
        return peak
    first = deserialize_message(errors_raw[0], JointState)
    names = list(first.name)
    idx = {k: names.index(k + '_cmd') for k in peak}
    layout = NamedValues(names, first.header.frame_id)
    head, off, size = bytes(layout.buf[12:layout.offset]), layout.offset, len(layout.buf)
    at = [(k, off + 8 * i) for k, i in idx.items()]
    double = struct.Struct('<d').unpack_from
    for raw in errors_raw:
        if len(raw) == size and raw[12:off] == head:  # (after the encapsulation and stamp)
            for k, o in at:
                peak[k] = max(peak[k], abs(double(raw, o)[0]))
            continue
        msg = deserialize_message(raw, JointState)
        for k in peak:
            peak[k] = max(peak[k], abs(msg.position[list(msg.name).index(k + '_cmd')]))
    return peak


def summary(monitor, live, scenario, wall_s: float) -> dict:
    """Return the run's summary: stage, times, final errors, peak commands, wall time, rtf."""
    from ..core.sim.simulate import final_errors
    from ..ros.convert import odom_of
    st = monitor.state or {}

    def num(key):
        v = st.get(key)
        return float(v) if v not in (None, '') else None
    odom = live.odom()
    x = odom_of(odom) if odom is not None else None
    t_end = odom.header.stamp.sec + odom.header.stamp.nanosec * 1e-9 if odom else 0.0
    return {
        't_switch': num('t_switch'), 't_dock': num('t_dock'),
        'docked': st.get('stage') == 'docked', 'stage': st.get('stage'),
        't_end': t_end,
        'final': final_errors(x, scenario) if x is not None else None,
        'peak': live.peaks(), 'wall_time_s': wall_s,
        'rtf': t_end / wall_s if wall_s > 0 else None, 'steps': len(live.errors_raw),
    }
