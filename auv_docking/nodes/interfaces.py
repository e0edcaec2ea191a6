"""
What each node offers: topics, services and parameter classes (for --help and the docs).

test/test_node_help.py checks this table against the topics and services the nodes
really create, so it cannot drift from them.
"""

from typing import NamedTuple

from .help import Port
from .options import (CONTROLLER_READS, ControllerOptions, DRIVER_READS, PLANT_READS,
                      PlantOptions, USBL_SIM_READS, UsblDriverOptions, UsblSimOptions)


class NodeInfo(NamedTuple):
    """A node's interface: its own parameter dataclass, scenario sections, ports."""

    options: type
    reads: tuple  # scenario sections ('vehicle') or parameters ('safety.frame_id') declared
    ports: tuple


_FIX = 'geometry_msgs/msg/PointStamped'
_DIAG = Port('pub', '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
             'health: counters per reason, link state, stage')
# a managed (lifecycle) node's own services, under its name (as `ros2 lifecycle` uses them)
_LIFECYCLE = (
    Port('srv', '~/change_state', 'lifecycle_msgs/srv/ChangeState',
         'drive a transition: configure, activate, deactivate, cleanup, shutdown '
         '(docking_ctl lifecycle TRANSITION --node NAME)'),
    Port('srv', '~/get_state', 'lifecycle_msgs/srv/GetState',
         'the lifecycle state: unconfigured, inactive, active, finalized'),
    Port('srv', '~/get_available_states', 'lifecycle_msgs/srv/GetAvailableStates',
         'the states of the lifecycle'),
    Port('srv', '~/get_available_transitions', 'lifecycle_msgs/srv/GetAvailableTransitions',
         'the transitions possible now'),
    Port('srv', '~/get_transition_graph', 'lifecycle_msgs/srv/GetAvailableTransitions',
         'all transitions'),
    Port('pub', '~/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
         'each transition taken'),
)

NODES = {
    'docking_controller': NodeInfo(ControllerOptions, CONTROLLER_READS, (
        Port('pub', 'cmd/wrench', 'geometry_msgs/msg/WrenchStamped',
             'force.x = tau_u, force.y = tau_v [N], torque.z = tau_omega [N m], in '
             'safety.frame_id'),
        Port('pub', 'docking/state', 'diagnostic_msgs/msg/DiagnosticStatus',
             'latched: message = stage; values reason, fault, t_start, t_switch, t_dock'),
        Port('pub', 'docking/errors', 'sensor_msgs/msg/JointState',
             'name[] = variable, position[] = value: range, l_x, l_y, alpha_1, z1..z9, '
             'l_xd, commanded tau, damping estimates, current_x, current_y (estimate)'),
        Port('pub', 'docking/current', 'geometry_msgs/msg/Vector3Stamped',
             'estimator.enabled only: onboard current estimate [m/s], frame station (x '
             'cross-track, y away from the dock along the path)'),
        Port('pub', 'docking/markers', 'visualization_msgs/msg/MarkerArray',
             'latched, markers_rate_hz: transponders, docking path, switch circle, vehicle '
             'trail, in frame markers_frame (the station frame)'),
        _DIAG,
        Port('sub', 'usbl/left', _FIX, 'left transponder in base_link [m], stamp = '
                                       'measurement time'),
        Port('sub', 'usbl/right', _FIX, 'right transponder in base_link [m]'),
        Port('sub', 'nav/twist', 'geometry_msgs/msg/TwistStamped',
             'linear.x = u, linear.y = v [m/s], angular.z = omega [rad/s]'),
        Port('sub', 'sim/usbl_ready', 'std_msgs/msg/Header',
             'lockstep only: the USBL simulator is done with the step at this stamp'),
        Port('srv', 'docking/start', 'std_srvs/srv/Trigger', 'idle -> stage 1 (homing in '
                                                             'mode anywhere)'),
        Port('srv', 'docking/abort', 'std_srvs/srv/Trigger',
             'stop commanding (one zero wrench), state aborted'),
        *_LIFECYCLE,
    )),
    'plant_simulator': NodeInfo(PlantOptions, PLANT_READS, (
        Port('pub', 'sim/odom', 'nav_msgs/msg/Odometry', 'ground truth pose and velocity'),
        Port('pub', 'nav/twist', 'geometry_msgs/msg/TwistStamped',
             'measured body velocity (Section 4 noise when enabled)'),
        Port('pub', '/clock', 'rosgraph_msgs/msg/Clock', 'sim time (lockstep)'),
        _DIAG,
        Port('sub', 'cmd/wrench', 'geometry_msgs/msg/WrenchStamped', 'the command applied'),
        Port('sub', 'docking/state', 'diagnostic_msgs/msg/DiagnosticStatus',
             'runs while docking is active, stops at docked/aborted'),
    )),
    'usbl_simulator': NodeInfo(UsblSimOptions, USBL_SIM_READS, (
        Port('pub', 'usbl/left', _FIX, 'simulated fix of the left transponder, base_link'),
        Port('pub', 'usbl/right', _FIX, 'simulated fix of the right transponder'),
        Port('pub', 'sim/usbl_ready', 'std_msgs/msg/Header',
             'lockstep: end of step, frame_id lists the fixes sent'),
        _DIAG,
        Port('sub', 'sim/odom', 'nav_msgs/msg/Odometry', 'ground truth from the plant'),
    )),
    'usbl_driver': NodeInfo(UsblDriverOptions, DRIVER_READS, (
        Port('pub', 'usbl/left', _FIX, 'fix of the left transponder, base_link (FLU), stamp '
                                       '= acoustic measurement time'),
        Port('pub', 'usbl/right', _FIX, 'fix of the right transponder'),
        _DIAG,
        Port('sub', 'nav/imu', 'sensor_msgs/msg/Imu',
             'vehicle attitude (heading_topic, heading_type imu; or nav_msgs/msg/Odometry)'),
        *_LIFECYCLE,
    )),
}
