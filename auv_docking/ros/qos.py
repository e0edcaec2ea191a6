"""QoS profiles, chosen per topic (see DESIGN.md)."""

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy,
                       qos_profile_sensor_data, QoSProfile, ReliabilityPolicy)

#: USBL fixes and navigation velocities: sensor data (best effort, keep last 5).
SENSOR = qos_profile_sensor_data
#: Lockstep simulation topics must not lose a message: reliable, keep last 10.
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: Wrench commands: reliable, a short queue (a stale command is worse than none).
COMMAND = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: docking/state: latched, so a late subscriber sees the current stage.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The controller's docking/state writer: LATCHED with a liveliness lease (asserted by DDS
#: on its own), so a reader that asks for a lease (docking_ctl: LIVELY) sees the node stop
#: within it, a killed process included; a reader without one (LATCHED) matches it too.
STATE_LEASE_S = 1.0  # [s]
STATE = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                   liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=STATE_LEASE_S))
#: A docking/state reader that follows the writer's liveliness (a lease >= STATE's).
LIVELY = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    liveliness=LivelinessPolicy.AUTOMATIC,
                    liveliness_lease_duration=Duration(seconds=2.0 * STATE_LEASE_S))
#: /clock: best effort, depth 1, as rclpy's own time source subscribes.
CLOCK = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                   history=HistoryPolicy.KEEP_LAST)
#: The harness's own per-step subscriptions (docking/errors, sim/odom): reliable with a
#: deep reader queue, so a harness process that falls behind loses no step.
MONITOR = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
