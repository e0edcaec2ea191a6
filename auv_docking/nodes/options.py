"""Node-only parameters (not part of a scenario), with units and ranges like the scenario."""

from dataclasses import dataclass
import math

from ..core.params import nonneg, param, ParameterError, positive, SECTIONS
from ..drivers.lines import FORMATS
from ..drivers.sources import ANY_SOURCE

# The scenario sections (or single parameters) each node reads, and so declares; the
# rest of the scenario in its parameter file is checked, not declared (ros/params.py).
# Every node's body frame is the one safety.frame_id.
CONTROLLER_READS = tuple(s for s in SECTIONS if s not in ('initial', 'noise', 'current'))
PLANT_READS = ('vehicle', 'actuation.tau_u_max', 'actuation.tau_v_max', 'actuation.tau_w_max',
               'station', 'initial', 'noise', 'current', 'sim', 'safety.frame_id')
USBL_SIM_READS = ('station', 'noise', 'current', 'sim', 'usbl', 'safety.frame_id')
DRIVER_READS = ('station', 'safety.frame_id')


@dataclass(frozen=True)
class ControllerOptions:
    """docking_controller's own parameters."""

    autoactivate: bool = param(True, '', 'configure and activate at start (a plain node); '
                                         'false: wait for the lifecycle transitions')
    autostart: bool = param(False, '', 'start docking when activated (simulation); else '
                                       'wait for '
                                       'docking/start')
    lockstep: bool = param(False, '', 'step on sim/usbl_ready (lockstep simulation) '
                                      'instead of a timer')
    markers_rate_hz: float = nonneg(1.0, 'Hz', 'docking/markers (RViz, Foxglove) per second '
                                               'of the control stamps; 0 = none', hi=100.0)
    markers_frame: str = param('station', '', 'frame of docking/markers: the scenario world '
                                              'frame, that of station.t_l, station.t_r')


@dataclass(frozen=True)
class PlantOptions:
    """plant_simulator's own parameters."""

    lockstep: bool = param(True, '', 'advance only when the command for the step arrived')


@dataclass(frozen=True)
class UsblSimOptions:
    """usbl_simulator's own parameters."""

    lockstep: bool = param(True, '', 'publish sim/usbl_ready after each odometry message')


_PI = math.pi


def _angle(doc: str):
    """Declare a mounting angle in (-pi, pi] [rad]."""
    return param(0.0, 'rad', doc, lo=-_PI, hi=_PI, lo_open=True)


@dataclass(frozen=True)
class UsblDriverOptions:
    """
    usbl_driver's own parameters (the USBL suite itself is the scenario's station.suite).

    See docs/usbl_driver.md for the table and a vehicle example.
    """

    autoactivate: bool = param(True, '', 'configure and activate at start (a plain node); '
                                         'false: wait for the lifecycle transitions')
    transport: str = param('serial', '', 'link to the USBL device',
                           choices=('serial', 'udp', 'tcp'))
    serial_port: str = param('/dev/ttyUSB0', '', 'serial device path or pyserial URL '
                                                 '(transport serial)')
    baudrate: int = param(9600, 'bit/s', 'serial baud rate (transport serial)',
                          lo=50, hi=4_000_000)
    host: str = param('127.0.0.1', '', 'UDP: local address to bind; TCP: device address')
    device_host: str = param('any', '', 'UDP: who may send, host or host:port, '
                                        'comma-separated (the device); others are dropped '
                                        '(any = anyone: a warning unless host is loopback)')
    port: int = param(6200, '', 'UDP: local port to bind (the default is no Fast DDS port of '
                                'any domain); TCP: device port (Evologics: 9200)',
                      lo=1, hi=65535)
    format: str = param('psimssb', '', 'sentence format',  # noqa: A003 (parameter name)
                        choices=FORMATS)
    left_id: str = param('B01', '', 'code/address of the left transponder '
                                    '(suite two_transponders); quote numbers in YAML')
    right_id: str = param('B02', '', 'code/address of the right transponder '
                                     '(suite two_transponders)')
    transponder_id: str = param('B01', '', 'code/address of the single transponder '
                                           '(suite transponder_and_direction)')
    lever_arm: tuple = param((0.0, 0.0, 0.0), 'm', 'USBL acoustic centre in base_link (FLU)')
    mount_roll: float = _angle('roll of the USBL device frame in base_link')
    mount_pitch: float = _angle('pitch of the USBL device frame in base_link')
    mount_yaw: float = _angle('yaw of the USBL device frame in base_link')
    heading_topic: str = param('nav/imu', '', 'vehicle attitude, for north/east-oriented '
                                              'fixes and the transponder_and_direction suite')
    heading_type: str = param('imu', '', 'message type on heading_topic: sensor_msgs/Imu or '
                                         'nav_msgs/Odometry (orientation in ENU, REP-103)',
                              choices=('imu', 'odometry'))
    max_attitude_gap_s: float = positive(0.5, 's', 'largest difference of attitude and fix '
                                                   'stamps', hi=60.0)
    psimssb_clock: str = param('utc', '', 'PSIMSSB time of day: utc (HiPAP synchronised, '
                                          'node clock on UTC) or offset (estimated)',
                               choices=('utc', 'offset'))
    clock_window: int = param(32, 'samples', 'clock offset: window of the estimate', lo=1,
                              hi=1000)
    clock_reset_s: float = positive(1.0, 's', 'clock offset: a line this much later than '
                                              'the estimate is an outlier', hi=3600.0)
    clock_tolerance_s: float = positive(0.2, 's', 'clock offset: a line this much earlier '
                                                  'than the estimate is an outlier; the '
                                                  'agreement of the consensus', hi=60.0)
    clock_step_lines: int = param(3, 'lines', 'clock offset: lines that must agree (the '
                                              'consensus; outliers in a row that make a '
                                              'clock step)', lo=1, hi=1000)
    max_latency_s: float = positive(5.0, 's', 'drop fixes measured longer ago than this',
                                    hi=3600.0)
    max_range: float = positive(10000.0, 'm', 'drop fixes farther than this on any axis')
    depth_offset: float = param(0.0, 'm', 'PSIMSSB: transducer depth subtracted from depth')
    require_checksum: bool = param(True, '', 'PSIMSSB: reject sentences without *hh')
    use_enu: bool = param(False, '', 'USBLLONG: use E/N/U (needs attitude) instead of X/Y/Z')
    min_integrity: float = nonneg(0.0, '', 'USBLLONG: drop fixes of lower signal integrity')
    reconnect_backoff_s: float = param(0.5, 's', 'first reconnect delay (then doubled)',
                                       lo=0.01, hi=60.0)
    reconnect_backoff_max_s: float = param(10.0, 's', 'longest reconnect delay', lo=0.01,
                                           hi=3600.0)
    max_line: int = param(512, 'bytes', 'longest accepted line', lo=16, hi=65536)
    queue_size: int = param(1000, 'lines', 'lines buffered between reader and node', lo=1,
                            hi=1_000_000)
    diagnostics_period_s: float = param(1.0, 's', 'period of /diagnostics', lo=0.01,
                                        hi=3600.0)
    stale_after_s: float = positive(5.0, 's', 'no line for this long: /diagnostics WARN '
                                              '(a silent device)', hi=86400.0)


def check_driver_options(o: UsblDriverOptions) -> None:
    """Raise ParameterError for combinations of usbl_driver options that cannot work."""
    for name in ('left_id', 'right_id', 'transponder_id', 'heading_topic'):
        if not getattr(o, name).strip():
            raise ParameterError(f'{name} must not be empty')
    if o.left_id == o.right_id:
        raise ParameterError(f'left_id and right_id are both {o.left_id!r}')
    if o.transport == 'serial':
        check_serial_url(o.serial_port)
    else:
        check_host(o.host, o.port, o.transport)
    if o.device_host.strip() != ANY_SOURCE and o.transport != 'udp':
        raise ParameterError(f'device_host {o.device_host[:80]!r} is for transport udp, not '
                             f'{o.transport} (a {o.transport} link has one peer)')
    if o.clock_step_lines > o.clock_window:
        raise ParameterError(f'clock_step_lines = {o.clock_step_lines} exceeds clock_window '
                             f'= {o.clock_window}')
    if o.reconnect_backoff_max_s < o.reconnect_backoff_s:
        raise ParameterError(
            f'reconnect_backoff_max_s = {o.reconnect_backoff_max_s} is below '
            f'reconnect_backoff_s = {o.reconnect_backoff_s}')


def check_serial_url(url: str) -> None:
    """Raise ParameterError for a serial_port no device can ever have (bad URL scheme)."""
    if not url.strip():
        raise ParameterError('serial_port must not be empty with transport serial')
    scheme, sep, _ = url.partition('://')
    if sep:
        import importlib
        import serial
        for pkg in serial.protocol_handler_packages:
            try:
                importlib.import_module(f'{pkg}.protocol_{scheme}')
                return
            except ImportError:
                continue
        raise ParameterError(f'serial_port {url!r}: no pyserial URL handler for '
                             f'{scheme!r}:// (a device path or e.g. rfc2217://, socket://)')


def check_host(host: str, port: int, transport: str) -> None:
    """Raise ParameterError if host does not resolve to an IPv4 address."""
    import socket
    try:
        socket.getaddrinfo(host, port, socket.AF_INET,
                           socket.SOCK_DGRAM if transport == 'udp' else socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError, ValueError) as e:
        raise ParameterError(f'host {host!r} ({transport}): not an address or a name that '
                             f'resolves: {getattr(e, "strerror", None) or e}') from None
