"""
usbl_simulator: transponder fixes in the body frame from the ground truth (Sec. 2.1, 2.3).

sim/odom -> usbl/left, usbl/right (PointStamped, base_link, stamp = measurement time)
through the sensor model of core.models.usbl_sim, the one the offline simulator uses: the
paper's ideal sensor (usbl.rate_hz = 0, Section 4's seeded noise), or a real one with
pings, sequential interrogation, acoustic delay, dropouts and wild points. In lockstep
it then sends sim/usbl_ready with the step's stamp, so the controller steps on complete
inputs.
"""

from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Header

from .options import USBL_SIM_READS, UsblSimOptions
from ..core.models.usbl_sim import UsblSimulator as UsblModel
from ..ros import cdr, convert, qos
from ..ros.diagnostics import Health
from ..ros.lockstep import listed_fixes
from ..ros.managed import raw_publish
from ..ros.params import declare_scenario
from ..ros.run import run_node


class UsblSimulator(Node):
    """Simulated USBL: fixes of both transponders at every odometry message."""

    def __init__(self, **kwargs):
        super().__init__('usbl_simulator', **kwargs)
        self.scenario, self.opts = declare_scenario(self, UsblSimOptions, reads=USBL_SIM_READS)
        self.model = UsblModel(self.scenario)
        self.prev = None  # (t [s], pose) of the previous odometry
        self.t_ns = 0  # [ns] stamp of the latest odometry: the step worked on (ros/tap)
        self.left_pub = self.create_publisher(PointStamped, 'usbl/left', qos.SENSOR)
        self.right_pub = self.create_publisher(PointStamped, 'usbl/right', qos.SENSOR)
        self.ready_pub = self.create_publisher(Header, 'sim/usbl_ready', qos.RELIABLE)
        self.send = {'left': raw_publish(self.left_pub), 'right': raw_publish(self.right_pub),
                     'ready': raw_publish(self.ready_pub)}
        # CDR bytes in and out (ros/cdr; docs/design.md, "Messages as bytes")
        self.create_subscription(Odometry, 'sim/odom', self.on_odom, qos.RELIABLE, raw=True)
        self.health = Health(self, 'usbl simulator')

    def tap_time_ns(self) -> int:
        """Return the log time [ns] of a message published now (ros/tap): the step's."""
        return self.t_ns

    def on_odom(self, raw: bytes):
        """Publish the fixes due at this pose's time (core.models.usbl_sim), then the marker."""
        try:
            t_ns, x = convert.odom_of_cdr(raw)
        except ValueError:
            self.health.count('malformed_odometry')
            return
        t = t_ns * 1e-9
        self.t_ns = t_ns
        if self.prev is not None and t <= self.prev[0]:  # a resent step: same fixes again
            fixes = self.last_fixes if t == self.prev[0] else []
        else:
            t0, x0 = self.prev if self.prev is not None else (t, x)
            fixes = self.model.fixes(t0, x0, t, x)
            self.prev, self.last_fixes = (t, x), fixes
        frame = self.scenario.safety.frame_id
        sent = [(f.side, int(round(f.t_stamp * 1e9))) for f in fixes]  # [(side, stamp [ns])]
        send = self.send
        for f, (side, stamp) in zip(fixes, sent):
            send[side](convert.point_cdr(f.p, stamp, frame))
        self.health.count('fixes', len(fixes))
        if self.opts.lockstep:  # frame_id lists what was sent, so the controller waits for it
            send['ready'](cdr.pack_header(t_ns, listed_fixes(sent)))


def main(args=None):
    """Run usbl_simulator, or print its --help (nodes/main.py) without starting ROS."""
    from .main import run_or_help
    return run_or_help('usbl_simulator', lambda: run_node(UsblSimulator, args), args)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
