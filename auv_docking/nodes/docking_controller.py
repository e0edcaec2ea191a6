"""
docking_controller: the two-stage docking law as a node.

usbl/left, usbl/right, nav/twist -> core.onboard.runtime.ControllerRuntime (input checks, fix
tracking, the law) -> cmd/wrench; publishes docking/state (latched), docking/errors and
/diagnostics; services docking/start and docking/abort. On a vehicle it runs on a timer
at the control rate (node clock); in a lockstep simulation (`lockstep: true`) it steps
once per plant step, when ros.lockstep.Lockstep finds the step's inputs in.
With the current estimator on (estimator.enabled, core.laws.current) it also publishes
docking/current, geometry_msgs/Vector3Stamped in frame `station` (origin at the dock,
x from the right to the left transponder = cross-track, y away from the dock along the
approach path, z = 0) [m/s], and current_x, current_y in docking/errors and /diagnostics.
A decline (stage `declined`, reason current_exceeds_authority) is reported as WARN.
The plant's current.* never reaches the law (core.onboard.runtime.controller_scenario).
"""

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.clock import Clock as RclClock, ClockType
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from .options import CONTROLLER_READS, ControllerOptions
from ..core.laws.supervisor import ACTIVE, Stage
from ..core.onboard.controller import current_estimate
from ..core.onboard.runtime import ControllerRuntime, ERROR_NAMES, SAFE_WRENCH
from ..ros import cdr, convert, qos
from ..ros.diagnostics import Health
from ..ros.events import state_events
from ..ros.lockstep import Lockstep, RESEND
from ..ros.managed import ManagedNode, raw_publish
from ..ros.markers import MarkerFeed
from ..ros.params import declare_scenario
from ..ros.run import run_node

CURRENT_FRAME = 'station'  # docking/current: see the module docstring
CMD_CHECK_S = 1.0  # [s] how often the publishers of cmd/wrench are counted


class DockingController(ManagedNode):
    """
    Thin lifecycle node around core.onboard.runtime.ControllerRuntime (checks, tracking, the law).

    configure: the parameters read and validated, the runtime, publishers and
    subscriptions made; activate: commands and errors published (autostart starts the
    docking); deactivate: one zero wrench, then quiet (the stage is kept); cleanup and
    shutdown: all released. docking/state, /diagnostics and the docking/start and
    docking/abort services are there in every state (the services refuse unless active).
    docking/state follows every transition: the stage while active, else the lifecycle
    state (inactive, unconfigured, finalized) with the stage it latched; its writer
    offers a liveliness lease (qos.STATE), so a subscriber sees the node stop.
    """

    def __init__(self, **kwargs):
        super().__init__('docking_controller', **kwargs)
        self.scenario = self.opts = self.rt = self.gate = self.markers = self.timer = None
        self.published = None  # (stage, faults) last published on docking/state
        self.health = Health(self, 'controller')
        self.health.set_status(DiagnosticStatus.WARN, 'unconfigured')
        self.state_pub = self.create_publisher(DiagnosticStatus, 'docking/state', qos.STATE)
        self.create_service(Trigger, 'docking/start', self.on_start)
        self.create_service(Trigger, 'docking/abort', self.on_abort)
        self.start()

    def configure(self):
        """Read and validate the parameters; make the runtime, publishers, subscriptions."""
        if self.scenario is None:  # read-only parameters: declared once, kept on cleanup
            self.scenario, self.opts = declare_scenario(self, ControllerOptions,
                                                        reads=CONTROLLER_READS)
        s, o, own = self.scenario, self.opts, self.own
        self.period = 1.0 / s.sim.control_rate_hz  # [s]
        self.period_ns = int(round(self.period * 1e9))
        self.estimating = s.estimator.enabled  # docking/current published
        self.frame = s.safety.frame_id  # of the inputs taken and the commands sent
        self.rt = ControllerRuntime(s)
        self.gate = Lockstep() if o.lockstep else None  # when a lockstep step runs
        self.last_t = None
        self.last_cmd = None
        self.err_cdr = cdr.NamedValues(ERROR_NAMES)  # docking/errors as bytes, names fixed
        # commands and errors only while active (lifecycle publishers)
        self.cmd_pub = own(self.create_lifecycle_publisher(WrenchStamped, 'cmd/wrench',
                                                           qos.COMMAND))
        self.err_pub = own(self.create_lifecycle_publisher(JointState, 'docking/errors',
                                                           qos.MONITOR))
        # docking/current: published with the estimator on only (made always, so that the
        # node's interface does not depend on a parameter)
        self.current_pub = own(self.create_lifecycle_publisher(
            Vector3Stamped, 'docking/current', qos.MONITOR))
        # A step publishes its CDR bytes through ros/managed.raw_publish: control() runs
        # only while active, when these are enabled.
        self.send_cmd, self.send_err, self.send_current = (
            raw_publish(p) for p in (self.cmd_pub, self.err_pub, self.current_pub))
        # Inputs are taken as CDR bytes, decoded by ros/cdr (docs/design.md, "Messages as
        # bytes"); a malformed message is counted and dropped.
        for side in ('left', 'right'):
            own(self.create_subscription(PointStamped, f'usbl/{side}',
                                         lambda raw, side=side: self.on_fix(side, raw),
                                         qos.SENSOR, raw=True))
        own(self.create_subscription(TwistStamped, 'nav/twist', self.on_twist, qos.SENSOR,
                                     raw=True))
        if o.lockstep:
            own(self.create_subscription(Header, 'sim/usbl_ready', self.on_ready,
                                         qos.RELIABLE, raw=True))
        self.markers = self.make_markers()
        self.cmd_publishers = 1  # ours; more: another writer commands the thrusters
        own(self.create_timer(CMD_CHECK_S, self.check_cmd_publishers,
                              clock=RclClock(clock_type=ClockType.STEADY_TIME)))
        self.announce({'mode': s.approach.mode, 'V_d': f'{s.stage1.V_d:g} m/s',
                       'switch_range': f'{s.supervisor.switch_range:g} m',
                       'dock_range': f'{s.supervisor.dock_range:g} m',
                       'control rate': f'{s.sim.control_rate_hz:g} Hz',
                       'frame': self.frame, 'lockstep': o.lockstep, 'autostart': o.autostart})
        self.publish_state()

    def activate(self):
        """Publish commands: on the timer (vehicle) or the lockstep gate; autostart starts."""
        if not self.opts.lockstep:
            self.timer = self.own(self.create_timer(self.period, self.on_timer))
        self.publish_state()  # the stage again (it said inactive)
        if self.opts.autostart and self.rt.stage == Stage.IDLE:
            self.rt.start(self.now_s())
            self.publish_state()

    def deactivate(self):
        """Send one zero wrench if docking, stop the timer: quiet until activated again."""
        if self.rt.stage in ACTIVE:
            self.cmd_pub.publish(convert.wrench_cdr(SAFE_WRENCH, self.stamp_ns(), self.frame))
        if self.timer is not None:
            self.disown(self.timer)
            self.timer = None

    def release(self):
        """Destroy the publishers, subscriptions and timer; drop the runtime."""
        self.release_owned()
        self.rt = self.gate = self.markers = self.timer = None
        self.published = None
        self.health.set_status(DiagnosticStatus.WARN, 'unconfigured')

    def stamp_ns(self) -> int:
        """Return the stamp of an unscheduled command: the last step's (lockstep), or now."""
        if self.gate and self.last_t is not None:
            return int(round(self.last_t * 1e9))
        return self.get_clock().now().nanoseconds

    def tap_time_ns(self) -> int:
        """Return the log time [ns] of a message published now (ros/tap): lockstep, the step's."""
        if self.gate is None and self.opts is not None:
            return self.get_clock().now().nanoseconds
        last_t = getattr(self, 'last_t', None)  # [s] none before configure
        return int(round(last_t * 1e9)) if last_t is not None else 0

    def make_markers(self):
        """Return the docking/markers feed (the static scene published at once), or None."""
        o = self.opts
        if o.markers_rate_hz <= 0.0:
            return None
        pub = self.own(self.create_publisher(MarkerArray, 'docking/markers', qos.LATCHED))
        feed = MarkerFeed(pub, self.scenario, o.markers_rate_hz, o.markers_frame)
        feed.publish(0 if o.lockstep else self.get_clock().now().nanoseconds)
        return feed

    @property
    def cs(self):
        """Return the pure controller state."""
        return self.rt.cs

    def now_s(self) -> float:
        """Return the time [s]: the node clock, or in lockstep the latest input stamp."""
        if self.gate:
            return self.gate.latest_ns() * 1e-9
        return self.get_clock().now().nanoseconds * 1e-9

    def on_fix(self, side: str, raw: bytes):
        """Hand a fix (PointStamped bytes) to the runtime; count a rejection."""
        try:
            t_ns, (x, y), frame = convert.point_of_cdr(raw)
        except ValueError:
            self.health.count(f'rejected_{side}_malformed')
            return
        why = self.rt.on_fix(side, t_ns * 1e-9, x, y, frame, now=self.input_now_s())
        if why is not None:
            self.health.count(f'rejected_{side}_{why}')
        if self.gate and why != 'stamp_ahead':  # a stamp from the future is no step's input
            self.run(self.gate.on_fix(side, t_ns))

    def on_twist(self, raw: bytes):
        """Hand a velocity (TwistStamped bytes) to the runtime; run a waiting lockstep step."""
        try:
            t_ns, (u, v, w), frame = convert.twist_of_cdr(raw)
        except ValueError:
            self.health.count('rejected_twist_malformed')
            return
        why = self.rt.on_twist(t_ns * 1e-9, u, v, w, frame, now=self.input_now_s())
        if why is not None:
            self.health.count(f'rejected_twist_{why}')
        if self.gate and why != 'stamp_ahead':
            self.run(self.gate.on_twist(t_ns))

    def input_now_s(self) -> float:
        """
        Return the time [s] input stamps may not run ahead of (safety.max_stamp_ahead).

        The node clock; in lockstep the step being computed: the pending marker's, else
        the one after the last step run (the plant sends step k + 1 only after command k).
        """
        if not self.gate:  # the clock's handle, without a Time object (docs/design.md)
            h = self.get_clock().handle
            with h:
                return h.get_now().nanoseconds * 1e-9
        return self.gate.horizon_ns(self.period_ns) * 1e-9

    def run(self, due):
        """Lockstep: run the step the gate found due (a stamp [ns]); resend on RESEND."""
        if due == RESEND:
            self.cmd_pub.publish(self.last_cmd)
        elif due is not None:
            self.control(due)

    def on_ready(self, raw: bytes):
        """Lockstep: hand the USBL simulator's end-of-step marker to the gate."""
        try:
            t_ns, _, listed = cdr.HEADER.unpack_framed(raw)
        except ValueError:
            self.health.count('rejected_ready_malformed')
            return
        if t_ns * 1e-9 > self.input_now_s() + self.scenario.safety.max_stamp_ahead:
            self.health.count('rejected_ready_stamp_ahead')
            return
        self.run(self.gate.on_ready(t_ns, listed))

    def on_timer(self):
        """Real time: step at the node clock."""
        self.control(self.get_clock().now().nanoseconds)

    def control(self, t_ns: int):
        """Run one controller step at time t_ns and publish its outputs."""
        if not self.active or self.rt.stage not in ACTIVE:
            return
        t = t_ns * 1e-9
        dt = self.period if self.last_t is None else min(max(t - self.last_t, 0.0),
                                                         5.0 * self.period)
        self.last_t = t
        res = self.rt.step(t, dt or self.period)
        if self.gate:
            self.gate.ran(t_ns)
        self.last_cmd = convert.wrench_cdr(res.tau, t_ns, self.frame)
        self.send_cmd(self.last_cmd)  # (active: see raw_publish)
        if res.out is not None:
            self.send_err(self.err_cdr.pack(t_ns, res.errors()))
            if self.estimating:
                self.send_current(convert.vector3_cdr(res.current(), t_ns, CURRENT_FRAME))
        if (self.rt.stage, res.faults) != self.published:
            self.publish_state()
        mk = self.markers
        if mk is not None and t_ns >= mk.next_trail_ns:  # its own first test, without a call
            mk.on_step(t_ns, res.measurement)

    def on_deactivate(self, state):
        """Active -> inactive: as ManagedNode, then docking/state says inactive."""
        ret = super().on_deactivate(state)
        self.publish_state()
        return ret

    def on_cleanup(self, state):
        """Inactive -> unconfigured: released; docking/state says unconfigured."""
        was = self.rt.stage if self.rt is not None else None
        ret = super().on_cleanup(state)
        self.publish_lifecycle('unconfigured', was)
        return ret

    def on_shutdown(self, state):
        """Any -> finalized: released; docking/state says finalized (its last message)."""
        was = self.rt.stage if self.rt is not None else None
        ret = super().on_shutdown(state)
        self.publish_lifecycle('finalized', was)
        return ret

    def publish_lifecycle(self, label: str, was):
        """Publish docking/state of a node without a runtime: unconfigured or finalized."""
        latched = was.value if was is not None else ''
        reason = f'lifecycle {label}: no commands' + (f' ({latched} was latched)'
                                                      if latched else '')
        self.state_pub.publish(convert.state_msg(label, reason, {
            'latched_stage': latched, 'fault': '', 'lifecycle': label}))
        self.health.set_status(DiagnosticStatus.WARN, label, reason=reason)

    def check_cmd_publishers(self):
        """
        WARN on /diagnostics (cmd_publishers) while cmd/wrench has another publisher.

        Another controller on the domain, a replayed bag, a teleoperation node: the
        thrusters would take two commands. A steady-clock timer, every CMD_CHECK_S.
        """
        n = self.count_publishers(self.cmd_pub.topic_name)
        if n != self.cmd_publishers and n > 1:
            self.get_logger().warning(f'{self.cmd_pub.topic_name} has {n} publishers: '
                                      f'another node commands the thrusters too')
        self.cmd_publishers = n
        self.health.values['cmd_publishers'] = n
        if n > 1 and self.health.level < DiagnosticStatus.WARN:
            self.health.set_status(DiagnosticStatus.WARN, f'{self.health.message}; '
                                   f'{n} publishers on {self.cmd_pub.topic_name}')

    def publish_state(self):
        """Publish docking/state (latched): the stage, 'fault', or 'inactive' (lifecycle)."""
        sup = self.cs.sup
        active = self.active
        faults = self.rt.faults if active and sup.stage in ACTIVE else ()
        if active:
            prev, self.published = self.published, (sup.stage, faults)
            # logged only on a change of stage or faults, never per step
            self.log(state_events(prev and (prev[0].value, prev[1]), (
                sup.stage.value, faults, {'reason': sup.reason, 't_dock': sup.t_dock,
                                          't': self.now_s()})))
        shown = Stage.FAULT if faults else sup.stage if active else 'inactive'
        reason = ('safe wrench: ' + ', '.join(faults) if faults else sup.reason if active
                  else f'lifecycle inactive: no commands ({sup.stage.value} latched)')
        self.state_pub.publish(convert.state_msg(shown, reason, {
            'latched_stage': sup.stage.value, 'fault': ','.join(faults),
            'lifecycle': 'active' if active else 'inactive',
            't_start': sup.t_start, 't_switch': sup.t_switch, 't_dock': sup.t_dock}))
        level = (DiagnosticStatus.ERROR if faults else
                 DiagnosticStatus.WARN if not active or sup.stage in (Stage.ABORTED,
                                                                      Stage.DECLINED)
                 or self.cmd_publishers > 1 else DiagnosticStatus.OK)
        extra = {}
        if self.scenario.estimator.enabled:
            c = current_estimate(self.cs)
            extra = {'current_x': c[0], 'current_y': c[1]}
        self.health.set_status(level, getattr(shown, 'value', shown), reason=reason,
                               **self.rt.counts, **extra)

    def refuse_inactive(self, response):
        """Return response refused ('not active: <state>') unless active, else None."""
        if self.active:
            return None
        response.success = False
        response.message = f'not active: {"inactive" if self.configured else "unconfigured"}'
        return response

    def on_start(self, request, response):
        """docking/start: idle -> stage 1 (homing in mode anywhere); only when active."""
        if self.refuse_inactive(response):
            return response
        if not self.rt.start(self.now_s()):
            response.success, response.message = False, f'not idle: {self.rt.stage.value}'
            return response
        self.publish_state()
        response.success, response.message = True, self.rt.stage.value
        return response

    def on_abort(self, request, response):
        """docking/abort: stop commanding (one zero wrench), state aborted; only when active."""
        if self.refuse_inactive(response):
            return response
        was = self.rt.stage
        self.rt.abort(self.now_s(), 'docking/abort called')
        if was in ACTIVE:
            self.cmd_pub.publish(convert.wrench_cdr(SAFE_WRENCH, self.stamp_ns(), self.frame))
        self.publish_state()
        response.success = self.rt.stage == Stage.ABORTED
        response.message = self.rt.stage.value
        return response


def main(args=None):
    """Run docking_controller, or print its --help (nodes/main.py) without starting ROS."""
    from .main import run_or_help
    return run_or_help('docking_controller', lambda: run_node(DockingController, args), args)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
