"""
plant_simulator: the vehicle of eqs. (1)/(3), its wrench within its own thrust limits, on sim time.

The plant's vehicle and actuation.tau_*_max are its own: a plant_simulator block may give
them (the truth), the controller keeping the nominal model of `/**`.

Publishes nav/twist (measured body velocity, Section 4 noise), sim/odom (ground truth)
and, in lockstep, /clock. Lockstep: step k publishes odom, twist and /clock for t_k,
then waits for the cmd/wrench stamped t_k and integrates one control period with RK4
substeps of sim.dt (command held). It starts when docking/state becomes active and
stops at docked/aborted or sim.t_max. Real-time mode: a wall-clock timer, latest command.
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from .options import PLANT_READS, PlantOptions
from ..core.laws.actuation import limits, saturate
from ..core.models.ocean import current_at, is_steady
from ..core.models.usbl import measure, noise_row, noise_table
from ..core.models.vehicle import rk4_plant
from ..ros import convert, qos
from ..ros.diagnostics import Health
from ..ros.managed import raw_publish
from ..ros.params import declare_scenario
from ..ros.run import run_node

ACTIVE_STAGES = ('homing', 'stage1', 'stage2', 'declined', 'fault')  # fault: latched
RETRANSMIT_S = 0.5  # [s] wall time without progress before a lockstep step is resent


class PlantSimulator(Node):
    """The simulated vehicle; owns sim time in lockstep."""

    def __init__(self, **kwargs):
        super().__init__('plant_simulator', **kwargs)
        self.scenario, self.opts = declare_scenario(self, PlantOptions, reads=PLANT_READS)
        s = self.scenario
        i = s.initial
        self.x = (i.x, i.y, math.radians(i.yaw_deg), i.u, i.v, i.w)  # [m, m, rad, m/s, m/s, rad/s]
        rate = s.sim.control_rate_hz  # [Hz] one step per control period
        self.period_ns = int(round(1e9 / rate))
        self.n_sub = max(1, int(round(1.0 / (rate * s.sim.dt))))
        self.k = 0
        self.tau = (0.0, 0.0, 0.0)
        self.noise = noise_table(s.noise, s.sim.t_max)
        c = s.current  # a steady current (no rotation, no tide) is current_at's for any t
        self.steady_current = current_at(c, 0.0) if is_steady(c) else None
        self.running = False
        self.finished = False
        self.waiting_cmd = False
        # Outputs are published and the command taken as CDR bytes (ros/cdr;
        # docs/design.md, "Messages as bytes").
        self.odom_pub = self.create_publisher(Odometry, 'sim/odom', qos.RELIABLE)
        self.twist_pub = self.create_publisher(TwistStamped, 'nav/twist', qos.SENSOR)
        self.clock_pub = self.create_publisher(Clock, '/clock', qos.CLOCK)
        self.send_odom, self.send_twist, self.send_clock = (
            raw_publish(p) for p in (self.odom_pub, self.twist_pub, self.clock_pub))
        self.create_subscription(WrenchStamped, 'cmd/wrench', self.on_cmd, qos.COMMAND,
                                 raw=True)
        self.create_subscription(DiagnosticStatus, 'docking/state', self.on_state,
                                 qos.LATCHED)
        self.health = Health(self, 'plant')
        if self.opts.lockstep:
            self.publish_clock()
            # Lockstep is event driven; a lost message would stall it. A steady-clock
            # watchdog resends the current step's outputs (every node ignores repeats).
            self.k_seen = -1
            self.create_timer(RETRANSMIT_S, self.on_watchdog,
                              clock=RclClock(clock_type=ClockType.STEADY_TIME))
        else:
            self.create_timer(self.period_ns * 1e-9, self.on_timer)

    @property
    def t_ns(self) -> int:
        """Return the current sim time [ns]."""
        return self.k * self.period_ns

    def tap_time_ns(self) -> int:
        """Return the log time [ns] of a message published now (ros/tap): the step's."""
        return self.t_ns

    def publish_clock(self):
        """Publish /clock at the current step."""
        self.send_clock(convert.clock_cdr(self.t_ns))

    def publish_sensors(self, twist_too: bool):
        """
        Publish the odometry, then the measured twist.

        Odometry first: the USBL simulator's fixes, computed from it, are the controller's
        last inputs of a step; the twist goes straight to the controller and comes earlier.
        """
        s = self.scenario
        self.send_odom(convert.odom_cdr(self.x, self.t_ns, s.safety.frame_id))
        t = self.t_ns * 1e-9
        if twist_too:
            nz = noise_row(self.noise, t, s.noise.rate_hz) if s.noise.enabled else None
            m = measure(self.x, s, nz, t)
            self.send_twist(convert.twist_cdr(m.u, m.v, m.w, self.t_ns, s.safety.frame_id))

    def begin_step(self):
        """Lockstep: publish the current step's odom, twist and clock; wait for the command."""
        if self.t_ns * 1e-9 > self.scenario.sim.t_max + 1e-9:
            self.finish('t_max reached')
            return
        self.publish_sensors(twist_too=True)
        self.publish_clock()
        self.waiting_cmd = True

    def on_watchdog(self):
        """Resend the current step's outputs if lockstep made no progress."""
        stalled = self.k == self.k_seen and self.waiting_cmd
        self.k_seen = self.k
        if stalled:
            self.health.count('retransmissions')
            self.publish_sensors(twist_too=True)
            self.publish_clock()

    def on_cmd(self, raw: bytes):
        """Take the command (CDR bytes); in lockstep, the one for this step advances the plant."""
        try:
            t_ns, tau = convert.wrench_of_cdr(raw)
        except ValueError:
            self.health.count('malformed_commands')
            return
        if not self.opts.lockstep:
            self.tau = tau
            return
        if not self.waiting_cmd or t_ns != self.t_ns:
            self.health.count('stale_commands')
            return
        self.waiting_cmd = False
        self.tau = tau
        self.advance()
        if self.running:
            self.begin_step()

    def advance(self):
        """Integrate one control period with the held command."""
        s = self.scenario
        h = self.period_ns * 1e-9 / self.n_sub
        t = self.t_ns * 1e-9
        x = self.x
        tau = saturate(self.tau, limits(s.actuation))  # its thrusters' own limits
        cur = self.steady_current
        if cur is not None:  # (hoisted: the same floats as current_at at each substep)
            for _ in range(self.n_sub):
                x = rk4_plant(x, tau, h, s, cur)
        else:
            for i in range(self.n_sub):  # the current held over each substep (core.sim.simulate)
                x = rk4_plant(x, tau, h, s, current_at(s.current, t + i * h))
        self.x = x
        self.k += 1

    def on_state(self, msg: DiagnosticStatus):
        """Start stepping when docking becomes active; stop when it ends (not inactive)."""
        if msg.message == 'inactive':  # the controller's lifecycle: its stage is kept
            return
        active = msg.message in ACTIVE_STAGES
        if active and not self.running and not self.finished:
            self.running = True
            if self.opts.lockstep:
                self.begin_step()
        elif not active and self.running:
            self.finish(msg.message)

    def finish(self, why: str):
        """Stop stepping; publish the final state once more."""
        self.running = False
        self.finished = True
        self.waiting_cmd = False
        self.publish_sensors(twist_too=True)
        self.health.set_status(DiagnosticStatus.OK, f'stopped: {why}', t=self.t_ns * 1e-9)

    def on_timer(self):
        """Real time: integrate with the latest command and publish."""
        if self.running:
            self.advance()
        self.publish_sensors(twist_too=True)


def main(args=None):
    """Run plant_simulator, or print its --help (nodes/main.py) without starting ROS."""
    from .main import run_or_help
    return run_or_help('plant_simulator', lambda: run_node(PlantSimulator, args), args)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
