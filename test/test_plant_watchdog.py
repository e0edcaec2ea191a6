"""The plant simulator's lockstep watchdog: a step stalled 0.5 s is resent, then it moves on."""

import os
import time

from auv_docking.nodes.plant_simulator import PlantSimulator, RETRANSMIT_S
from auv_docking.ros import convert, qos
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_util import collector, next_domain_id, ros_graph, wait_until

os.environ.setdefault('ROS_LOG_DIR', '/tmp/roslog_plant')


def _ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_a_stalled_step_is_resent_by_the_watchdog_and_a_command_moves_on():
    """
    Check the 0.5 s resend watchdog of lockstep.

    Step 0's twist is published once at the start; with no command it is published
    again (same stamp) by the steady-clock watchdog after 0.5 to 1 s (two ticks: one
    to see no progress, one to resend), and counted as a retransmission; the command
    stamped 0 then advances the plant to step 1, whose twist comes once. Broken on
    purpose once: the watchdog's resend dropped (on_watchdog only counting): no
    second twist at stamp 0 and the test failed; `stalled` ignoring waiting_cmd: the
    test still passed, as a stalled step is always one waiting for its command.
    """
    assert RETRANSMIT_S == 0.5
    with ros_graph(next_domain_id()) as (ctx, add):
        probe = add(Node('probe', context=ctx))
        twists = collector(probe, TwistStamped, 'nav/twist', qos.SENSOR)
        seen = []  # (receive time [s], stamp [ns])
        probe.create_subscription(TwistStamped, 'nav/twist',
                                  lambda m: seen.append((time.monotonic(), _ns(m))),
                                  qos.SENSOR)
        state = probe.create_publisher(DiagnosticStatus, 'docking/state', qos.LATCHED)
        cmd = probe.create_publisher(WrenchStamped, 'cmd/wrench', qos.COMMAND)
        plant = add(PlantSimulator(context=ctx, parameter_overrides=[
            Parameter('lockstep', value=True)]))
        wait_until(lambda: plant.twist_pub.get_subscription_count() >= 2
                   and cmd.get_subscription_count() >= 1
                   and state.get_subscription_count() >= 1, 10.0, 'matched')
        from auv_docking.core.laws.supervisor import Stage
        state.publish(convert.state_msg(Stage.STAGE1, 'started', {}))
        wait_until(lambda: len(seen) >= 1, 10.0, 'step 0 twist')
        wait_until(lambda: len(seen) >= 2, 10.0, 'step 0 resent')
        (t0, k0), (t1, k1) = seen[:2]
        assert k0 == k1 == 0 and plant.k == 0
        assert 0.5 * RETRANSMIT_S <= t1 - t0 <= 2.0 * RETRANSMIT_S + 1.0, t1 - t0
        assert plant.health.counts['retransmissions'] >= 1
        n_before = len(seen)
        msg = WrenchStamped()
        msg.wrench.force.x = 10.0
        cmd.publish(msg)  # stamped 0: the command of step 0
        period = plant.period_ns
        wait_until(lambda: any(k == period for _, k in seen), 10.0, 'step 1 twist')
        assert plant.k >= 1 and plant.tau[0] == 10.0
        assert all(k in (0, period) for _, k in seen[n_before:])
        assert len(twists) == len(seen)
